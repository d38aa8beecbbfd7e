"""Exchange of stability at H_stop: growth rates of the static and flowing states.

Below H_stop the static layer ``g = 0`` is stable and no flowing state exists;
above it the static layer is unstable and the flowing state, which bifurcates
from it transcritically, is stable.  :func:`stability_exchange` tabulates both
leading growth rates (in 1/t0) against H for one angle, ready for a figure;
:func:`growth_spectrum` is the spectrum of one layer, at rest or flowing (the
``growth`` command's question).  Both results carry their incline and settings,
so that their records recompute (:func:`ngf_spectral.io.recompute.recompute`).
Growth rates are in ``1/t0`` (Eq. 7 with ``kappa = A^2``): the value of ``t0``
does not enter them, so the records need not hold it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.incline import coexisting_flow, incline_hstop, solve_incline
from ngf_spectral.analysis.spec import Z_TOP_DEFAULT, Incline
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import Material, Rheology
from ngf_spectral.results import Result, dataclass_parts
from ngf_spectral.solvers.continuation import march
from ngf_spectral.solvers.eigen import Spectrum, spectrum

__all__ = ["StabilityTable", "stability_exchange", "growth_spectrum", "NoFlowingStateError", "GROWTH_STATES"]

#: The states :func:`growth_spectrum` linearises about.
GROWTH_STATES = ("static", "flowing")


@dataclass(frozen=True, repr=False, eq=False)
class StabilityTable(Result):
    """Leading growth rates against thickness at one angle.

    Attributes
    ----------
    H_over_d : ndarray
    R : ndarray
        ``H / H_stop``.
    static_growth_rate : ndarray
        Leading eigenvalue of the linearisation about ``g = 0`` (1/t0).
    flowing_growth_rate : ndarray
        Leading eigenvalue about the flowing state (1/t0); NaN where no
        flowing state exists (H <= H_stop) -- the one place a NaN means
        "does not exist", and :attr:`flowing_exists` says so explicitly.
    flowing_exists : ndarray of bool
    error_estimate : ndarray
        Larger relative error of the two growth rates per row.
    N : ndarray of int
        Resolution of the flowing-state eigen-solve (or the static one).
    hstop_over_d : float
    incline : Incline or None
        The incline asked about, and ``tol`` the tolerance of the steady and eigen solves:
        with them (and ``theta_deg``, ``H_over_d``) the record recomputes the table.
    """

    record_report = {"error_estimate": "flowing_exists", "N": "error_estimate"}

    theta_deg: float
    H_over_d: np.ndarray
    R: np.ndarray
    static_growth_rate: np.ndarray
    flowing_growth_rate: np.ndarray
    flowing_exists: np.ndarray
    hstop_over_d: float
    version: str = __version__
    incline: Incline | None = field(default=None, repr=False)
    tol: float | None = None

    def _derive_report(self) -> dict[str, Any]:
        # converged: every eigenvalue is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"leading growth rates at {self.H_over_d.size} thicknesses, theta = {self.theta_deg:g} deg"}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The incline, the angle and ``tol`` as parameters; the scalars and the columns of the
        generic layout (the thicknesses are the ``H_over_d`` column)."""
        _, scalars, cols = dataclass_parts(self)
        scalars.pop("tol", None)
        params: dict[str, Any] = self.incline.describe() if self.incline is not None else {}
        params["theta_deg"] = self.theta_deg
        if self.tol is not None:
            params["tol"] = self.tol
        return params, scalars, cols


def stability_exchange(
    material: Material | Rheology | Incline,
    theta_deg: float,
    H_over_d: np.ndarray | list[float],
    *,
    rheology: str | Rheology | None = None,
    z_top: float = 0.5,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    tol: float = 1e-10,
) -> StabilityTable:
    """Growth rates of the static and the flowing state for thicknesses ``H_over_d``.

    The flowing states come from one continuation from H_stop
    (:func:`ngf_spectral.solvers.continuation.march`); each growth rate is a
    resolved eigenvalue (:func:`ngf_spectral.solvers.eigen.spectrum`).  ``material`` and
    ``rheology`` as for :func:`ngf_spectral.analysis.incline.solve_incline`
    (an :class:`~ngf_spectral.analysis.spec.Incline`, a name with a material, or any
    :class:`Rheology` object).
    """
    tol = check.tolerance("tol", tol)
    Hs = np.atleast_1d(check.real_array("H_over_d", H_over_d))  # strings, buffers, masks refused
    if Hs.ndim != 1 or Hs.size == 0:
        raise ValueError(f"H_over_d must be a non-empty 1-D array, got shape {Hs.shape}")
    for h in Hs:
        check.positive("H_over_d", h)
    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    problem = incline.problem(theta_deg, float(np.max(Hs)))
    hs = incline_hstop(problem)
    flowing = Hs > hs if math.isfinite(hs) else np.zeros(Hs.size, dtype=bool)
    states = {}
    if np.any(flowing):
        targets = np.unique(Hs[flowing])
        states = dict(zip(targets.tolist(), march(problem.with_H, hs, targets, tol=tol), strict=True))
    static = np.empty(Hs.size)
    flow = np.full(Hs.size, np.nan)
    err = np.empty(Hs.size)
    N = np.empty(Hs.size, dtype=int)
    for i, H in enumerate(Hs):
        s0 = spectrum(problem.with_H(float(H)), modes=1)
        static[i], err[i], N[i] = s0.leading, float(s0.error_estimate[0]), s0.N
        if flowing[i]:
            st = states[float(H)]
            s1 = spectrum(st.problem, st, modes=1)
            flow[i], N[i] = s1.leading, s1.N
            err[i] = max(err[i], float(s1.error_estimate[0]))
    R = Hs / hs if math.isfinite(hs) and hs > 0 else np.full(Hs.size, np.inf)
    return StabilityTable(float(theta_deg), Hs, R, static, flow, flowing, error_estimate=err, N=N, hstop_over_d=hs,
                          incline=incline, tol=tol)


