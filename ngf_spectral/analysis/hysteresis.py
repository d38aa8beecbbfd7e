"""Hysteresis: H_start and H_stop from one nonlocal model (issue 13).

With the velocity-weakening law of
:mod:`ngf_spectral.model.velocity_weakening` the layer has two thresholds:

* **H_start(theta)** -- rest ``g = 0`` loses linear stability.  The
  linearisation about rest is Jop's for every ``delta_mu``, so this is the
  paper's eigenproblem (Eqs. 10-11; any Robin BCs through the one policy
  :func:`ngf_spectral.analysis.hstop.stopping_height`): ``inf`` at or below
  ``theta_1 = arctan mu_s``.
* **H_stop(theta)** -- the thinnest layer with a flowing steady state: the
  fold of the flowing branch, solved for directly as a regular point of the
  extended system (:func:`ngf_spectral.solvers.fold.locate_fold`), from the
  turning point of a pseudo-arclength trace that starts on the stable upper
  branch of a thick layer and goes down in H.

The bifurcation from rest at H_start is transcritical (one-sided, g > 0);
its normal form, from the steady equation projected on the critical mode
``phi`` (the solvability condition behind the onset slope of Eq. 18), is ::

    d eps/dt = kappa (lambda_1'(H_start) (H - H_start) eps + c2 eps^2),
    c2 = int f2 phi^3 dz / int phi^2 dz,    f2 = (1/2) d2f/dg2 (0, s) = K c_I h'(0) / s,

with ``h'(0) = mu - mu2 + alpha I0/I_w`` (module notes of the rheology).
``c2 < 0`` is supercritical (flowing states for H > H_start, Jop's case,
``h'(0) = mu - mu2 < 0``); ``c2 > 0`` subcritical: the branch leaves rest
*backwards*, unstable, turns at the fold H_stop < H_start and returns as the
stable upper branch.  Because ``alpha >= b I_w`` whenever the law dips,
``alpha I0/I_w >= Delta mu > mu2 - mu``: every ``delta_mu > 0`` is
subcritical at every angle of the flowing range, and the sign changes exactly
at ``delta_mu = 0`` (where the fold merges with H_start).

Thick layers: below ``theta_1`` rest never starts, while flowing layers
persist down to the angle at which the base boundary layer -- a front from
the upper branch to rest, ``g'' + f(g) = 0`` at the base pressure -- ceases
to exist: ``int_0^{g_u} f dg = 0`` (a Maxwell condition,
:func:`maxwell_angle`).  That angle lies *above* ``arctan mu_m``, so
``theta_stop(inf) = theta_M``, not ``arctan mu_m``; between them no thick layer
flows.  Near it ``H_stop ~ C/(tan theta - mu_M)`` (:func:`thick_layer_constant`,
an energy balance across the base front; notebook derivations/05_hysteresis.py).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.incline import (  # the upper branch's states live with the incline's
    coexisting_flow,
    incline_problem,
    upper_branch_state,
)
from ngf_spectral.analysis.weakening_branch import (
    canonical_scale,
    weakening_branch,
)
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.model.rheology import GLASS_BEADS, Material
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import froude_number
from ngf_spectral.solvers.eigen import leading_static_eigenvalue, spectrum
from ngf_spectral.solvers.fold import FOLD_CHECK_REFINEMENT, BranchTrace, FoldPoint, locate_fold
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["NormalForm", "HysteresisPoint", "HysteresisCurves", "normal_form", "hstart", "hstop_fold",
           "hysteresis_point", "hysteresis_curves", "flowing_branch", "canonical_scale", "maxwell_angle",
           "branch_froude", "hysteresis_figure_data", "thick_layer_constant", "BranchFroude", "HysteresisFigureData",
           "coexisting_flow", "upper_branch_state",
           "METHOD_FOLD", "METHOD_SUPERCRITICAL", "METHOD_NO_FLOW", "METHOD_UNKNOWN", "unknown_or_point"]

METHOD_FOLD = "fold of the flowing branch (extended system)"
METHOD_SUPERCRITICAL = "supercritical onset: H_stop = H_start (Eq. 11)"
METHOD_NO_FLOW = "no flowing state at any H"
METHOD_UNKNOWN = "unknown: the flowing branch could not be constructed"

_H_MAX = 2000.0


@dataclass(frozen=True, repr=False, eq=False)
class NormalForm(Result):
    """Normal form ``d eps/dt = kappa (lambda1_H (H - H_start) eps + c2 eps^2)`` at H_start.

    ``eps`` is the amplitude of the critical mode ``phi`` (max |phi| = 1).
    Attributes: ``hstart`` (d), ``lambda1_H`` (``d lambda_1/dH`` at H_start,
    1/d^3), ``c2`` (1/(d^2 sqrt(G/d))), ``c2_sign_closed_form`` (sign of
    ``h'(0)``), ``subcritical``, ``N`` and ``error_estimate`` (of ``c2``,
    from two resolutions), ``converged``, ``message``.
    """

    record_report = {"N": "subcritical", "error_estimate": "N", "converged": "error_estimate", "message": "converged"}

    hstart: float
    lambda1_H: float
    c2: float
    c2_sign_closed_form: float
    subcritical: bool

    def amplitude(self, H: float) -> float:
        """Steady amplitude ``eps = -lambda1_H (H - H_start)/c2`` of the bifurcating branch."""
        return -self.lambda1_H * (H - self.hstart) / self.c2


def _problem(rheology: VelocityWeakeningRheology, theta_deg: float, H: float, z_top: float,
             surface: str | RobinBC, base: str | RobinBC) -> FluidityProblem:
    return incline_problem(rheology, theta_deg, H, z_top=z_top, surface=surface, base=base)


def _relative(h1: float, e1: float, h2: float, e2: float) -> float:
    """The larger relative error of two thicknesses with absolute bounds (the report's meaning)."""
    return max(relative_error(e1, h1), relative_error(e2, h2))


def _check_rheology(rheology: object) -> VelocityWeakeningRheology:
    if not isinstance(rheology, VelocityWeakeningRheology):
        raise ValueError(f"rheology must be a VelocityWeakeningRheology, got {rheology!r}")
    return rheology


def hstart(rheology: VelocityWeakeningRheology, theta_deg: float, *, surface: str | RobinBC = "neumann",
           base: str | RobinBC = "dirichlet") -> tuple[float, float]:
    """``(H_start/d, error bound)``: loss of stability of rest (Eqs. 10-11, any Robin BCs; inf below theta_1)."""
    res = stopping_height(_check_rheology(rheology), theta_deg, surface=surface, base=base)
    h = res.hstop_over_d
    return h, res.error_estimate * h if 0.0 < h < math.inf else 0.0


def _f2_coefficient(rheology: VelocityWeakeningRheology, theta_deg: float) -> float:
    """``K c_I h'(0)``: ``f2 = (1/2) f_gg(0, s)`` is this over ``s`` (Jop: ``-b_coef``)."""
    m = rheology.material
    mu = math.tan(math.radians(theta_deg))
    K = m.b / (m.A**2 * (m.mu2 - mu))
    c_I = mu / math.sqrt(m.phi * math.cos(math.radians(theta_deg)))
    slope = rheology.alpha * m.I0 / rheology.I_w if rheology.delta_mu > 0 else 0.0
    return K * c_I * (mu - m.mu2 + slope)


def normal_form(rheology: VelocityWeakeningRheology, theta_deg: float, *, z_top: float = 0.5,
                surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet") -> NormalForm:
    """The normal form at H_start (module notes): ``c2`` by quadrature of ``f2 phi^3``.

    ``phi`` is the static eigenfunction at H_start from the Chebyshev
    eigen solver (sqrt coordinate, so ``1/s`` is integrable to round-off also
    for ``z_top = 0``); ``lambda1_H`` by a Richardson-extrapolated central
    difference of the leading static eigenvalue.  Raises ValueError at or
    below theta_1 (there is no H_start).
    """
    rh = _check_rheology(rheology)
    Hs, _ = hstart(rh, theta_deg, surface=surface, base=base)
    if not (math.isfinite(Hs) and Hs > 0):
        raise ValueError(f"theta_deg = {theta_deg!r} is outside the valid range "
                         f"({rh.theta_range_deg[0]:.6g}, {rh.theta_range_deg[1]:.6g}) where H_start is finite")
    p = _problem(rh, theta_deg, Hs, z_top, surface, base)
    K2 = _f2_coefficient(rh, theta_deg)
    values = []
    for n in (24, 36):
        sp = spectrum(p, modes=1, n=n, coordinate="sqrt")
        phi = sp.eigenfunctions[:, 0]
        mesh = sp.mesh
        values.append(K2 * mesh.integrate_rsq(phi**3) / float(mesh.quadrature_weights @ (phi * phi)))
        N = sp.N

    def lam(H: float) -> float:
        return leading_static_eigenvalue(Mesh(p.with_H(H), [0.0, 1.0], 32, "linear"))

    def dl(h: float) -> float:
        return (lam(Hs * (1 + h)) - lam(Hs * (1 - h))) / (2 * h * Hs)

    d1, d2 = dl(1e-3), dl(5e-4)
    lam_H = (4 * d2 - d1) / 3
    c2 = values[-1]
    err = abs(values[-1] - values[0]) + 1e-13 * abs(c2)
    sign = float(np.sign(K2))
    return NormalForm(Hs, lam_H, c2, sign, bool(c2 > 0), N=N, error_estimate=err, converged=True,
                      message=f"normal form at H_start = {Hs:.6g} d: {'sub' if c2 > 0 else 'super'}critical")


@dataclass(frozen=True, repr=False, eq=False)
class HysteresisPoint(Result):
    """H_start and H_stop at one angle, with their reports.

    Attributes
    ----------
    theta_deg, hstart_over_d, hstop_over_d : float
        Thicknesses in d (``inf`` when rest never starts / no flow up to H_max).
    hstart_error, hstop_error : float
        Absolute error bounds (d).
    method : str
        How H_stop was found (METHOD_FOLD, METHOD_SUPERCRITICAL, METHOD_NO_FLOW).
    N : int
        Degree of the finer fold mesh (0 if none).
    converged : bool
    message : str
    error_estimate : float
        The larger relative error of the two thicknesses (inf when H_stop was not found).
    fold : FoldPoint or None
    trace : BranchTrace or None
    """

    record_report = {"N": "method", "converged": "N", "message": "converged", "error_estimate": "message"}

    theta_deg: float
    hstart_over_d: float
    hstop_over_d: float
    hstart_error: float
    hstop_error: float
    method: str
    fold: FoldPoint | None = field(default=None, repr=False)
    trace: BranchTrace | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, object]:
        return {"theta_deg": self.theta_deg, "hstart_over_d": self.hstart_over_d,
                "hstop_over_d": self.hstop_over_d, "hstart_error": self.hstart_error,
                "hstop_error": self.hstop_error, "method": self.method, "N": self.N,
                "converged": self.converged, "message": self.message}




def flowing_branch(rheology: VelocityWeakeningRheology, theta_deg: float, *, H_top: float | None = None,
                   z_top: float = 0.5, surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                   full: bool = True, ds_max: float = 0.04) -> BranchTrace:
    """The flowing branch from a thick layer ``H_top`` down through the fold (and, if ``full``, back along
    the unstable lower branch until it meets rest at H_start or returns above ``H_top``).

    ``H_top`` defaults to ``3 H_start`` (20 d below theta_1).  The branch is constructed
    (:func:`ngf_spectral.analysis.weakening_branch.weakening_branch`: the tall-layer state by a
    homotopy from Jop's law, then pseudo-arclength in H with a new mesh where the state
    sharpens).  Raises ConvergenceError when it cannot be; returned in the units of ``rheology``.
    """
    rh = _check_rheology(rheology)
    if rh.delta_mu == 0:
        raise ValueError("delta_mu = 0 has no fold (the Jop law, supercritical): use ngf_spectral.analysis.incline")
    ds_max = _check_ds_max(ds_max)
    tr = weakening_branch(rh, theta_deg, z_top=z_top, surface=surface, base=base, ds_max=ds_max,
                          H_top=H_top).trace
    return tr if full else _through_fold(tr)


def _through_fold(tr: BranchTrace) -> BranchTrace:
    """The trace cut one point past its first turn (the stable branch and the fold)."""
    if not tr.turning_points:
        return tr
    k = tr.turning_points[0] + 2
    return dataclasses.replace(tr, points=tr.points[:k], turning_points=tr.turning_points[:1],
                               stop_reason="past the fold", message="past the fold")


def _check_ds_max(ds_max: float) -> float:
    return check.in_range("ds_max", ds_max, 1e-4, 0.2)


def _rescaled_trace(tr: BranchTrace, c: float, family: Callable[[float], FluidityProblem]) -> BranchTrace:
    """A trace of the scaled problem in the user's units: states times ``c``, the user's meshes."""
    if c == 1.0:
        return tr
    points = [dataclasses.replace(p, u=p.u * c, mesh=p.mesh.with_problem(family(p.H))) for p in tr.points]
    return dataclasses.replace(tr, points=points)


def _rescaled_fold(fold: FoldPoint, c: float, family: Callable[[float], FluidityProblem]) -> FoldPoint:
    """The fold of the scaled problem in the user's units (the null vector is unchanged: J is)."""
    if c == 1.0:
        return fold
    return dataclasses.replace(fold, u=fold.u * c, mesh=fold.mesh.with_problem(family(fold.H)))


def _fold_from_trace(tr: BranchTrace, i: int) -> tuple[float, float]:
    """``(H, bound)`` of a fold from the trace alone: the vertex of the parabola ``H(g(0))``
    through the turn's three points, with the distance to the lowest traced point as the bound."""
    lo, hi = max(i - 1, 0), min(i + 2, len(tr.points))
    H = tr.H[lo:hi]
    g0 = np.array([p.g[0] for p in tr.points[lo:hi]])
    h_min = float(np.min(tr.H))
    if H.size == 3:
        c = np.polyfit(g0, H, 2)
        if c[0] > 0:
            vertex = float(c[2] - c[1] ** 2 / (4 * c[0]))
            if 0.0 < vertex <= h_min:
                return vertex, h_min - vertex
    return h_min, math.inf


def hstop_fold(rheology: VelocityWeakeningRheology, theta_deg: float, *, z_top: float = 0.5,
               surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
               full_branch: bool = False, ds_max: float = 0.04) -> HysteresisPoint:
    """H_start and H_stop at one angle (module notes); ``delta_mu = 0`` gives ``H_stop = H_start`` (Eq. 11).

    H_stop is the thinnest layer on the branch of flowing states, constructed from the
    tall layer down (:func:`ngf_spectral.analysis.weakening_branch.weakening_branch`): the
    fold, solved for directly (:func:`ngf_spectral.solvers.fold.locate_fold`) from the
    branch's turn, or -- when that solve fails -- the vertex through the traced turn,
    reported not converged unless its bound meets 1e-6.  A branch that comes down to rest
    without turning is the supercritical case: ``H_stop = H_start`` (METHOD_SUPERCRITICAL).
    Below the Maxwell angle (:func:`maxwell_angle`, less its error) and below theta_1 no
    layer flows: ``H_stop = inf``, an answer.  ``full_branch`` keeps the whole trace;
    ``ds_max`` (in ``[1e-4, 0.2]``) is the trace's largest arclength step, which changes
    the trace's points, not the fold (the fold is solved for).

    Raises
    ------
    ConvergenceError
        When the branch cannot be constructed (the reason says where it failed): an
        unknown, never "no flow".
    """
    rh = _check_rheology(rheology)
    theta = check.angle_deg("theta_deg", theta_deg)
    ds_max = _check_ds_max(ds_max)
    Hs, Hs_err = hstart(rh, theta, surface=surface, base=base)
    if rh.delta_mu == 0.0 or Hs == 0.0:
        return HysteresisPoint(theta, Hs, Hs, Hs_err, Hs_err, METHOD_SUPERCRITICAL, N=0, converged=True,
                               message="delta_mu = 0: Jop law, supercritical onset" if rh.delta_mu == 0 else
                               "theta >= theta_2: every layer flows", error_estimate=relative_error(Hs_err, Hs))
    if math.tan(math.radians(theta)) <= rh.mu_m:
        # mu <= min mu_loc: f = K g h(I) < 0 for every g > 0, so g'' > 0 and no positive g meets
        # the Robin conditions -- rest at every H, an answer (it raised "mu = ... is outside")
        return HysteresisPoint(theta, Hs, math.inf, Hs_err, 0.0, METHOD_NO_FLOW, N=0, converged=True,
                               message=f"tan theta <= mu_m = mu_s - delta_mu = {rh.mu_m:.6g}: no flowing state at any H",
                               error_estimate=relative_error(Hs_err, Hs))
    tM, tM_err = maxwell_angle(rh)
    if not math.isfinite(Hs) and theta < tM - tM_err:
        return HysteresisPoint(theta, Hs, math.inf, Hs_err, 0.0, METHOD_NO_FLOW, N=0, converged=True,
                               message=f"theta below the Maxwell angle {tM:.6g} deg and theta_1: no layer flows "
                               "at any H", error_estimate=relative_error(Hs_err, Hs))
    canon, c = canonical_scale(rh)  # thresholds are independent of b and phi: solve where g ~ 1
    br = weakening_branch(canon, theta, z_top=z_top, surface=surface, base=base, ds_max=ds_max, scaled=True)
    if not br.converged:
        raise ConvergenceError(f"H_stop at theta = {theta:g} deg is unknown: the flowing branch is {br.message}")
    # the thinnest flowing layer lies on the trace that comes lowest (the tall layer's, or for a
    # wide bump's S-shape possibly the one from onset)
    turned = [t for t in br.traces if t.turning_points]
    tr = min(turned, key=lambda t: float(np.min(t.H))) if turned else br.trace
    user_family = _problem(rh, theta, 1.0, z_top, surface, base).with_H
    shown = _rescaled_trace(br.trace if full_branch else _through_fold(br.trace), c, user_family)
    if not tr.turning_points:
        if br.reaches_rest:
            return HysteresisPoint(theta, Hs, Hs, Hs_err, Hs_err, METHOD_SUPERCRITICAL, None, shown, N=tr.N,
                                   converged=True, message="supercritical onset: the branch comes down to rest at "
                                   "H_start without a fold", error_estimate=relative_error(Hs_err, Hs))
        raise ConvergenceError(f"H_stop at theta = {theta:g} deg is unknown: the branch did not turn ({tr.message})")
    i = tr.turning_points[int(np.argmin([tr.H[k] for k in tr.turning_points]))]  # the lowest fold
    pa, pb = tr.points[i], tr.points[i]
    # the growth rates of the points around the turn only (each an eigen-solve, done on demand)
    # (in order, up to the first sign change: each is a dense eigen-solve, the later ones unused)
    near = tr.points[max(i - 2, 0) : i + 4]
    change = next((k for k in range(len(near) - 1) if np.sign(near[k + 1].sigma) != np.sign(near[k].sigma)), None)
    if change is not None:
        # start where the leading eigenvalue, interpolated between the two points around its sign
        # change, vanishes: next to a fold that sits close to rest the turning point itself may lie
        # on the lower branch, from which Newton can slide to the branch point at H_start
        pa, pb = near[change], near[change + 1]
    t = pa.sigma / (pa.sigma - pb.sigma) if pa.sigma != pb.sigma else 0.0
    if pa.u.size != pb.u.size or pa.mesh.N != pb.mesh.N:  # the two sides of a re-meshing
        pb = dataclasses.replace(pb, u=pb.mesh.transfer(pb.u, pa.mesh), mesh=pa.mesh)
    u0, H0 = pa.u + t * (pb.u - pa.u), pa.H + t * (pb.H - pa.H)
    family = pa.mesh.problem.with_H
    fold: FoldPoint | None
    try:
        fold = locate_fold(family, pa.mesh, u0, H0)
        if not min(tr.H) * (1 - 0.05) <= fold.H <= min(tr.H) * (1 + 1e-9) + fold.H_error:
            raise ConvergenceError(f"the fold solve landed at H = {fold.H:.6g}, away from the traced turn "
                                   f"at {min(tr.H):.6g}")
    except ConvergenceError as e:
        H, bound = _fold_from_trace(tr, i)
        ok = bound <= 1e-6 * H
        return HysteresisPoint(theta, Hs, H, Hs_err, bound, METHOD_FOLD, None, shown, N=tr.N, converged=ok,
                               message=f"fold from the traced turn (the direct solve failed: {e})",
                               error_estimate=_relative(Hs, Hs_err, H, bound))
    H_stop = min(fold.H, Hs) if math.isfinite(Hs) else fold.H
    return HysteresisPoint(theta, Hs, H_stop, Hs_err, fold.H_error, METHOD_FOLD, _rescaled_fold(fold, c, user_family),
                           shown, N=fold.N, converged=fold.converged, message=fold.message,
                           error_estimate=_relative(Hs, Hs_err, fold.H, fold.H_error))


hysteresis_point = hstop_fold


@dataclass(frozen=True, repr=False, eq=False)
class HysteresisCurves(Result):
    """H_start(theta) and H_stop(theta) with one report per angle (``points``)."""

    record_report = {"N": "parameters", "converged": "N", "message": "converged", "error_estimate": "message"}

    theta_deg: np.ndarray
    hstart_over_d: np.ndarray
    hstop_over_d: np.ndarray
    points: list[HysteresisPoint]
    parameters: dict[str, float]


def _continued_fold(rh: VelocityWeakeningRheology, theta: float, prev: HysteresisPoint, z_top: float,
                    surface: str | RobinBC, base: str | RobinBC) -> HysteresisPoint | None:
    """:func:`hstop_fold` at ``theta`` without its branch trace, or None (then trace).

    The fold Newton runs on the previous fold's mesh, started
    from the fold ``prev`` found at a neighbouring angle instead of from the trace's turning
    point: the same regular point of the same discrete extended system, so the same H_stop
    to the Newton tolerance (measured on the main job's 40 angles: 2e-15 relative), without
    the ~25 corrector steps and eigen-solves of a trace (issue 23).  None when Newton fails,
    or lands on no fold of a flowing state below H_start.
    """
    Hs, Hs_err = hstart(rh, theta, surface=surface, base=base)
    if prev.fold is None or rh.delta_mu == 0.0 or Hs == 0.0 or math.tan(math.radians(theta)) <= rh.mu_m:
        return None
    canon, c = canonical_scale(rh)
    try:
        family = _problem(canon, theta, prev.fold.H, z_top, surface, base).with_H
        H = prev.fold.H
        # the previous fold's own layout (the constructed branch re-meshes near the fold) at the
        # degree it was solved on before locate_fold's check refinement: starting from the checked
        # (fine) mesh itself compounded 1.5x per angle (5526 unknowns and 15 GB by the 12th angle)
        prev_mesh = prev.fold.mesh
        m = prev_mesh.refined(1.0 / FOLD_CHECK_REFINEMENT).with_problem(family(H))
        fold = locate_fold(family, m, prev_mesh.transfer(prev.fold.u / c, m), H, prev_mesh.transfer(prev.fold.v, m))
    except (ConvergenceError, ValueError):
        return None
    if not (fold.converged and 0.0 < fold.H < Hs):
        return None
    return HysteresisPoint(theta, Hs, fold.H, Hs_err, fold.H_error, METHOD_FOLD, N=fold.N, converged=fold.converged,
                           message=fold.message, error_estimate=_relative(Hs, Hs_err, fold.H, fold.H_error),
                           fold=_rescaled_fold(fold, c, _problem(rh, theta, 1.0, z_top, surface, base).with_H))


def hysteresis_curves(rheology: VelocityWeakeningRheology, theta_deg: np.ndarray | list[float], *,
                      z_top: float = 0.5, surface: str | RobinBC = "neumann",
                      base: str | RobinBC = "dirichlet") -> HysteresisCurves:
    """Both curves: :func:`hstop_fold` at every angle.

    An angle whose branch cannot be constructed is kept as an *unknown* point
    (``method = METHOD_UNKNOWN``, ``converged = False``, its H_stop ``nan`` with
    ``error_estimate = inf``, the reason in its message), the other angles are
    answered; the curves' ``error_estimate`` is the worst point's, unknowns included.
    From the second angle on, the fold is continued from the previous angle's
    (:func:`_continued_fold`: the same H_stop, ~8x faster, and no ``trace`` in the point);
    where that fails the angle is constructed like the first.
    """
    rh = _check_rheology(rheology)
    th = np.atleast_1d(check.real_array("theta_deg", theta_deg)).astype(float)
    pts: list[HysteresisPoint] = []
    for t in th:
        prev = next((p for p in reversed(pts) if p.fold is not None), None)
        pt = _continued_fold(rh, float(t), prev, z_top, surface, base) if prev is not None else None
        pts.append(pt if pt is not None else unknown_or_point(rh, float(t), z_top=z_top, surface=surface, base=base))
    ok = all(p.converged for p in pts)
    bad = [f"{p.theta_deg:g}" for p in pts if not p.converged]
    return HysteresisCurves(th, np.array([p.hstart_over_d for p in pts]), np.array([p.hstop_over_d for p in pts]),
                            pts, {"delta_mu": rh.delta_mu, "width": rh.width, **{
                                k: getattr(rh.material, k) for k in ("mu_s", "mu2", "b", "A", "phi")}},
                            N=max((p.N for p in pts), default=0), converged=ok,
                            message="all angles converged" if ok else f"not converged at theta = {', '.join(bad)} "
                            "deg (see points)", error_estimate=max((p.error_estimate for p in pts), default=0.0))


def unknown_or_point(rheology: VelocityWeakeningRheology, theta_deg: float, **kwargs: object) -> HysteresisPoint:
    """:func:`hstop_fold`, with a branch that cannot be constructed as an unknown point (not an error)."""
    try:
        return hstop_fold(rheology, theta_deg, **kwargs)  # type: ignore[arg-type]
    except ConvergenceError as e:
        Hs, Hs_err = hstart(rheology, theta_deg, surface=kwargs.get("surface", "neumann"),  # type: ignore[arg-type]
                            base=kwargs.get("base", "dirichlet"))  # type: ignore[arg-type]
        return HysteresisPoint(float(theta_deg), Hs, math.nan, Hs_err, math.inf, METHOD_UNKNOWN, N=0,
                               converged=False, message=f"unknown: {e}", error_estimate=math.inf)


def maxwell_angle(rheology: VelocityWeakeningRheology, theta_deg_bracket: tuple[float, float] | None = None
                  ) -> tuple[float, float]:
    """``(theta_M in degrees, error bound)``: thick flowing layers need ``int_0^{I_u} I h(I) dI >= 0``.

    In the base boundary layer of a thick layer the pressure is locally
    constant, so ``g'' + f(g) = 0`` is autonomous; a front from the upper
    fixed point ``g_u`` (where ``g' -> 0``) to ``g = 0`` at the base has
    ``g'(H)^2/2 = int_0^{g_u} f dg``, which must be >= 0.  With ``g = s I/c_I``
    that is ``int_0^{I_u} I (I0 + I)(mu - mu_loc(I)) dI >= 0``, independent of
    the depth: the root in ``(mu_m, mu_s)`` is the thick-layer stopping
    friction.  Adaptive quadrature (scipy quad, rtol 1e-13) and Brent's root; the bound is the
    spread of the roots at two quadrature tolerances (three, and ten times it, when quad reports
    round-off, as it does for small ``delta_mu``).
    """
    rh = canonical_scale(_check_rheology(rheology))[0]  # theta_M is independent of b and phi
    return _maxwell_angle_of(rh.material, rh.delta_mu, rh.width)


@functools.lru_cache(maxsize=64)
def _maxwell_angle_of(material: Material, delta_mu: float, width: float) -> tuple[float, float]:
    """:func:`maxwell_angle` of the law with these parameters, kept per law: every
    :func:`hstop_fold` asks for it (three Brent roots of adaptive quadratures, ~0.1 s), and the
    angles of one curve share one law (issue 23)."""
    from scipy.integrate import quad
    from scipy.optimize import brentq

    rh = VelocityWeakeningRheology(material, delta_mu, width)
    if rh.delta_mu == 0:
        return rh.theta_range_deg[0], 0.0
    m = rh.material
    if rh.mu_m * (1 + 1e-12) >= m.mu_s * (1 - 1e-12):
        # a dip of ~1e-12 relative (delta_mu = 1e-300 raised "mu = 0.3819... is outside the valid
        # range"): theta_M lies in (arctan mu_m, theta_1), an interval below the bracket's resolution
        t1, tm = rh.theta_range_deg[0], rh.theta_stop_inf_deg
        return 0.5 * (t1 + tm), 0.5 * (t1 - tm) + 1e-13 * t1

    def root(epsabs: float) -> float:
        def area(mu: float) -> float:
            Iu = rh.I_branches(mu)[1]
            return float(quad(lambda i: i * (m.I0 + i) * (mu - float(rh.mu_loc(i))), 0.0, Iu,
                              epsabs=epsabs, epsrel=1e-13, points=[rh.I_m], limit=200)[0])

        return float(brentq(area, rh.mu_m * (1 + 1e-12), m.mu_s * (1 - 1e-12), xtol=1e-15, rtol=1e-14))

    # the area is ~ I_u^3 I0 delta_mu; its quadrature error, at two tolerances, bounds the root's
    scale = rh.I_branches(m.mu_s * (1 - 1e-12))[1] ** 3 * m.I0 * rh.delta_mu
    with warnings.catch_warnings(record=True) as caught:
        # quad's "roundoff error is detected" at small delta_mu (a tiny area against its
        # integrand): restated in the bound below, not leaked as a bare IntegrationWarning
        warnings.simplefilter("always")
        mu_M, mu_M2 = root(1e-14 * scale), root(1e-11 * scale)
        mu_M3 = root(1e-8 * scale) if caught else mu_M2
    theta = math.degrees(math.atan(mu_M))
    spread = max(abs(theta - math.degrees(math.atan(v))) for v in (mu_M2, mu_M3))
    return theta, spread * (10.0 if caught else 1.0) + 1e-13 * theta


@dataclass(frozen=True, repr=False, eq=False)
class BranchFroude(Result):
    """Fr = mu int z g dz / H^(3/2) (Eq. 20) along a traced branch, with the leading growth rate."""

    record_report = {"N": "jop_Fr", "converged": "N", "message": "converged", "error_estimate": "message"}

    theta_deg: float
    H: np.ndarray
    Fr: np.ndarray
    sigma: np.ndarray
    hstart_over_d: float
    hstop_over_d: float
    jop_H: np.ndarray
    jop_Fr: np.ndarray


def branch_froude(rheology: VelocityWeakeningRheology, theta_deg: float, *, z_top: float = 0.5,
                  n_jop: int = 20) -> BranchFroude:
    """The bifurcation diagram Fr(H) through the fold at one angle (paper BCs), and Jop's branch beside it."""
    from ngf_spectral.analysis.incline import incline_curve

    pt = hstop_fold(rheology, theta_deg, z_top=z_top, full_branch=True, ds_max=0.01)
    tr = pt.trace
    if tr is None:
        raise ValueError(f"theta_deg = {theta_deg!r}: no flowing branch to draw ({pt.message})")
    mu = math.tan(math.radians(theta_deg))
    Fr = np.array([froude_number(p.mesh, p.g, mu) for p in tr.points])
    Hs = pt.hstart_over_d
    H_top = float(np.max(tr.H))
    jop_H = np.linspace(Hs, H_top, n_jop)[1:] if math.isfinite(Hs) else np.zeros(0)
    jop = incline_curve(rheology.material, theta_deg, jop_H, z_top=z_top) if jop_H.size else []
    jop_Fr = np.array([0.0, *[f.Fr for f in jop]]) if jop_H.size else np.zeros(0)
    jop_H = np.concatenate([[Hs], jop_H]) if jop_H.size else jop_H
    return BranchFroude(theta_deg, tr.H, Fr, tr.sigma, Hs, pt.hstop_over_d, jop_H, jop_Fr, N=tr.N, converged=pt.converged,
                        message=pt.message, error_estimate=pt.error_estimate)


@dataclass(frozen=True, repr=False, eq=False)
class HysteresisFigureData(Result):
    """What the hysteresis-curves figure shows: one :class:`HysteresisCurves` per delta_mu, and the
    thick-layer angles (theta_M, theta_m) of each."""

    record_report = {"N": "theta_stop_inf_deg", "converged": "N", "message": "converged", "error_estimate": "message"}

    curves: list[HysteresisCurves]
    theta_maxwell_deg: list[float]
    theta_stop_inf_deg: list[float]


def hysteresis_figure_data(delta_mus: tuple[float, ...] = (0.01, 0.02), n_theta: int = 30,
                           theta_max: float = 31.0) -> HysteresisFigureData:
    """Both curves for each ``delta_mu`` on angles from just above its Maxwell angle to ``theta_max``."""

    curves, tms, tis = [], [], []
    for dm in delta_mus:
        rh = VelocityWeakeningRheology(GLASS_BEADS, dm)
        tM, _ = maxwell_angle(rh)
        th = tM + (theta_max - tM) * np.linspace(0.0, 1.0, n_theta + 1)[1:] ** 2  # dense near theta_M
        curves.append(hysteresis_curves(rh, th))
        tms.append(tM)
        tis.append(rh.theta_stop_inf_deg)
    ok = all(c.converged for c in curves)
    return HysteresisFigureData(curves, tms, tis, N=max(c.N for c in curves), converged=ok,
                                message="all angles converged" if ok else "some angles did not converge",
                                error_estimate=max(c.error_estimate for c in curves))


def thick_layer_constant(rheology: VelocityWeakeningRheology) -> tuple[float, float]:
    """``(mu_M, C)`` of the thick-layer asymptote ``H_stop/d ~ C/(tan theta - mu_M)`` as ``theta -> theta_M+``.

    In ``I = c_I g/s`` the base boundary layer obeys ``I'' + I'/s^2 + K h(I) I = O(s^-4)``
    (from ``g = s I/c_I``, ``s^2 = z + z_top ~ H`` there).  Multiplying by ``I'`` and
    integrating from the upper state to the base (``I = 0``) gives
    ``I'(H)^2/2 = K A(mu) - (1/H) int I'^2 dz`` with the Maxwell area
    ``A(mu) = int_0^{I_u} I h dI``: flow needs the right side >= 0, so to leading order
    ``H_stop = int I'^2 dz/(K A'(mu_M)(mu - mu_M))``, the integral over the Maxwell front
    ``I'^2/2 = K int_I^{I_u} J h dJ``.  Quadratures by scipy ``quad``; ``A'`` by a central
    difference (step 1e-5 in mu).  A leading-order result: its relative correction is
    ``O(mu - mu_M)`` (measured in the tests and the notebook).
    """
    from scipy.integrate import quad

    # mu_M and C are independent of b and phi (canonical_scale); the quadratures' absolute
    # tolerances assume I of order one
    rh = canonical_scale(_check_rheology(rheology))[0]
    if rh.delta_mu == 0:
        raise ValueError("delta_mu = 0 has no thick-layer fold (the Jop law)")
    m = rh.material
    mu_M = math.tan(math.radians(maxwell_angle(rh)[0]))

    def h(i: float, mu: float) -> float:
        return (m.I0 + i) * (mu - float(rh.mu_loc(i)))

    def area(mu: float) -> float:
        Iu = rh.I_branches(mu)[1]
        return float(quad(lambda i: i * h(i, mu), 0.0, Iu, points=[rh.I_m], epsabs=1e-17, limit=200)[0])

    e = 1e-5
    dA = (area(mu_M + e) - area(mu_M - e)) / (2 * e)
    K = m.b / (m.A**2 * (m.mu2 - mu_M))
    Iu = rh.I_branches(mu_M)[1]

    def q(i: float) -> float:
        return float(quad(lambda j: j * h(j, mu_M), i, Iu, epsabs=1e-17, limit=200)[0])

    front = float(quad(lambda i: math.sqrt(max(2.0 * K * q(i), 0.0)), 0.0, Iu, limit=200)[0])
    return mu_M, front / (K * dA)
