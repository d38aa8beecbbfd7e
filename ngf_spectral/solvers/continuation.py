"""Continuation of the flowing branch from the bifurcation at H = H_stop.

``g = 0`` solves every steady problem, and near onset the flowing state has
an amplitude proportional to ``H/H_stop - 1``, so Newton from a crude guess or
natural-parameter stepping falls onto ``g = 0`` (docs/design.md, section 3).  The
branch is therefore

1. *started* at the bifurcation from the static state's critical
   eigenfunction ``phi`` and the weakly nonlinear amplitude: projecting the
   steady equation onto ``phi`` gives ``c = lambda_1 int phi^2 / (b int phi^3 /
   sqrt(z + z_top))`` for ``g ~ c phi`` (``lambda_1`` the small positive
   eigenvalue just above onset) -- valid for any Robin BCs;
2. *followed* by pseudo-arclength continuation in ``lambda = log(p/p_onset)``:
   a secant predictor, a corrector that solves the steady equations bordered
   by the arclength condition, step control from the Newton count (grow when
   easy, shrink when hard, halve on failure);
3. *checked* at every accepted point: positive inside the layer, not
   collapsing to ``g = 0``; folds (``d lambda/ds`` changing sign) and, if
   asked, branch points (a real eigenvalue of the linearisation crossing
   zero, located by bisection) are recorded.

The problem family is any callable ``p -> FluidityProblem``: ``p = H`` for a
dimensional layer, ``p = R`` for the scaled Eq. (18).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import FrozenResult, Report, report_of
from ngf_spectral.solvers.bvp import (
    FactorCache,
    NewtonReport,
    SteadyState,
    blas_capped,
    check_flowing,
    chord_batch,
    initial_state,
    jacobian,
    residual,
    resolution,
    solve_from,
)
from ngf_spectral.solvers.eigen import growth_rate, leading_static_eigenvalue, mesh_eigenvalues
from ngf_spectral.solvers.newton import damped_newton, dense_lu, max_abs_scale
from ngf_spectral.spectral.collocation import (
    Mesh,
    apriori_mesh,
    build_mesh,
    layer_breakpoints,
    relayout,
)

__all__ = ["BranchPoint", "Branch", "onset_state", "follow_branch", "march", "leading_order_guess", "solve_direct"]

Family = Callable[[float], FluidityProblem]
_EPS = np.finfo(float).eps
#: states the sweep predictor extrapolates through (cubic in log p: fewer
#: chord steps than the quadratic, measured on the 200-point Fr curve)
_NPRED = 4
#: Targets a sweep solves together by :func:`ngf_spectral.solvers.bvp.chord_batch`
#: when they share a layout and a template (Eq. 18 within a quarter octave).
#: Measured on the 200-point Fr curve, same process: 178 ms CPU one by one,
#: 158 ms in groups of 8, 156 ms in groups of 16 (the happiness test, done
#: per point either way, is then the largest cost).
_BATCH = 16


@dataclass(frozen=True, eq=False)
class BranchPoint(FrozenResult):
    """One accepted point of a branch."""

    parameter: float
    state: SteadyState = field(repr=False)
    newton_iterations: int
    step: float
    growth_rate: float | None = None


@dataclass
class Branch:
    """The flowing branch: accepted points in increasing parameter, plus events.

    Attributes
    ----------
    family : callable p -> FluidityProblem
    onset : float
        Parameter value of the bifurcation from ``g = 0``.
    points : list of BranchPoint
    folds : list of float
        Parameter values where the branch turned back.
    branch_points : list of float
        Parameter values where a real eigenvalue of the linearisation crossed 0.
    rejected : int
        Number of rejected (halved) steps.
    """

    family: Family = field(repr=False)
    onset: float
    points: list[BranchPoint] = field(default_factory=list, repr=False)
    folds: list[float] = field(default_factory=list)
    branch_points: list[float] = field(default_factory=list)
    rejected: int = 0

    @property
    def parameters(self) -> np.ndarray:
        return np.array([pt.parameter for pt in self.points])

    # -- the common result report (see ngf_spectral.results.Result) -------------------------
    @property
    def N(self) -> int:
        return max((pt.state.N for pt in self.points), default=0)

    converged = True  # a point is accepted only when its Newton converged and it is resolved

    @property
    def message(self) -> str:
        return f"{len(self.points)} points from onset {self.onset:.6g}, {self.rejected} steps rejected"

    @property
    def error_estimate(self) -> float:
        """Largest relative error of the accepted states' ``g``."""
        return max((pt.state.error_estimate for pt in self.points), default=0.0)

    def report(self) -> Report:
        return report_of(self)

    def guess_at(self, p: float) -> tuple[Mesh, np.ndarray]:
        """Linear interpolation in ``log p`` between the two neighbouring points,
        on the mesh of the nearer one rebuilt for ``family(p)``."""
        ps = self.parameters
        if not ps.size:
            raise ValueError("the branch has no points yet")
        lam = math.log(p)
        i = int(np.clip(np.searchsorted(ps, p) - 1, 0, max(ps.size - 2, 0)))
        problem = self.family(p)
        if ps.size == 1:
            st = self.points[0].state
            mesh = _mesh_for(problem, st.mesh)
            return mesh, st.mesh.transfer(st.u, mesh)
        a, b = self.points[i].state, self.points[i + 1].state
        la, lb = math.log(ps[i]), math.log(ps[i + 1])
        near = a if abs(lam - la) <= abs(lam - lb) else b
        mesh = _mesh_for(problem, near.mesh)
        ua, ub = a.mesh.transfer(a.u, mesh), b.mesh.transfer(b.u, mesh)
        t = (lam - la) / (lb - la)
        return mesh, (1 - t) * ua + t * ub

    def solve_at(self, p: float, tol: float = 1e-10) -> SteadyState:
        """The steady state at parameter ``p`` (Newton from :meth:`guess_at`)."""
        mesh, u = self.guess_at(p)
        return solve_from(mesh, u, tol=tol)


