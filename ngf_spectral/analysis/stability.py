"""Exchange of stability at H_stop: growth rates of the static and flowing states.

Below H_stop the static layer ``g = 0`` is stable and no flowing state exists;
above it the static layer is unstable and the flowing state, which bifurcates
from it transcritically, is stable.  :func:`stability_exchange` tabulates both
leading growth rates (in 1/t0) against H for one angle, ready for a figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.incline import incline_hstop
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import Material, Rheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.continuation import march
from ngf_spectral.solvers.eigen import spectrum

__all__ = ["StabilityTable", "stability_exchange"]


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

    def _derive_report(self) -> dict[str, Any]:
        # converged: every eigenvalue is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"leading growth rates at {self.H_over_d.size} thicknesses, theta = {self.theta_deg:g} deg"}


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
    return StabilityTable(float(theta_deg), Hs, R, static, flow, flowing, error_estimate=err, N=N, hstop_over_d=hs)
