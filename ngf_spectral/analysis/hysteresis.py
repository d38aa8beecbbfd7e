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
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.incline import (  # the upper branch's solvers live with the incline's
    coexisting_flow,
    incline_problem,
    upper_branch_state,
)
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.model.rheology import GLASS_BEADS
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import froude_number
from ngf_spectral.solvers.eigen import leading_static_eigenvalue, spectrum
from ngf_spectral.solvers.fold import BranchTrace, FoldPoint, locate_fold, trace_branch
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["NormalForm", "HysteresisPoint", "HysteresisCurves", "normal_form", "hstart", "hstop_fold",
           "hysteresis_point", "hysteresis_curves", "flowing_branch", "canonical_scale", "maxwell_angle",
           "branch_froude", "hysteresis_figure_data", "thick_layer_constant", "BranchFroude", "HysteresisFigureData",
           "coexisting_flow", "upper_branch_state",
           "METHOD_FOLD", "METHOD_SUPERCRITICAL", "METHOD_NO_FLOW"]

METHOD_FOLD = "fold of the flowing branch (extended system)"
METHOD_SUPERCRITICAL = "supercritical onset: H_stop = H_start (Eq. 11)"
METHOD_NO_FLOW = "no flowing state up to H_max"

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


def _upper_state(rh: VelocityWeakeningRheology, theta_deg: float, H: float, z_top: float,
                 surface: str | RobinBC, base: str | RobinBC) -> tuple[Mesh, np.ndarray] | None:
    """A flowing state on the upper branch at H, by Newton from the local upper-branch profile; None if none."""
    st = upper_branch_state(rh, theta_deg, H, z_top=z_top, surface=surface, base=base)
    return None if st is None else (st.mesh, st.u)


def flowing_branch(rheology: VelocityWeakeningRheology, theta_deg: float, *, H_top: float | None = None,
                   z_top: float = 0.5, surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                   full: bool = True, ds_max: float = 0.04) -> BranchTrace:
    """The flowing branch from a thick layer ``H_top`` down through the fold (and, if ``full``, back along
    the unstable lower branch until it meets rest at H_start or returns above ``H_top``).

    ``H_top`` defaults to ``3 H_start`` (or, below theta_1, to the first of
    20, 40, 80, ... d with a flowing state).  Raises ConvergenceError if no
    flowing state is found up to 2000 d.  Traced in the scaled form
    (:func:`canonical_scale`) and returned in the units of ``rheology``.
    """
    rh = _check_rheology(rheology)
    canon, c = canonical_scale(rh)
    tr = _flowing_branch(canon, theta_deg, H_top=H_top, z_top=z_top, surface=surface, base=base, full=full,
                         ds_max=ds_max)
    return _rescaled_trace(tr, c, _problem(rh, theta_deg, 1.0, z_top, surface, base).with_H)


def canonical_scale(rheology: VelocityWeakeningRheology) -> tuple[VelocityWeakeningRheology, float]:
    """``(same law with glass beads' b and phi, c)``: a flowing state of ``rheology`` is ``c`` times its.

    ``b`` and ``phi`` enter the steady problem only through ``I = c_I g/s`` measured in units of
    ``I0 = Delta mu/b``, i.e. through ``g b/sqrt(phi)`` (the law depends on ``I/I0`` only, and
    ``K (I0 + I) = Delta mu (1 + I/I0)/(A^2 (mu2 - mu))``): H_start, H_stop, the growth rates and
    the fold's null vector are independent of them exactly, and ``g`` scales with
    ``sqrt(phi)/b``.  The branch and the fold are therefore solved at glass beads' ``b, phi``
    (g of order one): at ``phi = 1e-100`` (g ~ 1e-50) the extended systems had condition
    numbers ~1e100 and at ``1e-300`` the trivial-state test failed.
    """
    m = rheology.material
    if m.b == GLASS_BEADS.b and m.phi == GLASS_BEADS.phi:
        return rheology, 1.0
    canon = VelocityWeakeningRheology(m.replace(b=GLASS_BEADS.b, phi=GLASS_BEADS.phi), rheology.delta_mu,
                                      rheology.width)
    c = (GLASS_BEADS.b / math.sqrt(GLASS_BEADS.phi)) * (math.sqrt(m.phi) / m.b)
    return canon, c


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