class NoFlowingStateError(ValueError):
    """:func:`growth_spectrum` was asked for the flowing state of a layer that has none (at rest,
    ``H <= H_stop``, and no stable flowing state beside rest).  ``threshold`` is ``"H_stop"`` or
    ``"H_start"`` (a law with a subcritical onset) and ``hstop_over_d`` its value."""

    def __init__(self, H_over_d: float, threshold: str, hstop_over_d: float) -> None:
        self.H_over_d, self.threshold, self.hstop_over_d = H_over_d, threshold, hstop_over_d
        super().__init__(f"H_over_d = {H_over_d:g} is not above {threshold} = {hstop_over_d:.6g} d and no stable "
                         "flowing state exists at this H (state='static' gives the growth rates of rest)")


def growth_spectrum(
    material: Material | Rheology | Incline,
    theta_deg: float,
    H_over_d: float,
    *,
    state: str = "static",
    modes: int = 3,
    kx: float = 0.0,
    tol: float = 1e-10,
    rheology: str | Rheology | None = None,
    z_top: float = Z_TOP_DEFAULT,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
) -> Spectrum:
    """The leading growth rates (1/t0) of a layer at rest or flowing (Eqs. 7, 10; the ``growth`` command).

    Parameters
    ----------
    material : Incline, Material or Rheology
        An :class:`~ngf_spectral.analysis.spec.Incline`, or the loose arguments of
        :func:`~ngf_spectral.analysis.incline.solve_incline` (``rheology``, ``z_top``,
        ``surface``, ``base``), which build one.
    state : {"static", "flowing"}
        Linearise about ``g = 0`` or about the steady flowing state (``solve_incline``'s, or,
        for a bistable layer of a law with a subcritical onset, the stable flowing state
        beside rest).
    modes, kx, tol
        As for :func:`~ngf_spectral.solvers.eigen.spectrum`; ``tol`` is also the steady solve's.

    The :class:`~ngf_spectral.solvers.eigen.Spectrum` returned carries the question (its
    ``question``: the incline's description, ``theta_deg``, ``H_over_d``, ``state``, ``modes``,
    ``kx``, ``tol``), so that its record recomputes.

    Raises
    ------
    NoFlowingStateError
        ``state="flowing"`` for a layer with no stable flowing state (a ValueError).
    """
    if state not in GROWTH_STATES:
        raise ValueError(f"state = {state!r} is not one of {', '.join(GROWTH_STATES)}")
    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    if state == "static":
        spec = spectrum(incline.problem(theta_deg, H_over_d), modes=modes, kx=kx, tol=tol)
    else:
        flow = solve_incline(incline, theta_deg, H_over_d, tol=tol)
        steady = flow.state
        if not flow.flowing and flow.coexisting_Fr is not None:
            # bistable (velocity-weakening law, H_stop < H <= H_start): rest is stable and so is the
            # flowing state beside it -- the flowing state asked for is that one
            steady = coexisting_flow(incline.rheology, theta_deg, H_over_d, z_top=incline.z_top,
                                     surface=incline.surface, base=incline.base)
        elif not flow.flowing:
            name = "H_start" if incline.rheology.subcritical_onset else "H_stop"
            raise NoFlowingStateError(float(H_over_d), name, flow.hstop_over_d)
        assert steady is not None
        # The range is the steady solver's, H/H_stop <= 1e5 (solve_incline refuses beyond it): the
        # spectrum reuses the state's a-priori mesh, N = 357 at 1e5, about 2 s (measured, 2 cores).
        spec = spectrum(steady, modes=modes, kx=kx, tol=tol)
    question = {"state": state, "theta_deg": float(theta_deg), "H_over_d": float(H_over_d), "kx": float(kx),
                "modes": int(modes), "tol": float(tol), **incline.describe()}
    return dataclasses.replace(spec, question=question)
