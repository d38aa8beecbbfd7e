"""The local well-posedness criterion of a mu(I) law (Barker & Gray 2017, Eq. 3.9).

Incompressible mu(I) flow is linearly well-posed -- growth rates of short waves bounded -- only
where (Barker, Schaeffer, Bohorquez & Gray, J. Fluid Mech. 779, 794 (2015); Barker & Gray,
J. Fluid Mech. 828, 5 (2017), Eq. 3.9) ::

    C(I) = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2 <= 0,      nu = I mu'(I)/mu(I),

for the local law ``mu = mu_loc(I)``.  Here ``nu = I_loc/(mu dI_loc/dmu)`` from the rheology's
inverse ``I_loc`` and its derivative (:meth:`~ngf_spectral.model.rheology.Rheology.I_loc_derivative`),
so every rheology that gives that derivative is covered.  ``derivations/06_wellposedness.py``
derives C from the symbol of the linearised equations (the Hadamard coefficient
``lim Re lambda/k^2`` is positive for some direction exactly when C > 0, for 0 <= nu < 1 and
mu (1 - nu/2) <= 2 (1 - nu), mu < 1, which holds for every law of the toolkit in its range:
outside, C is still evaluated, and the window's message says so); the dispersion relation
itself is :mod:`ngf_spectral.analysis.wellposedness`.

For Jop's law C(0) = mu_s^2 > 0 and C(inf) = mu2^2 > 0: the law is ill-posed at small and
at large I, and well-posed in a window ``[I_1, I_2]`` (about 0.019 < I < 0.85 for glass beads),
found here as the roots of C on a logarithmic grid refined by Brent's method.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.rheology import (
    ArrayLike,
    Rheology,
    describe_rheology,
    rheology_from_description,
)
from ngf_spectral.results import Result, dataclass_parts

__all__ = ["LocalCriterion", "WellPosedWindow", "local_criterion", "criterion_terms", "well_posed_window",
           "describe_shear_question", "shear_rheology_from_description", "shear_record_parts"]

_EPS = float(np.finfo(float).eps)

#: The window's search grid: I0 * 10^[-12, 12], 40 points a decade (sign changes of C closer
#: than a fortieth of a decade would be missed; C of the built-in laws has two roots, decades apart).
_GRID_DECADES = 12.0
_POINTS_PER_DECADE = 40


def describe_shear_question(rheology: Rheology, **settings: Any) -> dict[str, Any]:
    """What a record of a simple-shear result holds under ``parameters``: the rheology
    (:func:`~ngf_spectral.model.rheology.describe_rheology`: name, material, own constants) with
    the material's amplitude as ``material_A`` -- ``A`` is the model's (0: local mu(I)), given in
    ``settings`` with ``I``, ``t0``, ``tol`` where the result has them."""
    out = describe_rheology(rheology)
    out["material_A"] = out.pop("A")
    out.update(settings)
    return out


def shear_rheology_from_description(params: Mapping[str, Any]) -> Rheology:
    """The rheology a :func:`describe_shear_question` mapping names (the inverse)."""
    if not isinstance(params, Mapping) or "material_A" not in params:
        raise ValueError("the record's parameters hold no 'material_A': it does not describe the rheology of a "
                         "simple-shear question")
    return rheology_from_description({**params, "A": params["material_A"]})


def shear_record_parts(result: Any, rheology: Rheology | None, parameters_only: tuple[str, ...] = (),
                       **settings: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """``result``'s generic record split (:func:`~ngf_spectral.results.dataclass_parts`) with its
    question under ``parameters`` (:func:`describe_shear_question` of ``rheology`` and
    ``settings``; none when the result was built without its rheology); the fields named in
    ``parameters_only`` (e.g. ``tol``) are left out of the scalars."""
    _, scalars, cols = dataclass_parts(result)
    for key in parameters_only:
        scalars.pop(key, None)
    return ({} if rheology is None else describe_shear_question(rheology, **settings)), scalars, cols


def criterion_terms(mu: ArrayLike, nu: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(C, scale)``: Barker & Gray's ``C = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2`` (Eq. 3.9) and the
    size of its largest term (what round-off in C is relative to)."""
    m = np.asarray(mu, dtype=float)
    n = np.asarray(nu, dtype=float)
    tail = m * m * (1.0 - 0.5 * n) ** 2
    return 4.0 * n * n - 4.0 * n + tail, np.maximum.reduce([4.0 * n * n, 4.0 * np.abs(n), tail])