def _mesh_for(problem: FluidityProblem, like: Mesh) -> Mesh:
    """``like``'s pieces if the layer structure is unchanged, else new layer-adapted ones."""
    return relayout(like, problem)


@blas_capped
def onset_state(family: Family, p_onset: float, *, eps: float = 1e-3, tol: float = 1e-10) -> SteadyState:
    """The flowing state at ``p = p_onset (1 + eps)`` from the weakly nonlinear start.

    The critical eigenfunction ``phi`` of the static state at that ``p`` and
    its (small, positive) eigenvalue ``lambda_1`` give the amplitude ``c`` of
    ``g ~ c phi`` by projecting the steady equation onto ``phi``; Newton then
    corrects the ``O(eps^2)`` error.

    Within ``eps <= 1e-7`` of onset Newton is not used: the Jacobian is
    singular to ``O(eps)`` there and the state is below round-off of the
    trivial one, so the weakly nonlinear state itself is returned, with
    ``lambda_1`` extrapolated from ``eps = 1e-4, 2e-4`` (a tiny eigenvalue is
    not computable to relative accuracy directly) and the error estimate
    ``2 eps + 1e-14/eps``: the truncation of the expansion plus the effect of
    ``p_onset`` being known only to round-off.
    """
    if eps <= _WNL_EPS:
        return _weakly_nonlinear_state(family, p_onset, eps, tol)
    problem = family(p_onset * (1.0 + eps))
    mesh, lam1, u = _critical_mode(problem)
    if not lam1 > 0:
        raise ConvergenceError(
            f"the static state is not unstable at p = {p_onset * (1 + eps):.6g} (sigma/kappa = {lam1:.3g})",
            N=mesh.N, leading_eigenvalue=lam1,
            suggestion="p_onset must be the bifurcation point (H_stop); check the boundary conditions",
        )
    return _onset_conditioning(solve_from(mesh, _projected_amplitude(mesh, u, lam1) * u, tol=tol), eps)


def _critical_mode(problem: FluidityProblem) -> tuple[Mesh, float, np.ndarray]:
    """(mesh, leading static eigenvalue sigma/kappa, its eigenvector [g; H w] with max |g| = 1)."""
    mesh = build_mesh(problem, n=24)
    vals, vecs = mesh_eigenvalues(mesh, None, 0.0)
    if vecs is None or vals.size == 0:
        raise ConvergenceError(
            f"no finite eigenvalue of the static state: the problem is not resolved "
            f"(a = {problem.a:.3g}, H = {problem.H:.3g}, z_top = {problem.z_top:.3g})",
            N=mesh.N, suggestion="use a smaller z_top relative to H, or less extreme coefficients",
        )
    u = vecs[:, 0].real
    g = mesh.split(u)[0]
    return mesh, float(vals[0].real), u / g[np.argmax(np.abs(g))]


def _projected_amplitude(mesh: Mesh, u: np.ndarray, lam1: float) -> float:
    """``c = lambda_1 int phi^2 / (b int phi^3/sqrt(z + z_top))``: the steady equation projected on phi."""
    g = mesh.split(u)[0]
    return lam1 * float(mesh.quadrature_weights @ (g * g)) / (mesh.problem.b * mesh.integrate_rsq(g**3))


def _onset_conditioning(state: SteadyState, eps: float) -> SteadyState:
    """Raise the error estimate to the round-off floor ``4e-15/eps`` near onset.

    The Jacobian of the flowing state is singular to ``O(eps)`` as the branch
    meets ``g = 0`` (``eps = p/p_onset - 1``), so round-off is amplified by
    ``1/eps``; neither the Chebyshev tail nor Newton's contraction sees that.
    The constant is measured: against the closed-form onset expansion (Eq. 18,
    ``1e-7 <= eps <= 2e-6``, tol 1e-10 and 1e-12) the relative error of Fr
    reached ``1.3e-15/eps``; 4e-15 leaves a factor 3.
    """
    floor = 4e-15 / eps if eps > 0 else math.inf
    if floor <= state.error_estimate:
        return state
    return dataclasses.replace(state, error_estimate=floor)