def _branch_start(rh: VelocityWeakeningRheology, theta_deg: float, H_top: float | None, z_top: float,
                  surface: str | RobinBC, base: str | RobinBC) -> tuple[Mesh, np.ndarray, float]:
    """``(mesh, u, H0)``: where a trace of the flowing branch starts (``3 H_start`` by default,
    doubled until a flowing state is found); its mesh is kept along the trace and for the fold."""
    Hs, _ = hstart(rh, theta_deg, surface=surface, base=base)
    H0 = H_top if H_top is not None else (3.0 * Hs if math.isfinite(Hs) else 20.0)
    start = _upper_state(rh, theta_deg, H0, z_top, surface, base)
    while start is None and H_top is None and H0 < _H_MAX:
        H0 *= 2.0
        start = _upper_state(rh, theta_deg, H0, z_top, surface, base)
    if start is None:
        raise ConvergenceError(f"no flowing state found at theta = {theta_deg:g} deg up to H = {H0:g} d",
                               suggestion="the angle may be below the thick-layer stopping angle (maxwell_angle)")
    return start[0], start[1], H0


def _flowing_branch(rh: VelocityWeakeningRheology, theta_deg: float, *, H_top: float | None, z_top: float,
                    surface: str | RobinBC, base: str | RobinBC, full: bool, ds_max: float) -> BranchTrace:
    """:func:`flowing_branch` without the scaling."""
    if rh.delta_mu == 0:
        raise ValueError("delta_mu = 0 has no fold (the Jop law, supercritical): use ngf_spectral.analysis.incline")
    mesh, u, H0 = _branch_start(rh, theta_deg, H_top, z_top, surface, base)
    family = _problem(rh, theta_deg, H0, z_top, surface, base).with_H
    turned: list[int] = []

    def stop(H: float, g: np.ndarray) -> str | None:
        if H > 1.01 * H0:
            return "returned above H_top"
        if not full and turned:
            return "past the fold"
        return None

    def stop_tracking(H: float, g: np.ndarray, _last: list[float] = [H0]) -> str | None:  # noqa: B006
        if H > _last[0] and not turned:
            turned.append(1)
        _last[0] = H
        return stop(H, g)

    return trace_branch(family, mesh, u, H0, -1.0, stop=stop_tracking, ds_max=ds_max)


