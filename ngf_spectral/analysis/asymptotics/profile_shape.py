"""Profile shape: departure from the slow-flow cosine and the Bagnold profile, curvature change.

Near onset the normalised velocity is ``1 - sin(pi z/2H)`` (the critical
mode integrated), for tall layers the Bagnold profile ``1 - (z/H)^(3/2)``
(Eq. 12); these functions measure the departures and where the profile's
curvature changes sign.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics.constants import (
    C_BASE,
    OMEGA,
    SQRT3,
)
from ngf_spectral.analysis.asymptotics.onset import onset_expansion
from ngf_spectral.analysis.asymptotics.universal import branch_reaching
from ngf_spectral.model.bagnold import bagnold_velocity
from ngf_spectral.model.rheology import BETA_GLASS_BEADS
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import SteadyState
from ngf_spectral.solvers.continuation import Branch

__all__ = ["bagnold_deviation_prediction", "profile_deviation", "ProfileDeviation", "cosine_profile_deviation", "shape_measures", "CurvatureChange", "curvature_sign_change_R"]

log = logging.getLogger(__name__)


def _normalised_velocity(st: SteadyState) -> tuple[np.ndarray, Callable[[float], float]]:
    V = st.integral_to_base()
    V0 = float(V[0])

    def at(z: float) -> float:
        return float(st.mesh.evaluate(V, np.array([z]))[0]) / V0

    return V / V0, at


def _sup_deviation(st: SteadyState, ref: Callable[[np.ndarray], np.ndarray]) -> tuple[float, float]:
    """``sup_z |v(z)/v(0) - ref(z/H)|`` (nodes, then refined between neighbours)."""
    v, at = _normalised_velocity(st)
    H = st.problem.H
    x = st.z / H
    dev = np.abs(v - ref(x))
    i = int(np.argmax(dev))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]
    res = minimize_scalar(lambda t: -abs(at(t * H) - float(ref(np.array([t]))[0])), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-12})
    best = max(float(dev[i]), float(-res.fun))
    return best, float(res.x if -res.fun >= dev[i] else x[i])


def _cosine(x: np.ndarray) -> np.ndarray:
    return 1.0 - np.sin(OMEGA * np.asarray(x))


def profile_deviation(state: SteadyState, reference: str = "bagnold") -> float:
    """``sup_z |v(z)/v(0) - u_ref(z/H)|`` of a steady state (Eq. 18 or dimensional, no slip).

    Parameters
    ----------
    state : SteadyState
    reference : {"bagnold", "cosine"}
        ``1 - (z/H)^(3/2)`` (Eq. 12) or ``1 - sin(pi z/2H)`` (slow flows).
    """
    refs = {"bagnold": bagnold_velocity, "cosine": _cosine}
    if reference not in refs:
        raise ValueError(f"reference = {reference!r} is not one of bagnold, cosine")
    return _sup_deviation(state, refs[reference])[0]


def bagnold_deviation_prediction(R: float) -> float:
    """Predicted ``sup |v/v(0) - (1 - (z/H)^(3/2))|`` of Eq. 18 (and of any z_top = 0 incline).

    Composite of the outer (Bagnold) velocity and the base-layer deficit
    ``Phi(X) = int_0^X (1 - Y0) = 3 (tanh(X/2 + c) - 1/sqrt 3)``:
    ``dev(X) = (3/(2 Lambda)) [m0 (1 - (1 - X/Lambda)^(3/2)) - Phi(X)] / (1 - 3 m0/(2 Lambda))``,
    ``m0 = 3 - sqrt 3``.  Leading order ``3 (3 - sqrt 3)/(pi R)``; error
    ``O(log R / R^2)``.
    """
    R = check.in_range("R", R, 2.0, math.inf)
    L = OMEGA * R
    m0 = 3.0 - SQRT3

    def dev(X: float) -> float:
        Phi = 3.0 * (math.tanh(0.5 * X + C_BASE) - 1.0 / SQRT3)
        return abs(1.5 / L * (m0 * (1.0 - (1.0 - X / L) ** 1.5) - Phi) / (1.0 - 1.5 * m0 / L))

    Xs = np.linspace(0.0, min(L, 80.0), 4001)
    vals = np.array([dev(X) for X in Xs])
    i = int(np.argmax(vals))
    res = minimize_scalar(lambda X: -dev(X), bounds=(Xs[max(i - 1, 0)], Xs[min(i + 1, Xs.size - 1)]),
                          method="bounded", options={"xatol": 1e-12})
    return max(float(vals[i]), float(-res.fun))


@dataclass(frozen=True, repr=False, eq=False)
class ProfileDeviation(Result):
    """How the normalised velocity ``v/v(0)`` of Eq. 18 departs from the two limits.

    Attributes
    ----------
    R : ndarray
    cosine : ndarray
        ``sup |v/v(0) - (1 - sin(pi z/2H))|`` (slow-flow profile; paper Sec. 4).
    bagnold : ndarray
        ``sup |v/v(0) - (1 - (z/H)^(3/2))|`` (Eq. 12).
    cosine_onset_rate : float
        Predicted ``cosine/(R - 1)`` as ``R -> 1`` (weakly nonlinear theory).
    cosine_tall_limit : float
        ``sup |sin(pi x/2) - x^(3/2)|``: the ``R -> inf`` limit of ``cosine``.
    bagnold_prediction : ndarray
        :func:`bagnold_deviation_prediction` (nan for R < 2).
    N : ndarray of int
    error_estimate : ndarray
        Relative error estimates of the underlying solutions (of ``g``, and so of
        the normalised profiles).
    """

    record_report = {"N": "bagnold_prediction", "error_estimate": "N"}

    R: np.ndarray
    cosine: np.ndarray
    bagnold: np.ndarray
    cosine_onset_rate: float
    cosine_tall_limit: float
    bagnold_prediction: np.ndarray
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: every state is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"profile deviations at {self.R.size} values of R"}


def _sin_minus_bagnold_sup() -> float:
    res = minimize_scalar(lambda x: -(math.sin(OMEGA * x) - x**1.5), bounds=(0.0, 1.0), method="bounded",
                          options={"xatol": 1e-13})
    return float(-res.fun)


def cosine_profile_deviation(R: float | np.ndarray | list[float], *, beta: float = BETA_GLASS_BEADS,
                             branch: Branch | None = None) -> ProfileDeviation:
    """Departure of the Eq. 18 profiles from the cosine (slow) and Bagnold (tall) shapes.

    Parameters
    ----------
    R : array_like
        Values of ``H/H_stop > 1`` (up to 1e5).
    beta : float
        Irrelevant for normalised profiles (kept to choose the cached branch).
    branch : Branch, optional
        A branch of Eq. 18 reaching ``max(R)`` (default: the cached :func:`eq18_branch`).
    """
    Rv = np.atleast_1d(check.real_array("R", R))
    if Rv.ndim != 1 or Rv.size == 0 or np.any(Rv <= 1.0) or np.any(Rv > check.R_MAX):
        raise ValueError(f"R = {check.show(R)} is outside the valid range (1, {check.R_MAX:g}] (a number or a 1-D array)")
    br = branch_reaching(float(np.max(Rv)), beta, branch)
    cos_dev, bag_dev, pred = np.empty_like(Rv), np.empty_like(Rv), np.full_like(Rv, np.nan)
    N = np.zeros(Rv.size, dtype=int)
    err = np.empty_like(Rv)
    for i, r in enumerate(Rv):
        st = br.solve_at(float(r))
        cos_dev[i] = _sup_deviation(st, _cosine)[0]
        bag_dev[i] = _sup_deviation(st, bagnold_velocity)[0]
        if r >= 2.0:
            pred[i] = bagnold_deviation_prediction(float(r))
        N[i], err[i] = st.N, st.error_estimate
    return ProfileDeviation(R=Rv, cosine=cos_dev, bagnold=bag_dev,
                            cosine_onset_rate=onset_expansion(beta).profile_rate,
                            cosine_tall_limit=_sin_minus_bagnold_sup(), bagnold_prediction=pred,
                            N=N, error_estimate=err)


def shape_measures(state: SteadyState) -> tuple[float, float]:
    """Two signed curvature measures of the normalised profile ``u(x) = v(xH)/v(0)``.

    * ``chord``: ``int_0^1 (u - (1 - x)) dx = <v>/v_s - 1/2 = int x g / int g - 1/2``
      (> 0 concave down as in Bagnold, < 0 concave up as the cosine; -> 1/2 - 2/pi
      at onset, 1/10 for Bagnold);
    * ``quadratic``: the least-squares coefficient c of ``u - (1 - x) ~ c x (1 - x)``.

    (The mean of ``v''`` is useless: it equals ``mu g(0)/H > 0`` for every profile.)
    """
    H = state.problem.H
    g = state.g
    chord = state.first_moment() / (H * state.integral(g)) - 0.5
    u, _ = _normalised_velocity(state)
    x = state.z / H
    wts = x * (1 - x)
    quad = state.integral((u - (1 - x)) * wts) / state.integral(wts * wts)
    return float(chord), float(quad)


@dataclass(frozen=True, repr=False, eq=False)
class CurvatureChange(Result):
    """Where the normalised Eq. 18 profile turns from concave up to concave down.

    Attributes
    ----------
    R_chord : float
        Root of the ``chord`` measure of :func:`shape_measures` (``<v> = v_s/2``).
    R_quadratic : float
        Root of the ``quadratic`` measure.
    xtol : float
        Root-finding tolerance in R.
    N : int
        Resolution of the solution at ``R_chord``.
    error_estimate : float
        Relative error of ``R_chord``: ``xtol`` plus the effect of the solutions'
        error on the root, over ``R_chord``.
    """

    record_report = {"N": "xtol", "error_estimate": "N"}

    R_chord: float
    R_quadratic: float
    xtol: float
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: brentq converged (it raises otherwise)
        return {"converged": True,
                "message": f"curvature changes sign at R = {self.R_chord:.10g} (chord), {self.R_quadratic:.10g} (quadratic)"}


def curvature_sign_change_R(*, beta: float = BETA_GLASS_BEADS, branch: Branch | None = None,
                            xtol: float = 1e-10) -> CurvatureChange:
    """Locate the sign changes of :func:`shape_measures` along the Eq. 18 branch (brentq in ``[1.05, 20]``)."""
    xtol = check.in_range("xtol", xtol, 1e-13, 1e-2)
    br = branch_reaching(20.0, beta, branch)
    cache: dict[float, SteadyState] = {}

    def st(r: float) -> SteadyState:
        if r not in cache:
            cache[r] = br.solve_at(r, 1e-12)
        return cache[r]

    roots = []
    for k in range(2):
        roots.append(brentq(lambda r, k=k: shape_measures(st(r))[k], 1.05, 20.0, xtol=xtol))
    s = st(roots[0])
    # d(measure)/dR at the root converts the solution error into an error in R
    h = 1e-4
    slope = (shape_measures(br.solve_at(roots[0] + h, 1e-12))[0] - shape_measures(br.solve_at(roots[0] - h, 1e-12))[0]) / (2 * h)
    err = relative_error(xtol + s.error_estimate / max(abs(slope), 1e-300), roots[0])
    return CurvatureChange(R_chord=float(roots[0]), R_quadratic=float(roots[1]), xtol=xtol, N=s.N,
                           error_estimate=float(err))