_WNL_EPS = 1e-7


def _leading_static_eigenvalue(family: Family, p: float) -> float:
    mesh = build_mesh(family(p), n=24)
    return leading_static_eigenvalue(mesh)


def _weakly_nonlinear_state(family: Family, p_onset: float, eps: float, tol: float) -> SteadyState:
    """``g = c phi`` at ``p_onset (1 + eps)`` for ``eps <= 1e-7`` (see :func:`onset_state`)."""
    if not eps > 0:
        raise ValueError(f"eps = {eps!r} must be > 0 (the flowing state exists only above onset)")
    problem = family(p_onset * (1.0 + eps))
    mesh, _, u = _critical_mode(problem)  # its tiny eigenvalue has no relative accuracy
    d = 1e-4
    l1 = _leading_static_eigenvalue(family, p_onset * (1 + d))
    l2 = _leading_static_eigenvalue(family, p_onset * (1 + 2 * d))
    lam1 = (4.0 * l1 - l2) / (2.0 * d) * eps  # lambda_1 = alpha eps + O(eps^2)
    if not lam1 > 0:
        raise ConvergenceError(f"the static state is not unstable just above p = {p_onset:.6g}",
                               N=mesh.N, suggestion="p_onset must be the bifurcation point (H_stop)")
    u = _projected_amplitude(mesh, u, lam1) * u
    _, tail = resolution(mesh, u, tol)
    err = max(2.0 * eps + 1e-14 / eps, tail)
    report = NewtonReport(True, 0, [], [], 0.0, err)
    return SteadyState(problem, mesh, u, N=mesh.N, coefficient_tail=tail, error_estimate=err, newton=report, resolution_history=[(mesh.N, True, tail)])


def _arc_weights(mesh: Mesh) -> np.ndarray:
    """Weights of the arclength norm: RMS of g in units of its natural magnitude
    (the outer, local solution a/b sqrt(H + z_top)); the flux w is left out, it
    follows g and would otherwise dominate by a factor ~R."""
    p = mesh.problem
    U = max(abs(p.a) / max(p.b, _EPS) * math.sqrt(p.H + p.z_top), _EPS)
    wts = np.zeros(mesh.size)
    wts[: mesh.S] = 1.0 / (U * math.sqrt(mesh.S))
    return wts


def _dF_dlam(mesh: Mesh, family: Family, u: np.ndarray, lam: float, p0: float) -> np.ndarray:
    h = 1e-6 * max(1.0, abs(lam))
    fp = residual(mesh.with_problem(family(p0 * math.exp(lam + h))), u)
    fm = residual(mesh.with_problem(family(p0 * math.exp(lam - h))), u)
    return (fp - fm) / (2 * h)


#: Relative accuracy of the corrector's ``lam = log(p/p_onset)`` (whatever the state's tolerance).
_LAM_TOL = 1e-12


def _corrector(
    family: Family, mesh: Mesh, p0: float, u_pred: np.ndarray, lam_pred: float,
    tau_u: np.ndarray, tau_lam: float, W: np.ndarray, tol: float, max_iter: int = 10,
) -> tuple[np.ndarray, float, Mesh, int] | None:
    """The package's damped Newton on [F(u; lam) = 0, tau . (u - u_pred, lam - lam_pred) = 0]; None on failure.

    ``u`` is measured relative to ``max |u|`` to ``max(1e-2 tol, 1e-13)``, and
    ``lam`` to ``1e-12 max(1, |lam|)`` (its scale carries the ratio of the two
    tolerances); a correction above 10 times the iterate it leads to gives up
    (the iterate is collapsing: the caller halves the step).
    """
    n = mesh.size
    tol_u = max(1e-2 * tol, 1e-13)
    lam_scale = _LAM_TOL / tol_u

    def on_family(lam: float) -> Mesh:
        return mesh.with_problem(family(p0 * math.exp(lam)))

    def bordered_residual(x: np.ndarray) -> np.ndarray:
        u, lam = x[:n], float(x[n])
        arc = float(tau_u @ (W * (u - u_pred)) + tau_lam * (lam - lam_pred))
        return np.concatenate([residual(on_family(lam), u), [arc]])

    def bordered_jacobian(x: np.ndarray) -> np.ndarray:
        u, lam = x[:n], float(x[n])
        m = on_family(lam)
        return np.block([[jacobian(m, u), _dF_dlam(m, family, u, lam, p0)[:, None]],
                         [(tau_u * W)[None, :], np.array([[tau_lam]])]])

    def scale(x: np.ndarray) -> np.ndarray:
        return np.concatenate([np.full(n, max_abs_scale(x[:n])), [lam_scale * max(1.0, abs(float(x[n])))]])

    x, report = damped_newton(bordered_residual, dense_lu(bordered_jacobian), np.concatenate([u_pred, [lam_pred]]),
                              tol=tol_u, max_iter=max_iter, scale=scale, give_up_above=10.0)
    if not report.converged:
        return None
    lam = float(x[n])
    return x[:n], lam, on_family(lam), report.iterations


