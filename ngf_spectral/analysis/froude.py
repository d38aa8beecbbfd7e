"""Fr(R) of the scaled consistent problem, paper Eqs. 18-20: :func:`froude_curve`.

Split from :mod:`ngf_spectral.analysis.incline` so that the module graph has no
cycle: near onset the curve takes Fr from the onset expansion
(:mod:`ngf_spectral.analysis.asymptotics`), which itself builds on the incline
module; this module sits above both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics.onset import onset_expansion
from ngf_spectral.analysis.incline import onset_shortfall, unit_scaled
from ngf_spectral.model.problem import scaled_problem
from ngf_spectral.model.rheology import BETA_GLASS_BEADS
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import SteadyState, rescaled_state
from ngf_spectral.solvers.continuation import march, solve_direct

__all__ = ["FroudeCurve", "froude_curve", "ONSET_FIT_S3_S4", "onset_fit_coefficients"]


@dataclass(frozen=True, repr=False, eq=False)
class FroudeCurve(Result):
    """``Fr(R)`` of the scaled problem (Eq. 18, Fr from Eq. 20), aligned with the input R.

    Headline quantity: ``Fr`` at each R.  A curve is returned only when every point is
    resolved (``ConvergenceError`` otherwise); ``converged`` is False if some point's
    estimate exceeds the requested ``tol`` (``message`` names them).

    Attributes
    ----------
    R, Fr, g_surface : ndarray
        ``g_surface`` is the scaled fluidity g~ at the free surface.
    N : ndarray of int
        Polynomial degree per point (0 at R = 1, where g = 0 exactly).
    error_estimate : ndarray
        Estimated relative error of each Fr (0 at R = 1, where Fr = 0 exactly).
    beta : float
    states : tuple of SteadyState or None, optional
        The profiles, when asked for (None at R = 1).
    """

    R: np.ndarray
    Fr: np.ndarray
    g_surface: np.ndarray
    beta: float
    states: tuple[SteadyState | None, ...] | None = None
    version: str = __version__

    tol: float = 1e-10

    def _derive_report(self) -> dict[str, Any]:
        # converged: every estimate within tol, i.e. the worst one (NaN is the worst: argmax finds it)
        worst = int(np.argmax(self.error_estimate))
        return {"converged": bool(self.error_estimate[worst] <= self.tol),
                "message": self._message_of_fields(worst)}

    def _message_of_fields(self, worst: int | None = None) -> str:
        text = f"{self.R.size} points resolved, N <= {int(np.max(self.N))}"
        if worst is None:
            worst = int(np.argmax(self.error_estimate))
        short = onset_shortfall(float(self.error_estimate[worst]), self.tol, float(self.R[worst]), 1.0)
        return f"{text}; at R = {float(self.R[worst])!r}: {short}" if short else text

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """``beta``, the largest N and error, and the columns ``R, Fr, g_surface, N, error_estimate``."""
        profiles = {"R": self.R, "Fr": self.Fr, "g_surface": self.g_surface, "N": self.N,
                    "error_estimate": self.error_estimate}
        scalars = {"N_max": int(np.max(self.N)) if self.N.size else 0,
                   "error_estimate_max": float(np.max(self.error_estimate)) if self.N.size else 0.0}
        return ({"beta": self.beta, "tol": self.tol, "problem": "Eq. 18 (scaled consistent rheology)"}, scalars,
                profiles)

    def as_records(self) -> list[dict[str, float | int]]:
        return [
            {"R": float(r), "Fr": float(f), "g_surface": float(g), "N": int(n), "error_estimate": float(e)}
            for r, f, g, n, e in zip(self.R, self.Fr, self.g_surface, self.N, self.error_estimate, strict=True)
        ]


def froude_curve(
    R: np.ndarray | list[float] | float,
    beta: float = BETA_GLASS_BEADS,
    tol: float = 1e-10,
    profiles: bool = False,
) -> FroudeCurve:
    """Fr(R) of the scaled consistent problem (paper Eqs. 18-20) by continuation.

    Parameters
    ----------
    R : array_like
        Values of ``H/H_stop >= 1``, in any order (the result is aligned).
    beta : float
        Froude slope in Eq. 18 (default 0.136).
    tol : float
        Relative accuracy of each solution.
    profiles : bool
        Keep the solutions (``states``).

    Notes
    -----
    ``Fr(1) = 0`` exactly (the bifurcation point).  The R > 1 are visited in
    increasing order by :func:`ngf_spectral.solvers.continuation.march` (Newton from a
    secant predictor, steps halved when Newton fails or leaves the flowing
    branch), so the result does not depend on the order or spacing of the input.
    A single R > 1 is solved directly, by Newton from the leading-order
    predictor (:func:`ngf_spectral.solvers.continuation.solve_direct`).

    Close to onset (``R - 1`` below about 3e-4) ``Fr`` is taken from the onset
    expansion ``s1 e + s2 e^2 + s3 e^3`` (``e = R - 1``, exact in floating point)
    wherever its estimate is below the solve's: the discrete problem's own onset is
    R = 1 only to round-off, which costs the solve ``~4e-15/e`` relative, while the
    expansion is exact to ``~1e-15`` there (``_onset_values``).  ``g_surface`` and
    ``states`` stay those of the solve.
    """
    beta = check.froude_slope("beta", beta)
    tol = check.tolerance("tol", tol)
    Rv = np.atleast_1d(check.real_array("R", R))
    if Rv.ndim != 1 or Rv.size == 0:
        raise ValueError(f"R must be a non-empty 1-D array, got shape {Rv.shape}")
    inside = 1.0 <= float(Rv[0]) <= check.R_MAX if Rv.size == 1 else (  # (one R: no array reductions)
        np.all(np.isfinite(Rv)) and not np.any(Rv < 1.0) and not np.any(Rv > check.R_MAX))
    if not inside:
        bad = Rv[~(np.isfinite(Rv) & (Rv >= 1.0) & (Rv <= check.R_MAX))][0]
        raise ValueError(f"R = {check.show(bad)} is outside the valid range [1, {check.R_MAX:g}]")
    Fr = np.zeros_like(Rv)
    gs = np.zeros_like(Rv)
    N = np.zeros(Rv.size, dtype=int)
    err = np.zeros_like(Rv)
    states: list[SteadyState | None] = [None] * Rv.size
    flowing = Rv > 1.0
    if Rv.size == 1:  # one point: nothing to sort or merge
        order = np.flatnonzero(flowing)
        uniq, inverse = Rv[order], np.zeros(order.size, dtype=int)
    else:
        order = np.argsort(Rv)
        order = order[flowing[order]]
        uniq, inverse = np.unique(Rv[order], return_inverse=True)
    if order.size:
        unit = lambda r: unit_scaled(scaled_problem(r, BETA_GLASS_BEADS))  # noqa: E731
        if uniq.size == 1:  # one point: Newton from the leading-order predictor, no march
            found = [solve_direct(unit, 1.0, float(uniq[0]), tol=tol)]
        else:
            found = march(unit, 1.0, uniq, tol=tol)
        # g of Eq. 18 is proportional to beta: any beta > 0 from the one unit-scale solve
        solved = [rescaled_state(st, scaled_problem(float(r), beta)) for r, st in zip(uniq, found, strict=True)]
        for k, i in enumerate(order):
            st = solved[inverse[k]]
            Fr[i] = st.froude_number(Rv[i])  # Eq. 20: lengths in H, mu -> R
            gs[i] = st.g_surface
            N[i] = st.N
            err[i] = st.error_estimate  # relative, for g and so for Fr (a linear functional of g)
            states[i] = st
        _onset_values(Rv, beta, Fr, gs, err)
    return FroudeCurve(Rv, Fr, gs, N=N, error_estimate=err, beta=beta, states=tuple(states) if profiles else None, tol=tol)


#: Points of the continuation that measure the onset expansion's third and fourth coefficients.
_ONSET_FIT_EPS = (1e-2, 2e-2)
_EPS = float(np.finfo(float).eps)


#: ``(s3, |s4|)`` of :func:`onset_fit_coefficients`, stored: measuring them costs two solves at
#: tol 1e-13, which a first ``froude_curve`` near R = 1 would pay (issue 23).
#: tests/test_incline.py measures them again.
ONSET_FIT_S3_S4 = (0.032911118460906545, 0.025150604828085704)


def onset_fit_coefficients() -> tuple[float, float]:
    """``(s3, |s4|)`` of ``Fr = s1 e + s2 e^2 + s3 e^3 + s4 e^4 + ...`` (e = R - 1) at beta = 0.136, measured now.

    Measured from the continuation at ``e = 0.01, 0.02`` (Fr to ~1e-13 relative there):
    ``r(e) = (Fr - s1 e - s2 e^2)/e^3 = s3 + s4 e + ...`` gives both by a secant.  Only
    the estimate of the truncation rests on ``s4``.  Every coefficient is proportional
    to beta (``g`` of Eq. 18 is).  :data:`ONSET_FIT_S3_S4` holds the result.
    """
    ex = onset_expansion(BETA_GLASS_BEADS)
    unit = lambda r: unit_scaled(scaled_problem(r, BETA_GLASS_BEADS))  # noqa: E731
    r = []
    for e in _ONSET_FIT_EPS:
        st = rescaled_state(solve_direct(unit, 1.0, 1.0 + e, tol=1e-13), scaled_problem(1.0 + e, BETA_GLASS_BEADS))
        r.append((float(st.froude_number(1.0 + e)) - ex.slope * e - ex.second * e**2) / e**3)
    e0, e1 = _ONSET_FIT_EPS
    s4 = (r[1] - r[0]) / (e1 - e0)
    return r[0] - s4 * e0, abs(s4)


def _onset_values(R: np.ndarray, beta: float, Fr: np.ndarray, gs: np.ndarray, err: np.ndarray) -> None:
    """Near R = 1, Fr from the onset expansion where it is more accurate than the solve (in place).

    Eq. 18's onset is R = 1 exactly and ``e = R - 1`` is exact in floating point, so
    ``Fr = s1 e + s2 e^2 + s3 e^3`` (``s1, s2`` Fresnel closed forms at mpmath precision,
    ``s3`` measured, :data:`ONSET_FIT_S3_S4`) is exact to its truncation ``~ 2 |s4| e^4``,
    where the discrete state carries ``~ 4e-15/e`` (the discrete onset is R = 1 only to
    round-off).  The expansion is taken where its estimate is the smaller (e below about
    3e-4), and its estimate is reported.  ``g~(0)`` is left from the state, to its own
    error (its onset expansion has no measured third term).
    """
    if R.size == 1 and not 0.0 < float(R[0]) - 1.0 < 1e-3:  # (one R away from onset: no array work)
        return
    cand = (R > 1.0) & (R - 1.0 < 1e-3)
    if not np.any(cand):
        return
    ex = onset_expansion(beta)
    s3, s4 = ONSET_FIT_S3_S4
    scale = beta / BETA_GLASS_BEADS
    e = R[cand] - 1.0
    series = ex.slope * e + ex.second * e**2 + scale * s3 * e**3
    est = 2.0 * scale * s4 * e**4 / (ex.slope * e) + ex.error_estimate + 4.0 * _EPS
    better = est < err[cand]
    idx = np.flatnonzero(cand)[better]
    Fr[idx] = series[better]
    err[idx] = est[better]