def _mu_nu(rheology: Rheology, I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mu = np.asarray(rheology.mu_loc(I), dtype=float)
    slope = np.asarray(rheology.I_loc_derivative(mu), dtype=float)  # dI/dmu = 1/mu'(I)
    return mu, I / (mu * slope)


@dataclass(frozen=True, repr=False, eq=False)
class LocalCriterion(Result):
    """Barker & Gray's criterion at given inertial numbers (headline quantity: ``C``).

    Attributes
    ----------
    I, mu, nu, C : ndarray
        Inertial number, ``mu_loc(I)``, ``nu = I mu'/mu`` and ``C(I)`` (Eq. 3.9).
    well_posed : ndarray of bool
        ``C <= 0`` (the local law's growth rates are bounded there).
    rheology : Rheology or None
        The law (its record describes it, so the record recomputes).
    N, converged, message, error_estimate :
        The report; ``N = 0`` (closed form), ``error_estimate`` the round-off bound on ``C``
        relative to ``|C|`` (infinite at a root, where its sign is not determined).
    """

    rheology_name: str
    I: np.ndarray
    mu: np.ndarray
    nu: np.ndarray
    C: np.ndarray
    well_posed: np.ndarray
    rheology: Rheology | None = field(default=None, repr=False)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The generic split, with the rheology described under ``parameters`` (it recomputes)."""
        return shear_record_parts(self, self.rheology)


def local_criterion(rheology: Rheology, I: ArrayLike) -> LocalCriterion:
    """Barker & Gray's ``C(I)`` (Eq. 3.9) of ``rheology``'s local law at inertial numbers ``I > 0``.

    Raises ``ValueError`` for ``I <= 0`` or a rheology without
    :meth:`~ngf_spectral.model.rheology.Rheology.I_loc_derivative`.
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {check.show(rheology)}")
    i = np.atleast_1d(check.real_array("I", I)).astype(float).ravel()
    bad = ~np.isfinite(i) | (i <= 0)
    if np.any(bad):
        raise ValueError(f"I = {float(i[bad][0])!r} is outside the valid range (0, inf) of the inertial number")
    mu, nu = _mu_nu(rheology, i)
    C, scale = criterion_terms(mu, nu)
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.where(C == 0.0, np.inf, 16.0 * _EPS * scale / np.abs(C))
    return LocalCriterion(rheology.name, i, mu, nu, C, C <= 0.0, rheology, N=0, converged=True,
                          message="Barker & Gray (2017) Eq. 3.9 in closed form", error_estimate=err)


@dataclass(frozen=True, repr=False, eq=False)
class WellPosedWindow(Result):
    """The inertial numbers where the local law is well-posed (headline quantity: ``I_min``, ``I_max``).

    Attributes
    ----------
    rheology_name : str
    I_min, I_max : float or None
        The window ``[I_1, I_2]``: ``C(I) <= 0`` between them.  ``0`` / ``inf`` when C stays
        negative to the end of the search grid (``I0 10^-12`` / ``I0 10^12``; e.g. the
        Barker--Gray regularised law is well-posed as ``I -> 0``; the grid ends below
        ``I_loc(mu_max (1 - 1e-9))`` for a law whose ``I_loc`` stays finite there); both ``None`` when ``C > 0``
        everywhere (ill-posed at every I).  With several windows, the first lower and the last
        upper end (``intervals`` lists them all).
    mu_at_I_min, mu_at_I_max : float or None
        ``mu_loc`` at the ends.
    intervals : tuple of (float, float)
        Every interval with ``C <= 0``.
    rheology : Rheology or None
        The law (its record describes it, so the record recomputes).
    N : int
        Points of the search grid.
    converged, message :
        The report.
    error_estimate : float
        Relative error of the ends: the root's tolerance plus round-off in C over the slope of C.
    """

    rheology_name: str
    I_min: float | None
    I_max: float | None
    mu_at_I_min: float | None
    mu_at_I_max: float | None
    intervals: tuple[tuple[float, float], ...]
    rheology: Rheology | None = field(default=None, repr=False)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The generic split, with the rheology described under ``parameters`` (it recomputes)."""
        return shear_record_parts(self, self.rheology)


def well_posed_window(rheology: Rheology) -> WellPosedWindow:
    """The well-posed window ``[I_1, I_2]`` of ``rheology``'s local law: the roots of C (Eq. 3.9).

    C is sampled on ``I0 10^[-12, 12]`` (``I0 = Delta mu/b`` of the material), 40 points a
    decade, and every sign change refined by Brent's method in ``log I`` to a few ulps.
    Milliseconds for the built-in laws.
    """
    from scipy.optimize import brentq

    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {check.show(rheology)}")
    centre = math.log(rheology.material.I0)
    span = _GRID_DECADES * math.log(10.0)
    top = centre + span
    if math.isfinite(rheology.mu_max):  # a law whose I_loc stays finite up to mu_max (consistent)
        reach = float(rheology.I_loc(rheology.mu_max * (1.0 - 1e-9)))
        top = min(top, math.log(reach))
    n = int(2 * _GRID_DECADES * _POINTS_PER_DECADE) + 1
    x = np.linspace(centre - span, top, n)
    mu, nu = _mu_nu(rheology, np.exp(x))
    C, _ = criterion_terms(mu, nu)

    def c_of(logI: float) -> float:
        m, v = _mu_nu(rheology, np.array([math.exp(logI)]))
        return float(criterion_terms(m, v)[0][0])

    negative = C <= 0.0
    roots: list[float] = []
    errors: list[float] = [0.0]
    for j in np.flatnonzero(negative[1:] != negative[:-1]):
        root = brentq(c_of, x[j], x[j + 1], xtol=1e-15, rtol=4 * _EPS, maxiter=200)
        m, v = _mu_nu(rheology, np.array([math.exp(root)]))
        _, scale = criterion_terms(m, v)
        slope = abs(C[j + 1] - C[j]) / (x[j + 1] - x[j])  # dC/dlog I across the bracket
        errors.append(4 * _EPS * max(abs(root), 1.0) + 16.0 * _EPS * float(scale[0]) / max(slope, 1e-300))
        roots.append(math.exp(root))
    # the intervals with C <= 0: open at a grid end where C is still negative there
    edges = ([0.0] if negative[0] else []) + roots + ([math.inf] if negative[-1] else [])
    intervals = tuple((edges[i], edges[i + 1]) for i in range(0, len(edges) - 1, 2))
    message = "roots of Barker & Gray (2017) Eq. 3.9"
    assumptions = (nu >= 0) & (nu < 1) & (mu < 1) & (mu * (1 - 0.5 * nu) <= 2 * (1 - nu))
    if not np.all(assumptions):
        message += ("; note: 0 <= nu < 1, mu < 1 fail somewhere on the grid, where C is only Barker & Gray's "
                    "discriminant (see derivations/06_wellposedness.py)")
    if len(intervals) > 1:
        message += f"; {len(intervals)} separate windows"
    if not intervals:
        return WellPosedWindow(rheology.name, None, None, None, None, (), rheology, N=n, converged=True,
                               message=message + "; C > 0 at every I: ill-posed everywhere",
                               error_estimate=max(errors))
    lo, hi = intervals[0][0], intervals[-1][1]

    def mu_at(i: float) -> float:
        return float(rheology.mu_loc(i)) if 0.0 < i < math.inf else (rheology.mu_min if i == 0.0 else rheology.mu_max)

    return WellPosedWindow(rheology.name, lo, hi, mu_at(lo), mu_at(hi), intervals, rheology, N=n, converged=True,
                           message=message, error_estimate=max(errors))