# -- following the branch by pseudo-arclength ----------------------------------------
@dataclass(frozen=True, eq=False)
class _ArcPoint:
    """The last accepted point of :func:`follow_branch` and the one before it.

    The secant through the two is the tangent (the previous point of the first
    one is the bifurcation itself, ``g = 0`` at ``lambda = 0``); ``W`` is the
    arclength norm's weights on ``mesh`` (:func:`_arc_weights`).
    """

    mesh: Mesh
    u: np.ndarray
    lam: float
    u_prev: np.ndarray
    lam_prev: float
    W: np.ndarray

    def secant(self) -> tuple[np.ndarray, float, float]:
        """``(tau_u, tau_lam, d lambda)``: the unit secant in the weighted norm, and its raw step in lambda."""
        du, dl = self.W * (self.u - self.u_prev), self.lam - self.lam_prev
        norm = math.sqrt(float(du @ du) + dl * dl)
        return du / norm, dl / norm, dl

    def predict(self, h: float, tau_u: np.ndarray, tau_lam: float, dl: float) -> tuple[np.ndarray, float]:
        """The predictor ``h`` along the secant: ``(u_pred, lam_pred)``.

        W is zero on the flux, so the tangent says nothing about it: the flux
        is predicted by the secant in lambda instead.
        """
        S = self.mesh.S
        Winv = np.divide(1.0, self.W, out=np.zeros_like(self.W), where=self.W > 0)
        u_pred = self.u + h * tau_u * Winv
        if dl != 0:
            u_pred[S:] = self.u[S:] + (h * tau_lam / dl) * (self.u[S:] - self.u_prev[S:])
        return u_pred, self.lam + h * tau_lam


class _Recorder:
    """Appends accepted points to a branch (:func:`follow_branch`'s bookkeeping).

    With ``monitor_stability`` it computes every point's leading growth rate
    and bisects for a branch point where the rate changes sign; it returns
    the callback's verdict (False: stop).
    """

    def __init__(self, branch: Branch, p_end: float, lam_end: float, tol: float, monitor_stability: bool,
                 callback: Callable[[BranchPoint], bool | None] | None) -> None:
        self.branch, self.p_end, self.lam_end, self.tol = branch, p_end, lam_end, tol
        self.monitor_stability, self.callback = monitor_stability, callback

    def __call__(self, state: SteadyState, lam: float, iters: int, step: float) -> bool:
        branch = self.branch
        sigma = growth_rate(state.problem, state) if self.monitor_stability else None
        # the end is recorded exactly (p_onset * exp(log(p_end/p_onset)) is off by ulps)
        p = self.p_end if lam == self.lam_end else branch.onset * math.exp(lam)
        pt = BranchPoint(p, state, iters, step, sigma)
        if self.monitor_stability and branch.points and branch.points[-1].growth_rate is not None:
            prev = branch.points[-1]
            if np.sign(prev.growth_rate) != np.sign(sigma):  # type: ignore[arg-type]
                branch.branch_points.append(_bisect_branch_point(branch, prev, pt, self.tol))
        branch.points.append(pt)
        return self.callback(pt) is not False if self.callback is not None else True


def _land_on_end(family: Family, arc: _ArcPoint, p_end: float, lam_end: float, dl: float,
                 tol: float) -> SteadyState:
    """The last step: a natural-parameter solve exactly at ``p_end`` from the secant predictor
    (raises ConvergenceError like :func:`ngf_spectral.solvers.bvp.solve_from`)."""
    t = (lam_end - arc.lam) / dl if dl != 0 else 0.0
    end_mesh = _mesh_for(family(p_end), arc.mesh)
    guess = arc.mesh.transfer(arc.u + t * (arc.u - arc.u_prev), end_mesh)
    return solve_from(end_mesh, guess, tol=tol)


def _corrected(family: Family, p_onset: float, arc: _ArcPoint, u_pred: np.ndarray, lam_pred: float,
               tau_u: np.ndarray, tau_lam: float, h: float, tol: float,
               ) -> tuple[np.ndarray, float, Mesh, int] | None:
    """:func:`_corrector` from the predictor, accepted only on the flowing branch and not
    thrown far backwards (``lambda_new > lambda - 10 |h|``); None: reject the step."""
    out = _corrector(family, arc.mesh, p_onset, u_pred, lam_pred, tau_u, tau_lam, arc.W, tol)
    if out is None:
        return None
    u_new, lam_new, mesh_new, _ = out
    if check_flowing(mesh_new, u_new, tol) is not None or not lam_new > arc.lam - 10 * abs(h):
        return None
    return out