def hstop_fold(rheology: VelocityWeakeningRheology, theta_deg: float, *, z_top: float = 0.5,
               surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
               full_branch: bool = False, ds_max: float = 0.04) -> HysteresisPoint:
    """H_start and H_stop at one angle (module notes); ``delta_mu = 0`` gives ``H_stop = H_start`` (Eq. 11).

    ``full_branch`` keeps tracing the unstable lower branch to rest; ``ds_max`` is the largest
    arclength step of the trace (:func:`flowing_branch`), which only affects the trace, not the fold.
    """
    rh = _check_rheology(rheology)
    theta = check.angle_deg("theta_deg", theta_deg)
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
    canon, c = canonical_scale(rh)  # thresholds are independent of b and phi: solve where g ~ 1
    try:
        tr = _flowing_branch(canon, theta, H_top=None, z_top=z_top, surface=surface, base=base,
                             full=full_branch, ds_max=ds_max)
    except ConvergenceError as e:
        if math.isfinite(Hs):
            # rest is unstable above H_start and mu_loc -> mu2 > mu has a stable upper branch: the
            # layer flows, so "no flowing state" would be a wrong answer -- the search failed
            return HysteresisPoint(theta, Hs, math.nan, Hs_err, math.inf, METHOD_NO_FLOW, N=0, converged=False,
                                   message=f"no flowing state found although rest is unstable above H_start: {e}",
                                   error_estimate=math.inf)
        return HysteresisPoint(theta, Hs, math.inf, Hs_err, 0.0, METHOD_NO_FLOW, N=0, converged=True, message=str(e),
                               error_estimate=relative_error(Hs_err, Hs))
    user_family = _problem(rh, theta, 1.0, z_top, surface, base).with_H
    if not tr.turning_points:
        return HysteresisPoint(theta, Hs, math.nan, Hs_err, math.inf, METHOD_FOLD, N=tr.N, converged=False,
                               message=f"the branch did not turn: {tr.message}", error_estimate=math.inf, fold=None,
                               trace=_rescaled_trace(tr, c, user_family))
    i = tr.turning_points[0]
    pa, pb = tr.points[i], tr.points[i]
    sig = tr.sigma
    change = np.flatnonzero(np.sign(sig[1:]) != np.sign(sig[:-1]))
    if change.size:
        # start where the leading eigenvalue, interpolated between the two points around its sign
        # change, vanishes: next to a fold that sits close to rest the turning point itself may lie
        # on the lower branch, from which Newton can slide to the branch point at H_start
        j = int(change[0])
        pa, pb = tr.points[j], tr.points[j + 1]
    t = pa.sigma / (pa.sigma - pb.sigma) if pa.sigma != pb.sigma else 0.0
    u0, H0 = pa.u + t * (pb.u - pa.u), pa.H + t * (pb.H - pa.H)
    family = pa.mesh.problem.with_H
    try:
        fold = locate_fold(family, pa.mesh, u0, H0)
    except ConvergenceError as e:
        return HysteresisPoint(theta, Hs, math.nan, Hs_err, math.inf, METHOD_FOLD, N=tr.N, converged=False, message=str(e),
                               error_estimate=math.inf, fold=None, trace=_rescaled_trace(tr, c, user_family))
    return HysteresisPoint(theta, Hs, fold.H, Hs_err, fold.H_error, METHOD_FOLD, N=fold.N, converged=fold.converged,
                           message=fold.message, error_estimate=_relative(Hs, Hs_err, fold.H, fold.H_error),
                           fold=_rescaled_fold(fold, c, user_family), trace=_rescaled_trace(tr, c, user_family))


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

    The fold Newton runs on the mesh the trace would keep (:func:`_branch_start`), started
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
        mesh, _, H0 = _branch_start(canon, theta, None, z_top, surface, base)
        family = _problem(canon, theta, H0, z_top, surface, base).with_H
        H = prev.fold.H
        m = mesh.with_problem(family(H))
        fold = locate_fold(family, m, prev.fold.mesh.transfer(prev.fold.u / c, m), H,
                           prev.fold.mesh.transfer(prev.fold.v, m))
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

    From the second angle on, the fold is continued from the previous angle's
    (:func:`_continued_fold`: the same H_stop, ~8x faster, and no ``trace`` in the point);
    where that fails the angle is traced like the first.
    """
    rh = _check_rheology(rheology)
    th = np.atleast_1d(check.real_array("theta_deg", theta_deg)).astype(float)
    pts: list[HysteresisPoint] = []
    for t in th:
        prev = next((p for p in reversed(pts) if p.fold is not None), None)
        pt = _continued_fold(rh, float(t), prev, z_top, surface, base) if prev is not None else None
        pts.append(pt if pt is not None else hstop_fold(rh, float(t), z_top=z_top, surface=surface, base=base))
    ok = all(p.converged for p in pts)
    errs = [p.error_estimate for p in pts if math.isfinite(p.error_estimate)]
    return HysteresisCurves(th, np.array([p.hstart_over_d for p in pts]), np.array([p.hstop_over_d for p in pts]),
                            pts, {"delta_mu": rh.delta_mu, "width": rh.width, **{
                                k: getattr(rh.material, k) for k in ("mu_s", "mu2", "b", "A", "phi")}},
                            N=max((p.N for p in pts), default=0), converged=ok,
                            message="all angles converged" if ok else "some angles did not converge (see points)",
                            error_estimate=max(errs, default=0.0))


def maxwell_angle(rheology: VelocityWeakeningRheology, theta_deg_bracket: tuple[float, float] | None = None
                  ) -> tuple[float, float]:
    """``(theta_M in degrees, error bound)``: thick flowing layers need ``int_0^{I_u} I h(I) dI >= 0``.

    In the base boundary layer of a thick layer the pressure is locally
    constant, so ``g'' + f(g) = 0`` is autonomous; a front from the upper
    fixed point ``g_u`` (where ``g' -> 0``) to ``g = 0`` at the base has
    ``g'(H)^2/2 = int_0^{g_u} f dg``, which must be >= 0.  With ``g = s I/c_I``
    that is ``int_0^{I_u} I (I0 + I)(mu - mu_loc(I)) dI >= 0``, independent of
    the depth: the root in ``(mu_m, mu_s)`` is the thick-layer stopping
    friction.  Adaptive quadrature (scipy quad, rtol 1e-13) and Brent's root.
    """
    from scipy.integrate import quad
    from scipy.optimize import brentq

    rh = canonical_scale(_check_rheology(rheology))[0]  # theta_M is independent of b and phi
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
    mu_M, mu_M2 = root(1e-14 * scale), root(1e-11 * scale)
    theta = math.degrees(math.atan(mu_M))
    return theta, abs(theta - math.degrees(math.atan(mu_M2))) + 1e-13 * theta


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
    from ngf_spectral.model.rheology import GLASS_BEADS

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