def _resolved(family: Family, p_onset: float, arc: _ArcPoint, mesh_new: Mesh, u_new: np.ndarray,
              lam_new: float, tol: float) -> tuple[SteadyState, np.ndarray]:
    """The corrected point solved to ``tol`` -- on new layer-adapted pieces when the layer
    structure changed or it is under-resolved -- and the previous point on the same mesh
    (for the next secant)."""
    problem_new = family(p_onset * math.exp(lam_new))
    happy, _ = resolution(mesh_new, u_new, tol)
    target = _mesh_for(problem_new, mesh_new)
    if not all(happy) or not np.array_equal(target.breakpoints, mesh_new.breakpoints):
        state = solve_from(target, mesh_new.transfer(u_new, target), tol=tol)
        return state, arc.mesh.transfer(arc.u, state.mesh)
    state = solve_from(mesh_new, u_new, tol=tol)
    # the Newton refinement may have raised the degrees: the previous point follows
    return state, (arc.u if state.mesh.N == mesh_new.N else mesh_new.transfer(arc.u, state.mesh))


def _rejected(branch: Branch, ds: float) -> float:
    """Count a rejected step and return the halved step size."""
    branch.rejected += 1
    return 0.5 * ds


def _next_step(ds: float, iters: int, ds_max: float) -> float:
    """Step control from the corrector's Newton count: grow when easy, shrink when hard."""
    return min(ds_max, ds * (1.6 if iters <= 4 else 1.0 if iters <= 6 else 0.6))


@blas_capped
def follow_branch(
    family: Family,
    p_onset: float,
    p_end: float,
    *,
    start: SteadyState | None = None,
    tol: float = 1e-9,
    ds: float = 2e-3,
    ds_min: float = 1e-7,
    ds_max: float = 0.4,
    callback: Callable[[BranchPoint], bool | None] | None = None,
    monitor_stability: bool = False,
    max_steps: int = 2000,
) -> Branch:
    """Follow the flowing branch from ``p_onset`` (the bifurcation) up to ``p_end``.

    Parameters
    ----------
    family : callable p -> FluidityProblem
    p_onset : float
        Bifurcation point (H_stop, or R = 1 for Eq. 18).
    p_end : float
        Where to stop (> p_onset); the last point is exactly there.
    start : SteadyState, optional
        First point (default :func:`onset_state` at ``p_onset (1 + ds)``).
    tol : float
        Accuracy of the branch points (the corrector and the happiness test).
    ds, ds_min, ds_max : float
        Initial, smallest and largest arclength step (in ``log p`` and
        ``g / g_local`` units).
    callback : callable, optional
        Called with each accepted :class:`BranchPoint`; returning False stops.
    monitor_stability : bool
        Compute the leading growth rate of every point and locate sign
        changes (branch points) by bisection.

    Raises
    ------
    ConvergenceError
        The step fell below ``ds_min`` (diagnostics: the branch so far).

    Notes
    -----
    Each step: the secant tangent (:meth:`_ArcPoint.secant`), then either the
    last step onto ``p_end`` (:func:`_land_on_end`) or the predictor, the
    bordered corrector and its acceptance test (:func:`_corrected`), a fold
    check, and the solve to ``tol`` on a mesh fit for the new point
    (:func:`_resolved`); a rejected step is halved.
    """
    if not p_end > p_onset > 0:
        raise ValueError(f"need 0 < p_onset < p_end, got p_onset = {p_onset!r}, p_end = {p_end!r}")
    branch = Branch(family, p_onset)
    lam_end = math.log(p_end / p_onset)
    st = start if start is not None else onset_state(family, p_onset, eps=min(ds, 0.5 * lam_end), tol=tol)
    record = _Recorder(branch, p_end, lam_end, tol, monitor_stability, callback)
    lam = _infer_lambda(family, st, p_onset)
    record(st, lam, st.newton.iterations, 0.0)
    # secant from the bifurcation (g = 0, lam = 0) gives the first tangent
    arc = _ArcPoint(st.mesh, st.u, lam, np.zeros_like(st.u), 0.0, _arc_weights(st.mesh))
    steps = 0
    while arc.lam < lam_end - 1e-14:
        steps += 1
        if steps > max_steps:
            raise ConvergenceError(f"more than {max_steps} continuation steps", branch=branch,
                                   suggestion="raise max_steps or ds_max")
        tau_u, tau_lam, dl = arc.secant()
        h = ds
        if tau_lam > 0 and arc.lam + h * tau_lam >= lam_end:
            try:
                state = _land_on_end(family, arc, p_end, lam_end, dl, tol)
            except ConvergenceError:
                ds = _rejected(branch, ds)
                if ds < ds_min:
                    raise
                continue
            record(state, lam_end, state.newton.iterations, lam_end - arc.lam)
            break
        u_pred, lam_pred = arc.predict(h, tau_u, tau_lam, dl)
        out = _corrected(family, p_onset, arc, u_pred, lam_pred, tau_u, tau_lam, h, tol)
        if out is None:
            ds = _rejected(branch, ds)
            if ds < ds_min:
                raise ConvergenceError(f"continuation step fell below ds_min = {ds_min:g} at "
                                       f"p = {p_onset * math.exp(arc.lam):.6g}", branch=branch,
                                       suggestion="loosen tol or start closer to onset")
            continue
        u_new, lam_new, mesh_new, iters = out
        if (lam_new - arc.lam) * tau_lam < 0 or (branch.points and (lam_new - arc.lam) * dl < 0):
            branch.folds.append(p_onset * math.exp(arc.lam))
        state, u_prev = _resolved(family, p_onset, arc, mesh_new, u_new, lam_new, tol)
        arc = _ArcPoint(state.mesh, state.u, lam_new, u_prev, arc.lam, _arc_weights(state.mesh))
        if not record(state, lam_new, iters, h):
            break
        ds = _next_step(ds, iters, ds_max)
    return branch


# -- sweeps by natural-parameter steps ------------------------------------------------
def _extrapolate(xs: list[float], us: list[np.ndarray], p: float) -> np.ndarray:
    """Lagrange extrapolation in ``log p`` through the states ``us`` at ``log p = xs``."""
    x = math.log(p)
    guess = np.zeros_like(us[-1])
    for i, (xi, ui) in enumerate(zip(xs, us, strict=True)):
        w = 1.0
        for j, xj in enumerate(xs):
            if j != i:
                w *= (x - xj) / (xi - xj)
        guess += w * ui
    return guess


class _March:
    """The state of :func:`march`: the last few accepted states (the predictor's
    history, oldest first), and one factorisation shared by all its solves."""

    def __init__(self, family: Family, p_onset: float, tol: float, p_first: float, first: SteadyState) -> None:
        self.family, self.p_onset, self.tol = family, p_onset, tol
        self.hist: list[tuple[float, SteadyState]] = [(p_first, first)]
        self.cache = FactorCache()

    def push(self, p: float, st: SteadyState) -> SteadyState:
        """Accept ``st`` at ``p`` (error estimate raised to the near-onset floor) into the history."""
        st = _onset_conditioning(st, p / self.p_onset - 1.0)
        self.hist.append((p, st))
        del self.hist[:-_NPRED]
        return st

    def history_on(self, mesh: Mesh) -> tuple[list[float], list[np.ndarray]]:
        """``(log p, u)`` of the history, the states transferred to ``mesh``."""
        return ([math.log(q) for q, _ in self.hist],
                [st.u if st.mesh.layout == mesh.layout else st.mesh.transfer(st.u, mesh) for _, st in self.hist])

    def predict(self, p: float) -> tuple[Mesh, np.ndarray]:
        """A mesh for ``family(p)`` and the predictor on it."""
        p1, s1 = self.hist[-1]
        mesh = relayout(s1.mesh, self.family(p), self.tol)
        if len(self.hist) == 1:
            # onset scaling: the amplitude grows like p/p_onset - 1
            u1 = s1.mesh.transfer(s1.u, mesh) if mesh.layout != s1.mesh.layout else s1.u
            return mesh, u1 * ((p / self.p_onset - 1.0) / (p1 / self.p_onset - 1.0))
        # Lagrange extrapolation in log p through the last (up to) _NPRED states
        return mesh, _extrapolate(*self.history_on(mesh), p)

    def solve_one(self, target: float, max_bisections: int) -> SteadyState:
        """The state at ``target``; a step that fails is halved in ``log p`` and retried."""
        pending = [target]
        tries = 0
        while pending:
            p = pending[-1]
            mesh, guess = self.predict(p)
            try:
                st = solve_from(mesh, guess, tol=self.tol, cache=self.cache)
            except ConvergenceError:
                tries += 1
                if tries > max_bisections:
                    raise
                pending.append(math.sqrt(self.hist[-1][0] * p))
                continue
            self.push(p, st)
            pending.pop()
        return self.hist[-1][1]

    def batch_group(self, targets: np.ndarray) -> list[tuple[float, Mesh, np.ndarray]]:
        """The leading targets that share the last state's geometry and the first target's
        layout -- hence one system template -- with their meshes and predictors."""
        if len(self.hist) < _NPRED or _BATCH <= 1:
            return []
        last = self.hist[-1][1]
        ref = last.problem
        # the layout of the first target (a new one when R crosses a quarter octave)
        mesh0 = relayout(last.mesh, self.family(float(targets[0])), self.tol)
        xs, us = self.history_on(mesh0)
        group = []
        for q in targets[:_BATCH]:
            pq = self.family(float(q))
            if ((pq.H, pq.z_top, pq.surface, pq.base) != (ref.H, ref.z_top, ref.surface, ref.base)
                    or not np.array_equal(layer_breakpoints(pq, mesh0.coordinate), mesh0.breakpoints)):
                break
            mesh = mesh0.with_problem(pq)
            group.append((float(q), mesh, _extrapolate(xs, us, float(q))))
        return group

    def solve_batch(self, targets: np.ndarray) -> list[SteadyState]:
        """The leading targets solved together (:func:`chord_batch`), as far as they are
        accepted in order; empty when fewer than two can be grouped."""
        group = self.batch_group(targets)
        if len(group) < 2:
            return []
        U = np.column_stack([guess for _, _, guess in group])
        reports = chord_batch([m for _, m, _ in group], U, self.cache, self.tol)
        done = []
        for k, ((q, mesh, _), rep) in enumerate(zip(group, reports, strict=True)):
            if rep is None:
                break
            try:
                st = solve_from(mesh, U[:, k].copy(), tol=self.tol, cache=self.cache, converged=rep)
            except ConvergenceError:
                break
            done.append(self.push(q, st))
        return done


@blas_capped
def march(
    family: Family,
    p_onset: float,
    targets: np.ndarray | list[float],
    *,
    tol: float = 1e-10,
    max_bisections: int = 30,
) -> list[SteadyState]:
    """Flowing states at increasing parameter values, by natural-parameter steps.

    The fast path for sweeps (Fr curves): from the weakly nonlinear start
    just above ``p_onset``, each target is reached by Newton from a secant
    predictor through the two previous states (from the onset scaling
    ``g ~ (p/p_onset - 1)`` for the first).  A step whose Newton fails, or
    lands off the flowing branch (trivial or sign-changing,
    docs/design.md, section 3), is halved -- in ``log p`` -- and retried, so coarse target
    grids are safe.  Use :func:`follow_branch` when the branch may fold.

    Parameters
    ----------
    family : callable p -> FluidityProblem
    p_onset : float
        The bifurcation point.
    targets : array_like
        Parameter values, increasing, all ``> p_onset``.

    Returns
    -------
    list of SteadyState, aligned with ``targets``.

    Notes
    -----
    Runs of targets that share the last state's layout and system template
    (Eq. 18 within a quarter octave of R) are predicted together from the
    same states and corrected together by chord steps with one
    factorisation (:func:`ngf_spectral.solvers.bvp.chord_batch`); each then
    passes the same resolution and flowing-branch checks as a single solve,
    and a target whose chord steps do not contract is solved on its own.
    """
    ps = np.asarray(targets, dtype=float)
    if ps.ndim != 1 or ps.size == 0 or np.any(np.diff(ps) <= 0) or ps[0] <= p_onset:
        raise ValueError("targets must be increasing and above p_onset")
    near = ps / p_onset - 1.0 <= _WNL_EPS
    if np.any(near):
        # within 1e-7 of onset (an ulp above it included) the weakly nonlinear state is the
        # answer, and such a target must not set the march's start: from there the onset
        # scaling of the first step divides by (p/p_onset - 1) ~ 1e-16
        head = [onset_state(family, p_onset, eps=float(q / p_onset - 1.0), tol=tol) for q in ps[near]]
        rest = march(family, p_onset, ps[~near], tol=tol, max_bisections=max_bisections) if not np.all(near) else []
        return head + rest
    # from here on every target is beyond the weakly nonlinear range
    eps = min(1e-3, 0.5 * (ps[0] / p_onset - 1.0))
    run = _March(family, p_onset, tol, p_onset * (1 + eps), onset_state(family, p_onset, eps=eps, tol=tol))
    out: list[SteadyState] = []
    while len(out) < ps.size:
        done = run.solve_batch(ps[len(out):])
        out.extend(done if done else [run.solve_one(float(ps[len(out)]), max_bisections)])
    return out


# -- one point without a march (issue 11, target 2) ----------------------------
#: Below this R the weakly nonlinear one-mode state is the better start, above
#: it the tall-layer composite (measured: Newton iterations from each, Eq. 18
#: and the Jop layer at theta = 24 deg, z_top = 0.5 and 0, R = 1.001 ... 1e4).
_ONSET_PREDICTOR_R = 1.5
#: ``f(0) = 0`` for ``f(X) = 1 - (3/2) sech^2(X/2 + c)``: ``cosh^2 c = 3/2``.
_LAYER_SHIFT = math.acosh(math.sqrt(1.5))
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _wall_layer(X: np.ndarray) -> np.ndarray:
    """``f(X) = 1 - (3/2) sech^2(X/2 + c)``, ``f(0) = 0``, ``f -> 1``: the exact
    solution of the wall-layer equation ``f'' + f - f^2 = 0``."""
    return 1.0 - 1.5 / np.cosh(np.minimum(0.5 * np.maximum(X, 0.0) + _LAYER_SHIFT, 350.0)) ** 2


def leading_order_guess(problem: FluidityProblem) -> Callable[[np.ndarray], np.ndarray]:
    """A start for Newton at any height, from the leading terms of the two expansions.

    * Near onset (``R = H/H_stop < 1.5``, paper BCs): the weakly nonlinear
      state ``c cos(pi z/2H)`` (docs/design.md, section 3; the leading term of
      ``ngf_spectral.analysis.asymptotics.onset_expansion``), with the
      projected amplitude ``c = lambda_1 int phi^2 / (b int phi^3/sqrt(z + z_top))``
      and ``lambda_1 = a - (pi/2H)^2`` in closed form.
    * Otherwise the leading-order tall-layer composite (the leading term of
      ``tall_layer_expansion``): the outer, local solution
      ``(a/b) sqrt(z + z_top)`` (``a g = b g^2/sqrt(z + z_top)``) times the
      wall layer ``f(sqrt(a)(H + ell_b - z))`` at a Dirichlet or Robin base
      (and ``f(sqrt(a)(z + ell_s))`` at such a surface), where ``f`` solves
      ``f'' + f - f^2 = 0``, ``f(0) = 0``, ``f(inf) = 1`` (the steady
      equation with ``z + z_top`` frozen at the wall); a Robin length ``ell``
      moves the wall's zero outside the layer by ``ell`` (leading order).

    The steady operator is concave in ``g`` (``-b g^2``), so Newton from the
    composite, which lies above the flowing state in the interior, descends to
    it without crossing ``g = 0`` (measured: 5-15 iterations at every R tried
    from 1.001 to 1e4).
    """
    a, b, H, zt = problem.a, problem.b, problem.H, problem.z_top
    if problem.paper_bcs and problem.R < _ONSET_PREDICTOR_R:
        k = 0.5 * math.pi / H
        s0, s1 = math.sqrt(zt), math.sqrt(H + zt)
        s = 0.5 * (s1 + s0) + 0.5 * (s1 - s0) * _GL_X
        i3 = 0.5 * (s1 - s0) * float(_GL_W @ (2.0 * np.cos(k * (s * s - zt)) ** 3))  # dz/sqrt = 2 ds
        c = (a - k * k) * 0.5 * H / (b * i3)  # int_0^H cos^2 = H/2
        return lambda z: c * np.cos(k * np.asarray(z))
    ra = math.sqrt(a)
    ell_s, ell_b = problem.surface.ell, problem.base.ell

    def guess(z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        g = (a / b) * np.sqrt(z + zt)
        if math.isfinite(ell_b):
            g = g * _wall_layer(ra * (H + ell_b - z))
        if math.isfinite(ell_s):
            g = g * _wall_layer(ra * (z + ell_s))
        return g

    return guess


@blas_capped
def solve_direct(family: Family, p_onset: float, p: float, *, tol: float = 1e-10) -> SteadyState:
    """The flowing state at one parameter value ``p > p_onset``, without a march.

    Newton starts from :func:`leading_order_guess` on the a-priori mesh
    (:func:`ngf_spectral.spectral.collocation.apriori_mesh`) and is followed
    by the usual resolution and flowing-branch checks of
    :func:`ngf_spectral.solvers.bvp.solve_from`; the error estimate is raised
    to the near-onset round-off floor exactly as in :func:`march`.  Should
    that fail (it has not at any R tried), the state comes from :func:`march`
    instead, so the answer and its guarantees are those of the march.
    """
    eps = p / p_onset - 1.0
    if not eps > 0:
        raise ValueError(f"p = {p!r} must exceed p_onset = {p_onset!r}")
    if eps <= _WNL_EPS:
        return _weakly_nonlinear_state(family, p_onset, eps, tol)
    problem = family(p)
    if problem.a > 0 and problem.b > 0:
        mesh = apriori_mesh(problem, tol)
        u = initial_state(mesh, leading_order_guess(problem))
        if np.all(np.isfinite(u)):
            try:
                return _onset_conditioning(solve_from(mesh, u, tol=tol), eps)
            except ConvergenceError:
                pass
    return march(family, p_onset, [p], tol=tol)[0]


def _infer_lambda(family: Family, st: SteadyState, p_onset: float) -> float:
    """``log(p/p_onset)`` of a state, found from its problem (H for a dimensional
    family, R for Eq. 18)."""
    prob = st.problem
    for p in (prob.H, prob.R):
        try:
            if family(p) == prob:
                return math.log(p / p_onset)
        except ValueError:
            pass
    raise ValueError("cannot tell the parameter of the start state from its problem")


def _bisect_branch_point(branch: Branch, a: BranchPoint, b: BranchPoint, tol: float) -> float:
    """Parameter where the leading growth rate changes sign between two points."""
    lo, hi = a.parameter, b.parameter
    assert a.growth_rate is not None  # branch points are bisected only between points with rates
    s_lo: float = a.growth_rate
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        st = branch.solve_at(mid, tol)
        s = growth_rate(st.problem, st)
        if np.sign(s) == np.sign(s_lo):
            lo, s_lo = mid, s
        else:
            hi = mid
        if hi / lo - 1 < 1e-10:
            break
    return math.sqrt(lo * hi)
