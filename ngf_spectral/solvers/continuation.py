"""Continuation of the flowing branch: the package's one continuation engine.

``g = 0`` solves every steady problem, and near onset the flowing state has
an amplitude proportional to ``H/H_stop - 1``, so Newton from a crude guess or
natural-parameter stepping falls onto ``g = 0`` (docs/design.md, section 3).  The
branch is therefore

1. *started* at the bifurcation from the static state's critical
   eigenfunction ``phi`` and the weakly nonlinear amplitude: projecting the
   steady equation onto ``phi`` gives ``c = lambda_1 int phi^2 / (b int phi^3 /
   sqrt(z + z_top))`` for ``g ~ c phi`` (``lambda_1`` the small positive
   eigenvalue just above onset) -- valid for any Robin BCs (:func:`onset_state`);
2. *followed* by pseudo-arclength continuation, :func:`continue_branch`: a
   predictor along the secant, one bordered corrector (the package's damped
   Newton on ``F(u; p(lambda)) = 0`` and the arclength condition), step
   adaptation from the corrector's Newton count (grow when easy, shrink when
   hard, shorten on failure), folds detected as an event (the step in
   ``lambda`` turning against the tangent);
3. *checked* at every accepted point: positive inside the layer, not
   collapsing to ``g = 0``.

After pacopy's design (N. Schlömer), the engine knows nothing of the
problem but a :class:`BranchSystem` -- the family ``p -> FluidityProblem``,
the parameter map ``p(lambda)`` (:class:`LogParameter`: ``lambda = log(p/p_onset)``
for the branch from onset; :class:`LinearParameter`: ``lambda = H`` through a
fold), the inner product of the arclength, and whether each point is solved
to ``tol`` on its own layer-adapted mesh -- and one frozen
:class:`ContinuationOptions`.  Two conveniences keep their signatures:
:func:`follow_branch` (onset to ``p_end``, every point resolved, optional
stability monitoring with branch points located by bisection; a frozen
:class:`Branch`) and :func:`trace_branch` (through folds on one mesh, every
point with its leading eigenvalue; a :class:`BranchTrace`).  The direct solve
of a fold as a regular point of the extended system is
:func:`ngf_spectral.solvers.fold.locate_fold`.

:func:`march` is not continuation but a natural-parameter sweep (Lagrange
predictor in ``log p``, batched chord steps) for branches that do not fold,
and :func:`solve_direct` one point from the leading-order asymptotic guess.
The problem family is any callable ``p -> FluidityProblem``: ``p = H`` for a
dimensional layer, ``p = R`` for the scaled Eq. (18).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import FrozenResult, Result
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
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.solvers.eigen import (
    growth_rate,
    leading_eigenvalue,
    leading_static_eigenvalue,
    mesh_eigenvalues,
)
from ngf_spectral.solvers.newton import damped_newton, dense_lu, max_abs_scale
from ngf_spectral.spectral.collocation import (
    Mesh,
    apriori_mesh,
    build_mesh,
    layer_breakpoints,
    relayout,
)

__all__ = ["BranchPoint", "Branch", "onset_state", "follow_branch", "march", "leading_order_guess", "solve_direct",
           "SURFACE_LAYER_H0",
           "ContinuationOptions", "LogParameter", "LinearParameter", "BranchSystem", "ArcPoint", "ContinuationRun",
           "continue_branch", "parameter_derivative", "Tangent", "QuadraticArclength", "ScaledArclength", "trace_branch", "BranchTrace", "TracePoint",
           "LeadingGrowthRate"]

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


@dataclass(frozen=True, repr=False, eq=False)
class Branch(Result):
    """The flowing branch of :func:`follow_branch`: accepted points in increasing parameter, plus events.

    Headline quantity: the states ``g`` of the points; ``error_estimate`` is the largest of
    their relative errors, ``N`` their largest degree (both derived from the points);
    ``converged`` is True (a point is accepted only when its Newton converged and it is
    resolved).

    Attributes
    ----------
    family : callable p -> FluidityProblem
    onset : float
        Parameter value of the bifurcation from ``g = 0``.
    points : tuple of BranchPoint
    folds : tuple of float
        Parameter values where the branch turned back.
    branch_points : tuple of float
        Parameter values where a real eigenvalue of the linearisation crossed 0.
    rejected : int
        Number of rejected (shortened) steps.
    """

    family: Family = field(repr=False)
    onset: float
    points: tuple[BranchPoint, ...] = field(default=(), repr=False)
    folds: tuple[float, ...] = ()
    branch_points: tuple[float, ...] = ()
    rejected: int = 0

    def _derive_report(self) -> dict[str, Any]:
        return {"N": max((pt.state.N for pt in self.points), default=0), "converged": True,
                "message": f"{len(self.points)} points from onset {self.onset:.6g}, {self.rejected} steps rejected",
                "error_estimate": max((pt.state.error_estimate for pt in self.points), default=0.0)}

    @property
    def parameters(self) -> np.ndarray:
        return np.array([pt.parameter for pt in self.points])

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
    """:func:`follow_branch`'s scaled coordinates: the RMS of g in units of its natural
    magnitude (the outer, local solution a/b sqrt(H + z_top)); the flux w is left out, it
    follows g and would otherwise dominate by a factor ~R."""
    p = mesh.problem
    U = max(abs(p.a) / max(p.b, _EPS) * math.sqrt(p.H + p.z_top), _EPS)
    wts = np.zeros(mesh.size)
    wts[: mesh.S] = 1.0 / (U * math.sqrt(mesh.S))
    return wts


# -- the one continuation engine --------------------------------------------------------
@dataclass(frozen=True)
class LogParameter:
    """The continuation coordinate ``lambda = log(p/origin)`` (:func:`follow_branch`: from onset)."""

    origin: float

    def parameter(self, lam: float) -> float:
        return self.origin * math.exp(lam)

    def coordinate(self, p: float) -> float:
        return math.log(p / self.origin)

    def valid(self, lam: float) -> bool:
        return True

    def scale(self, lam: float) -> float:
        """What a relative change of ``lambda`` is measured against (``lambda = 0`` at the origin)."""
        return max(1.0, abs(lam))

    def difference_step(self, lam: float) -> float:
        return 1e-6 * max(1.0, abs(lam))


@dataclass(frozen=True)
class LinearParameter:
    """The parameter itself as the continuation coordinate (``p = lambda > 0``, e.g. ``H``)."""

    def parameter(self, lam: float) -> float:
        return lam

    def coordinate(self, p: float) -> float:
        return p

    def valid(self, lam: float) -> bool:
        return lam > 0

    def scale(self, lam: float) -> float:
        return max(abs(lam), _EPS)

    def difference_step(self, lam: float) -> float:
        return 1e-6 * lam


ParameterMap = LogParameter | LinearParameter


@dataclass(frozen=True)
class ContinuationOptions:
    """Everything the engine (:func:`continue_branch`) can be told, with its one set of defaults.

    Attributes
    ----------
    tol : float
        Accuracy of the points (the resolved states, or the corrector when the mesh is fixed).
    ds, ds_min, ds_max : float
        Initial, smallest and largest arclength step, in the system's inner product.
    max_steps : int
        Steps tried (accepted and rejected) before the branch ends.
    corrector_tol : float or None
        Relative tolerance of the corrector on ``u`` (None: ``max(1e-2 tol, 1e-13)``).
    parameter_tol : float
        Relative tolerance of the corrector on the continuation coordinate.
    corrector_iterations : int
        Newton iterations of one corrector solve.
    grow, easy, hard, shrink : float, int, int, float
        Step adaptation from the corrector's iteration count ``k``: the step is multiplied by
        ``grow`` when ``k <= easy``, by ``shrink`` when ``k > hard`` (at most ``ds_max``).
    reject : float
        Factor of the step after a failed corrector solve.
    off_branch : {"reject", "end"}
        A corrected point off the flowing branch is a failed step (``"reject"``), or -- before
        any fold, and while the step is above ``64 ds_min``, a step that jumped over a fold,
        retried four times shorter -- the end of the branch (``"end"``: e.g. the unstable
        branch meets ``g = 0``).
    """

    tol: float = 1e-9
    ds: float = 2e-3
    ds_min: float = 1e-7
    ds_max: float = 0.4
    max_steps: int = 2000
    corrector_tol: float | None = None
    parameter_tol: float = 1e-12
    corrector_iterations: int = 10
    grow: float = 1.6
    easy: int = 4
    hard: int = 6
    shrink: float = 0.6
    reject: float = 0.5
    off_branch: str = "reject"

    def __post_init__(self) -> None:
        if self.off_branch not in ("reject", "end"):
            raise ValueError(f"off_branch = {self.off_branch!r} is not one of reject, end")
        # (ds may exceed ds_max: the first step is then taken at ds, the next ones capped)
        if not (self.ds > 0 and 0 < self.ds_min <= self.ds_max):
            raise ValueError(f"need ds > 0 and 0 < ds_min <= ds_max, got ds = {self.ds!r}, ds_min = "
                             f"{self.ds_min!r}, ds_max = {self.ds_max!r}")

    @property
    def tol_u(self) -> float:
        return self.corrector_tol if self.corrector_tol is not None else max(1e-2 * self.tol, 1e-13)

    def next_step(self, ds: float, iterations: int) -> float:
        """Step control from the corrector's Newton count: grow when easy, shrink when hard."""
        factor = self.grow if iterations <= self.easy else 1.0 if iterations <= self.hard else self.shrink
        return min(self.ds_max, ds * factor)


@dataclass(frozen=True, eq=False)
class Tangent:
    """A unit tangent ``(u, lam)`` in an arclength's convention, and the raw secant
    ``(du, dl)`` it came from (None for a solved tangent)."""

    u: np.ndarray
    lam: float
    du: np.ndarray | None = None
    dl: float = 0.0


@dataclass(frozen=True, eq=False)
class QuadraticArclength:
    """The arclength of the inner product ``<(u, l), (v, m)> = u . (W_u v) + W_l l m``
    (the tangent is a unit vector of it; :func:`trace_branch`).

    ``weights(mesh) -> (W_u, W_l)``.
    """

    weights: Callable[[Mesh], tuple[np.ndarray, float]]

    def secant(self, mesh: Mesh, du: np.ndarray, dl: float) -> Tangent:
        Wu, Wl = self.weights(mesh)
        nrm = math.sqrt(float(du @ (Wu * du)) + Wl * dl * dl)
        return Tangent(du / nrm, dl / nrm, du, dl)

    def solved(self, mesh: Mesh, du: np.ndarray, direction: float) -> Tangent:
        """The tangent ``(du, 1)`` of ``J du = -F_lambda``, normalised and oriented."""
        Wu, Wl = self.weights(mesh)
        nrm = math.sqrt(float(du @ (Wu * du)) + Wl)
        return Tangent(direction * du / nrm, direction * 1.0 / nrm)

    def predict(self, mesh: Mesh, t: Tangent, u: np.ndarray, lam: float, h: float) -> tuple[np.ndarray, float]:
        return u + h * t.u, lam + h * t.lam

    def condition(self, mesh: Mesh, t: Tangent, du: np.ndarray, dl: float) -> float:
        """``<t, (du, dl)>``: zero on the corrector's hyperplane."""
        Wu, Wl = self.weights(mesh)
        return float(t.u @ (Wu * du) + t.lam * Wl * dl)

    def row(self, mesh: Mesh, t: Tangent) -> tuple[np.ndarray, float]:
        """The derivative of :meth:`condition` in ``(u, lambda)``."""
        Wu, Wl = self.weights(mesh)
        return t.u * Wu, t.lam * Wl


@dataclass(frozen=True, eq=False)
class ScaledArclength:
    """The Euclidean arclength in the scaled coordinates ``(W u, lambda)`` (:func:`follow_branch`).

    The tangent is a unit vector in those coordinates; components of zero weight (the flux)
    say nothing there and are predicted by the secant in ``lambda``.  ``weights(mesh) -> W``.
    """

    weights: Callable[[Mesh], np.ndarray]

    def secant(self, mesh: Mesh, du: np.ndarray, dl: float) -> Tangent:
        scaled = self.weights(mesh) * du
        norm = math.sqrt(float(scaled @ scaled) + dl * dl)
        return Tangent(scaled / norm, dl / norm, du, dl)

    def solved(self, mesh: Mesh, du: np.ndarray, direction: float) -> Tangent:
        return _oriented(self.secant(mesh, du, 1.0), direction)

    def predict(self, mesh: Mesh, t: Tangent, u: np.ndarray, lam: float, h: float) -> tuple[np.ndarray, float]:
        W = self.weights(mesh)
        Winv = np.divide(1.0, W, out=np.zeros_like(W), where=W > 0)
        u_pred = u + h * t.u * Winv
        if t.du is not None and t.dl != 0:
            free = W == 0
            u_pred[free] = u[free] + (h * t.lam / t.dl) * t.du[free]
        return u_pred, lam + h * t.lam

    def condition(self, mesh: Mesh, t: Tangent, du: np.ndarray, dl: float) -> float:
        return float(t.u @ (self.weights(mesh) * du) + t.lam * dl)

    def row(self, mesh: Mesh, t: Tangent) -> tuple[np.ndarray, float]:
        return t.u * self.weights(mesh), t.lam


def _oriented(t: Tangent, direction: float) -> Tangent:
    return Tangent(direction * t.u, direction * t.lam)


Arclength = QuadraticArclength | ScaledArclength


def parameter_derivative(family: Family, parameter_map: ParameterMap, mesh: Mesh, u: np.ndarray,
                         lam: float) -> np.ndarray:
    """``dF/dlambda`` of the collocated residual at ``u`` by a central difference (the metric of
    the mesh follows the parameter; it only shapes Newton matrices, never the equations)."""
    h = parameter_map.difference_step(lam)
    plus = mesh.with_problem(family(parameter_map.parameter(lam + h)))
    minus = mesh.with_problem(family(parameter_map.parameter(lam - h)))
    return collocated(plus).residual_change(collocated(minus), u) / (2 * h)


#: The corrector's Newton goes on with chord steps (its last factors) once a full step is below
#: this: one chord step then usually meets the corrector's tolerance as the next Newton step
#: would, at one dense factorisation fewer.  Issue 23, counted on the width-20 hysteresis case
#: (delta_mu 0.2, 24 deg) and nine more weakening branches with their hstop_fold (delta_mu
#: 0.01-0.25, widths 0.5-20, z_top 0-0.5): factorisations -18 to -24 % (1802 -> 1364 on the
#: width-20 branch, 463 unknowns); H_stop the same to 2e-15 and its bound to 0.5 %; the same
#: steps and points (to <= 1e-13) but on one branch (delta_mu 0.09665, 25.845 deg, z_top 0:
#: Newton counts 316 -> 319 shifted its steps, same 60 points, H by <= 1.2e-5 relative; the
#: states read off it are refined by Newton at fixed H, the same).  1e-8 saved less (-16 % at
#: width 20) and moved the width-20 branch's steps instead; 1e-4 added points (272 for 270).
_CORRECTOR_CHORD_SWITCH = 1e-6
#: A chord step more than this times the one before refactors (as the steady solver's).
_CORRECTOR_CHORD_CONTRACTION = 0.2


@dataclass(frozen=True, eq=False)
class BranchSystem:
    """``F(u; p(lambda)) = 0`` for a family of problems, as the engine sees it (after pacopy's
    problem object: the equations, their parameter derivative and the inner product).

    Attributes
    ----------
    family : callable p -> FluidityProblem
    parameter_map : LogParameter or LinearParameter
    arclength : QuadraticArclength or ScaledArclength
        How steps are measured: the tangent, the predictor and the corrector's hyperplane.
    flowing_tol : float
        Tolerance of the flowing-branch check of every corrected point
        (:func:`ngf_spectral.solvers.bvp.check_flowing`).
    resolve : bool
        Solve every accepted point to ``tol`` on a mesh fit for it (layer-adapted pieces,
        refined until happy); otherwise the mesh is kept for the whole branch.
    forward : bool
        Reject a corrected point thrown far backwards in ``lambda`` (more than 10 steps).
    parameter_name : str
        How the messages call the parameter.
    """

    family: Family
    parameter_map: ParameterMap
    arclength: Arclength
    flowing_tol: float
    resolve: bool = False
    forward: bool = False
    parameter_name: str = "p"

    def on(self, mesh: Mesh, lam: float) -> Mesh:
        """``mesh`` for the problem at ``lambda``."""
        return mesh.with_problem(self.family(self.parameter_map.parameter(lam)))

    def dF_dlam(self, mesh: Mesh, u: np.ndarray, lam: float) -> np.ndarray:
        """``dF/dlambda`` (:func:`parameter_derivative`)."""
        return parameter_derivative(self.family, self.parameter_map, mesh, u, lam)

    def initial_tangent(self, mesh: Mesh, u: np.ndarray, lam: float, direction: float) -> Tangent:
        """The tangent at a solution: ``J du/dlambda = -F_lambda``, oriented by ``direction``."""
        m = self.on(mesh, lam)
        du = -sla.solve(jacobian(m, u), self.dF_dlam(m, u, lam))
        return self.arclength.solved(mesh, du, direction)

    def correct(self, mesh: Mesh, u_pred: np.ndarray, lam_pred: float, t: Tangent,
                options: ContinuationOptions) -> tuple[np.ndarray, float, int] | None:
        """The bordered corrector: ``F(u; lambda) = 0`` with ``<t, (u, lambda) - predictor> = 0``, by
        the package's damped Newton; ``(u, lambda, iterations)``, None on failure.

        ``u`` is measured relative to ``max |u|`` (to ``options.tol_u``) and ``lambda`` relative
        to its map's scale (to ``options.parameter_tol``); a correction above 10 times the
        iterate it leads to gives up (the iterate is collapsing: the caller shortens the step).
        """
        n = mesh.size
        arclength, pmap = self.arclength, self.parameter_map
        row_u, row_l = arclength.row(mesh, t)
        lam_scale = options.parameter_tol / options.tol_u
        # the meshes of the last few lambdas: Newton factors at the point whose residual the
        # damping test evaluated, at the same lambda (one mesh, grid and equation, not two)
        meshes: dict[float, Mesh] = {}

        def on(lam: float) -> Mesh:
            m = meshes.get(lam)
            if m is None:
                if len(meshes) >= 4:
                    meshes.clear()
                m = meshes[lam] = self.on(mesh, lam)
            return m

        def bordered_residual(x: np.ndarray) -> np.ndarray:
            u, lam = x[:n], float(x[n])
            if not pmap.valid(lam):  # outside the family: the damping backs off
                return np.full(n + 1, math.nan)
            arc = arclength.condition(mesh, t, u - u_pred, lam - lam_pred)
            return np.concatenate([residual(on(lam), u), [arc]])

        def bordered_jacobian(x: np.ndarray) -> np.ndarray:
            u, lam = x[:n], float(x[n])
            if not pmap.valid(lam):
                return np.full((n + 1, n + 1), math.nan)
            m = on(lam)
            # filled in place: np.block's concatenations were a quarter of this function's time
            bordered = np.empty((n + 1, n + 1))
            bordered[:n, :n] = jacobian(m, u)
            bordered[:n, n] = self.dF_dlam(m, u, lam)
            bordered[n, :n] = row_u
            bordered[n, n] = row_l
            return bordered

        def scale(x: np.ndarray) -> np.ndarray:
            return np.concatenate([np.full(n, max_abs_scale(x[:n])), [lam_scale * pmap.scale(float(x[n]))]])

        x, report = damped_newton(bordered_residual, dense_lu(bordered_jacobian), np.concatenate([u_pred, [lam_pred]]),
                                  tol=options.tol_u, max_iter=options.corrector_iterations, scale=scale,
                                  give_up_above=10.0, chord_switch=_CORRECTOR_CHORD_SWITCH,
                                  chord_contraction=_CORRECTOR_CHORD_CONTRACTION)
        if not report.converged:
            return None
        return x[:n], float(x[n]), report.iterations

    def left_branch(self, mesh: Mesh, u: np.ndarray, lam: float, lam_old: float, h: float) -> str | None:
        """Why a corrected point is not an acceptable point of the flowing branch (None: it is)."""
        why = check_flowing(self.on(mesh, lam), u, self.flowing_tol)
        if why is None and self.forward and not lam > lam_old - 10 * abs(h):
            why = f"thrown backwards to {self.parameter_name} = {self.parameter_map.parameter(lam):.6g}"
        return why

    def resolved(self, mesh: Mesh, u: np.ndarray, lam: float, u_old: np.ndarray, tol: float,
                 ) -> tuple[Mesh, np.ndarray, np.ndarray, SteadyState | None]:
        """An accepted point on the mesh it is kept on: ``(mesh, u, u_old there, state)``.

        With :attr:`resolve` it is solved to ``tol`` -- on new layer-adapted pieces when the
        layer structure changed or it is under-resolved -- and the previous point transferred
        to the same mesh (for the next secant); otherwise the mesh is kept (state None).
        """
        m = self.on(mesh, lam)
        if not self.resolve:
            return m, u, u_old, None
        happy, _ = resolution(m, u, tol)
        target = relayout(m, m.problem)
        if not all(happy) or not np.array_equal(target.breakpoints, m.breakpoints):
            state = solve_from(target, m.transfer(u, target), tol=tol)
            return state.mesh, state.u, mesh.transfer(u_old, state.mesh), state
        state = solve_from(m, u, tol=tol)
        # the Newton refinement may have raised the degrees: the previous point follows
        u_prev = u_old if state.mesh.N == m.N else m.transfer(u_old, state.mesh)
        return state.mesh, state.u, u_prev, state


@dataclass(frozen=True, eq=False)
class ArcPoint:
    """One accepted point of :func:`continue_branch`.

    ``state`` is the resolved steady state when the system resolves its points
    (:attr:`BranchSystem.resolve`), else None (``u`` on ``mesh`` is the corrected point).
    """

    parameter: float
    lam: float
    mesh: Mesh
    u: np.ndarray
    iterations: int
    step: float
    state: SteadyState | None = None


@dataclass(frozen=True, eq=False)
class ContinuationRun:
    """What :func:`continue_branch` did: the accepted points, the folds (indices ``i`` with
    the branch turning back in ``lambda`` between points ``i`` and ``i + 1``), the rejected
    steps, and why it ended (``"end"``: reached; ``"stopped"``: the callback's reason;
    ``"max_steps"``; ``"step"``: the step fell below ``ds_min``; ``"left"``: off the branch)."""

    points: tuple[ArcPoint, ...]
    folds: tuple[int, ...]
    rejected: int
    end: str
    reason: str
    error: ConvergenceError | None = None


@blas_capped
def continue_branch(
    system: BranchSystem,
    mesh: Mesh,
    u0: np.ndarray,
    lam0: float,
    options: ContinuationOptions = ContinuationOptions(),
    *,
    previous: tuple[np.ndarray, float] | None = None,
    direction: float = 1.0,
    end: float | None = None,
    state0: SteadyState | None = None,
    on_point: Callable[[ArcPoint], str | None] | None = None,
) -> ContinuationRun:
    """Pseudo-arclength continuation of ``F(u; p(lambda)) = 0`` from the solution ``(u0, lambda0)``:
    the package's one engine (module notes; :func:`follow_branch` and :func:`trace_branch` are
    conveniences over it).

    Each step: the predictor along the tangent (the secant of the last two points; at the
    start the secant from ``previous``, or the solved tangent oriented by ``direction``), the
    bordered damped Newton corrector, the flowing-branch check, the fold event (the step in
    ``lambda`` against the tangent's), the resolution of the point, the callback, and the
    step adaptation.  With ``end`` (a parameter value ahead) the last step lands exactly on
    it by a natural-parameter solve from the secant.

    Parameters
    ----------
    system : BranchSystem
    mesh, u0, lam0 : the first point (a solution) and its continuation coordinate.
    options : ContinuationOptions
    previous : (u, lambda), optional
        A point before the first one on ``mesh`` (e.g. the bifurcation ``(0, 0)``).
    direction : float
        Sign of ``dlambda/ds`` of the solved initial tangent (without ``previous``).
    end : float, optional
        Parameter value at which the branch ends.
    state0 : SteadyState, optional
        The first point's resolved state (passed on in its :class:`ArcPoint`).
    on_point : callable ArcPoint -> str or None
        Called with every accepted point (the first included); a string ends the branch
        with that reason.
    """
    pmap = system.parameter_map
    lam_end = pmap.coordinate(end) if end is not None else math.inf
    points: list[ArcPoint] = []
    folds: list[int] = []
    rejected = 0

    def finish(kind: str, reason: str, error: ConvergenceError | None = None) -> ContinuationRun:
        return ContinuationRun(tuple(points), tuple(folds), rejected, kind, reason, error)

    def accept(pt: ArcPoint) -> str | None:
        points.append(pt)
        return on_point(pt) if on_point is not None else None

    first = ArcPoint(pmap.parameter(lam0), lam0, system.on(mesh, lam0), u0,
                     state0.newton.iterations if state0 is not None else 0, 0.0, state0)
    why = accept(first)
    if why is not None:
        return finish("stopped", why)
    u, lam = u0, lam0
    arclength = system.arclength
    if previous is not None:
        t = arclength.secant(mesh, u0 - previous[0], lam0 - previous[1])
    else:
        t = system.initial_tangent(mesh, u0, lam0, direction)
    ds, steps = options.ds, 0
    while lam < lam_end - 1e-14:
        steps += 1
        if steps > options.max_steps:
            return finish("max_steps", f"more than {options.max_steps} continuation steps")
        h = ds
        if t.lam > 0 and lam + h * t.lam >= lam_end:
            assert end is not None
            # the last step: a natural-parameter solve exactly at the end, from the secant
            end_mesh = relayout(mesh, system.family(end)) if system.resolve else system.on(mesh, lam_end)
            step = (t.du, t.dl) if t.du is not None else (t.u, t.lam)
            guess = mesh.transfer(u + ((lam_end - lam) / step[1]) * step[0], end_mesh)
            try:
                landed = solve_from(end_mesh, guess, tol=options.tol)
            except ConvergenceError as exc:
                rejected += 1
                ds *= options.reject
                if ds < options.ds_min:
                    return finish("step", f"the last step failed: {exc}", exc)
                continue
            why = accept(ArcPoint(end, lam_end, landed.mesh, landed.u, landed.newton.iterations, lam_end - lam,
                                  landed))
            return finish("end" if why is None else "stopped", why or "reached the end")
        u_pred, lam_pred = arclength.predict(mesh, t, u, lam, h)
        out = system.correct(mesh, u_pred, lam_pred, t, options)
        left = None if out is None else system.left_branch(mesh, out[0], out[1], lam, h)
        if out is None or (left is not None and options.off_branch == "reject"):
            rejected += 1
            ds *= options.reject
            if ds < options.ds_min:
                return finish("step", f"step fell below ds_min = {options.ds_min:g} at "
                                      f"{system.parameter_name} = {pmap.parameter(lam):.6g}")
            continue
        u_new, lam_new, iters = out
        if left is not None:
            if not folds and ds > 64 * options.ds_min:
                # before any fold, a step that leaves the branch has jumped over a fold onto
                # another branch: retry shorter
                rejected += 1
                ds *= 0.25
                continue
            # e.g. the lower branch reached g = 0 (at H_start) and crossed it
            return finish("left", f"left the flowing branch at {system.parameter_name} = "
                                  f"{pmap.parameter(lam_new):.6g}: {left}")
        if (lam_new - lam) * t.lam < 0:  # the fold event: the branch turned back in lambda
            folds.append(len(points) - 1)
        mesh_new, u_new, u_old, state = system.resolved(mesh, u_new, lam_new, u, options.tol)
        t = arclength.secant(mesh_new, u_new - u_old, lam_new - lam)
        mesh, u, lam = mesh_new, u_new, lam_new
        why = accept(ArcPoint(pmap.parameter(lam), lam, mesh, u, iters, h, state))
        if why is not None:
            return finish("stopped", why)
        ds = options.next_step(ds, iters)
    return finish("end", "reached the end")


# -- the flowing branch from onset ------------------------------------------------------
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

    A convenience over :func:`continue_branch`: the coordinate ``lambda = log(p/p_onset)``
    (:class:`LogParameter`), the first secant from the bifurcation itself (``g = 0`` at
    ``lambda = 0``), every point resolved to ``tol`` on layer-adapted pieces, the last one
    landed exactly on ``p_end``.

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
        The step fell below ``ds_min``, or more than ``max_steps`` steps were needed
        (diagnostics: the branch so far).
    """
    if not p_end > p_onset > 0:
        raise ValueError(f"need 0 < p_onset < p_end, got p_onset = {p_onset!r}, p_end = {p_end!r}")
    pmap = LogParameter(p_onset)
    lam_end = pmap.coordinate(p_end)
    st = start if start is not None else onset_state(family, p_onset, eps=min(ds, 0.5 * lam_end), tol=tol)
    options = ContinuationOptions(tol=tol, ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps)
    system = BranchSystem(family, pmap, ScaledArclength(_arc_weights), flowing_tol=tol, resolve=True, forward=True)
    points: list[BranchPoint] = []
    branch_points: list[float] = []

    def so_far(run: ContinuationRun | None = None) -> Branch:
        folds = () if run is None else tuple(points[i].parameter for i in run.folds)
        return Branch(family, p_onset, tuple(points), folds, tuple(branch_points),
                      0 if run is None else run.rejected)

    def record(pt: ArcPoint) -> str | None:
        assert pt.state is not None  # the system resolves every point
        sigma = growth_rate(pt.state.problem, pt.state) if monitor_stability else None
        bp = BranchPoint(pt.parameter, pt.state, pt.iterations, pt.step, sigma)
        if monitor_stability and points and points[-1].growth_rate is not None:
            prev = points[-1]
            if np.sign(prev.growth_rate) != np.sign(sigma):  # type: ignore[arg-type]
                branch_points.append(_bisect_branch_point(so_far(), prev, bp, tol))
        points.append(bp)
        if callback is not None and callback(bp) is False:
            return "stopped by the callback"
        return None

    lam0 = _infer_lambda(family, st, p_onset)
    run = continue_branch(system, st.mesh, st.u, lam0, options, previous=(np.zeros_like(st.u), 0.0),
                          end=p_end, state0=st, on_point=record)
    branch = so_far(run)
    if run.end == "step":
        if run.error is not None:
            raise run.error
        raise ConvergenceError(f"continuation {run.reason}", branch=branch,
                               suggestion="loosen tol or start closer to onset")
    if run.end == "max_steps":
        raise ConvergenceError(run.reason, branch=branch, suggestion="raise max_steps or ds_max")
    return branch


# -- a branch through its folds, on one mesh ----------------------------------------------
class LeadingGrowthRate:
    """``kappa`` times the leading eigenvalue of the linearisation about ``u`` on ``mesh`` (1/t0),
    solved at first use and kept.

    A trace needs the rate only at a few of its points (the fold's neighbourhood, its last
    point); a dense eigen-solve at each of its hundreds of points was half the cost of
    constructing a branch (issue 23).  The rate is always that of the point as it was traced
    (the mesh and state given here), also after the point is re-expressed in other units or
    on another mesh: the same number, whenever it is asked for.
    """

    def __init__(self, mesh: Mesh, u: np.ndarray) -> None:
        self.mesh, self.u = mesh, u

    @functools.cached_property
    def value(self) -> float:
        return self.mesh.problem.kappa * leading_eigenvalue(self.mesh, self.u)


@dataclass(frozen=True, eq=False)
class TracePoint(FrozenResult):
    """One point of :func:`trace_branch`: thickness, state, leading eigenvalue (times kappa: 1/t0),
    the last solved when first asked for (:class:`LeadingGrowthRate`)."""

    H: float
    u: np.ndarray = field(repr=False)
    mesh: Mesh = field(repr=False)
    leading_rate: LeadingGrowthRate = field(repr=False)
    newton_iterations: int

    @property
    def g(self) -> np.ndarray:
        return self.mesh.split(self.u)[0]

    @property
    def sigma(self) -> float:
        """The leading growth rate (1/t0; > 0: unstable)."""
        return self.leading_rate.value


@dataclass(frozen=True, repr=False, eq=False)
class BranchTrace(Result):
    """A branch followed by :func:`trace_branch`.

    ``turning_points`` are indices ``i`` with ``H`` turning between points
    ``i - 1``, ``i``, ``i + 1``; ``stop_reason`` says why the trace ended;
    ``error_estimate`` is the largest relative error of the points' ``g`` (their
    Chebyshev tails relative to max |g|, at least the corrector's ``tol``).
    """

    record_report = {"N": "stop_reason", "converged": "N", "message": "converged", "error_estimate": "message"}

    report_defaults = {"error_estimate": math.inf}

    points: list[TracePoint]
    turning_points: list[int]
    stop_reason: str

    @property
    def H(self) -> np.ndarray:
        return np.array([p.H for p in self.points])

    @property
    def sigma(self) -> np.ndarray:
        return np.array([p.sigma for p in self.points])


@blas_capped
def trace_branch(
    family: Family,
    mesh: Mesh,
    u0: np.ndarray,
    H0: float,
    direction: float,
    *,
    stop: Callable[[float, np.ndarray], str | None],
    ds: float = 0.02,
    ds_max: float = 0.2,
    ds_min: float = 1e-6,
    tol: float = 1e-11,
    max_steps: int = 400,
    g_scale: float | None = None,
) -> BranchTrace:
    """Pseudo-arclength continuation of ``F(u, H) = 0`` from the solution ``(u0, H0)``, through folds.

    A convenience over :func:`continue_branch`: the coordinate ``H`` itself
    (:class:`LinearParameter`), the inner product of ``(g/g_scale, H/H0)`` (an RMS over the
    nodes), one mesh for the whole trace, the corrector to ``tol``, every point recorded with
    the leading eigenvalue of its linearisation (a fold shows as a turning point of ``H``
    where it crosses zero; solved when first asked for, :class:`LeadingGrowthRate`), and the trace ending when it leaves the flowing branch.

    Parameters
    ----------
    family : callable H -> FluidityProblem
    mesh : Mesh
        Kept for the whole trace (choose it fine enough: the resolution of
        every point is checked and reported in ``message``).
    u0, H0 : a solution (converged state) and its thickness.
    direction : float
        Initial sign of ``dH/ds`` (-1: towards thinner layers).
    stop : callable (H, g) -> str or None
        Called at every accepted point; a string ends the trace with that reason.
    ds, ds_max, ds_min : float
        Arclength steps in units of ``(g/g_scale, H/H0)``.
    g_scale : float, optional
        Default ``max |g0|``.
    """
    Wu = np.zeros(mesh.size)
    gs = g_scale if g_scale is not None else float(np.max(np.abs(mesh.split(u0)[0])))
    Wu[: mesh.S] = 1.0 / (gs**2 * mesh.S)
    WH = 1.0 / H0**2
    options = ContinuationOptions(tol=tol, ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps,
                                  corrector_tol=tol, parameter_tol=tol, corrector_iterations=12,
                                  grow=1.5, easy=3, hard=5, off_branch="end")
    system = BranchSystem(family, LinearParameter(), QuadraticArclength(lambda m: (Wu, WH)), flowing_tol=1e-9,
                          parameter_name="H")
    pts: list[TracePoint] = []
    happy_all, worst_tail = True, 0.0

    def record(pt: ArcPoint) -> str | None:
        nonlocal happy_all, worst_tail
        pts.append(TracePoint(pt.parameter, pt.u, pt.mesh, LeadingGrowthRate(pt.mesh, pt.u), pt.iterations))
        if len(pts) == 1:
            return None
        happy, tail = resolution(pt.mesh, pt.u, 1e-9)
        happy_all = happy_all and all(happy)
        worst_tail = max(worst_tail, tail)
        return stop(pt.parameter, mesh.split(pt.u)[0])

    run = continue_branch(system, mesh, u0, H0, options, direction=direction, on_point=record)
    reason = "max_steps" if run.end == "max_steps" else run.reason
    msg = reason if happy_all else f"{reason}; some points under-resolved at N = {mesh.N}"
    turning = list(run.folds)
    return BranchTrace(pts, turning, reason, N=mesh.N, converged=run.end not in ("max_steps", "step"), message=msg,
                       error_estimate=max(worst_tail, tol))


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
#: and the Jop layer at theta = 24 deg, z_top = 0.5 and 0, R = 1.001 ... 1e4;
#: issue 23 counted factorisations: on 1.5 <= R < 2 the cosine needs 3-4 where the
#: composite needs 4-5 -- Eq. 18, 24 deg at z_top = 0.5 and 0, 28 deg -- and from
#: R = 2.1 on neither is better).
_ONSET_PREDICTOR_R = 2.0
#: ``h(0)`` of the free-surface inner problem ``h'' + h - zeta^(-1/2) h^2 = 0``, ``h'(0) = 0``,
#: ``h ~ sqrt(zeta)`` (:func:`ngf_spectral.analysis.asymptotics.tall_layer.surface_layer`, to
#: ~1e-13; tests/test_continuation.py solves it again): the composite's surface value.
SURFACE_LAYER_H0 = 0.6750364514210201
#: ``f(0) = 0`` for ``f(X) = 1 - (3/2) sech^2(X/2 + c)``: ``cosh^2 c = 3/2``.
_LAYER_SHIFT = math.acosh(math.sqrt(1.5))
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _wall_layer(X: np.ndarray) -> np.ndarray:
    """``f(X) = 1 - (3/2) sech^2(X/2 + c)``, ``f(0) = 0``, ``f -> 1``: the exact
    solution of the wall-layer equation ``f'' + f - f^2 = 0``."""
    return 1.0 - 1.5 / np.cosh(np.minimum(0.5 * np.maximum(X, 0.0) + _LAYER_SHIFT, 350.0)) ** 2


@functools.lru_cache(maxsize=256)
def _two_mode_integrals(H: float, z_top: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The onset predictor's projections: for ``phi_1 = cos(k z)``, ``phi_3 = cos(3 k z)``
    (``k = pi/2H``) and each test mode ``phi_j``, ``int (phi_1^2, 2 phi_1 phi_3, phi_3^2) phi_j /
    sqrt(z + z_top) dz``, by Gauss--Legendre in ``s = sqrt(z + z_top)`` (smooth there also at
    ``z_top = 0``); kept per (H, z_top): a single solve at one H repeats them."""
    k = 0.5 * math.pi / H
    s0, s1 = math.sqrt(z_top), math.sqrt(H + z_top)
    s = 0.5 * (s1 + s0) + 0.5 * (s1 - s0) * _GL_X
    z = s * s - z_top
    w = (s1 - s0) * _GL_W  # dz/sqrt(z + z_top) = 2 ds, ds = (s1 - s0)/2 dx
    p1, p3 = np.cos(k * z), np.cos(3.0 * k * z)
    q = np.stack([p1 * p1, 2.0 * p1 * p3, p3 * p3]) * w
    i1, i3 = q @ p1, q @ p3
    return (float(i1[0]), float(i1[1]), float(i1[2])), (float(i3[0]), float(i3[1]), float(i3[2]))


@functools.lru_cache(maxsize=256)
def _two_mode_amplitudes(a: float, b: float, H: float, z_top: float) -> tuple[float, float]:
    """``(c1, c3)`` of the Galerkin state ``c1 cos(k z) + c3 cos(3 k z)`` of the steady equation
    with the paper's BCs (``k = pi/2H``; both modes meet them): its projections on the two modes,
    ``(a - j^2 k^2) c_j H/2 = b int g^2 phi_j/sqrt(z + z_top)``, solved by Newton from the one-mode
    amplitude ``c1 = (a - k^2) (H/2)/(b int phi_1^3/sqrt(z + z_top))`` (the weakly nonlinear state).

    The one-mode state is off by 20-40 % at R = 1.5 (its shape, not its amplitude); the second
    mode takes the first Newton step from there down to 3-15 % (issue 23, counted: 4-6 instead
    of 5-9 iterations, no more factorisations, at every R tried in (1, 2): Eq. 18, Jop at 21.5,
    24, 28, 31 deg with z_top = 0, 0.5, 2).  Should Newton here fail (it has not), the one-mode
    state is returned.  A start needs no more than a few digits: Newton stops at a correction
    of 1e-6 (the amplitudes then to ~1e-12; 4 iterations at R = 1.5).  Kept per problem (a
    function of its arguments alone; a single solve asked again repeats it).
    """
    k = 0.5 * math.pi / H
    (i11, i13, i33), (j11, j13, j33) = _two_mode_integrals(H, z_top)
    # a - k^2 written with the mode's own k (not paper_static_rate / kappa: the division by kappa
    # would round differently, the last bit of c at 7% of (theta, H) near onset)
    lin1, lin3 = (a - k * k) * 0.5 * H, (a - 9.0 * k * k) * 0.5 * H  # int_0^H cos^2 = H/2
    c1 = lin1 / (b * i11)
    one_mode = (c1, 0.0)
    c3 = b * j11 * c1 * c1 / lin3  # the second projection with c3 in its linear term only
    for _ in range(12):
        f1 = lin1 * c1 - b * (i11 * c1 * c1 + i13 * c1 * c3 + i33 * c3 * c3)
        f3 = lin3 * c3 - b * (j11 * c1 * c1 + j13 * c1 * c3 + j33 * c3 * c3)
        a11, a13 = lin1 - b * (2.0 * i11 * c1 + i13 * c3), -b * (i13 * c1 + 2.0 * i33 * c3)
        a31, a33 = -b * (2.0 * j11 * c1 + j13 * c3), lin3 - b * (j13 * c1 + 2.0 * j33 * c3)
        det = a11 * a33 - a13 * a31
        if not (math.isfinite(det) and det != 0.0):
            return one_mode
        d1, d3 = (a13 * f3 - a33 * f1) / det, (a31 * f1 - a11 * f3) / det
        c1, c3 = c1 + d1, c3 + d3
        if abs(d1) + abs(d3) <= 1e-6 * abs(c1):
            break
    return (c1, c3) if math.isfinite(c1) and math.isfinite(c3) and c1 > 0 else one_mode


def leading_order_guess(problem: FluidityProblem) -> Callable[[np.ndarray], np.ndarray]:
    """A start for Newton at any height, from the leading terms of the two expansions.

    * Near onset (``R = H/H_stop < 2``, paper BCs): the weakly nonlinear
      state ``c cos(pi z/2H)`` (docs/design.md, section 3; the leading term of
      ``ngf_spectral.analysis.asymptotics.onset_expansion``), with the
      projected amplitude ``c = lambda_1 int phi^2 / (b int phi^3/sqrt(z + z_top))``
      and ``lambda_1 = a - (pi/2H)^2`` in closed form, corrected by the
      Galerkin state on ``cos(pi z/2H)`` and ``cos(3 pi z/2H)``
      (:func:`_two_mode_amplitudes`: 4-6 Newton iterations at R = 1.5 instead of 7-9).
    * Otherwise the leading-order tall-layer composite (the leading term of
      ``tall_layer_expansion``): the outer, local solution
      ``(a/b) sqrt(z + z_top)`` (``a g = b g^2/sqrt(z + z_top)``) times the
      wall layer ``f(sqrt(a)(H + ell_b - z))`` at a Dirichlet or Robin base
      (and ``f(sqrt(a)(z + ell_s))`` at such a surface), where ``f`` solves
      ``f'' + f - f^2 = 0``, ``f(0) = 0``, ``f(inf) = 1`` (the steady
      equation with ``z + z_top`` frozen at the wall); a Robin length ``ell``
      moves the wall's zero outside the layer by ``ell`` (leading order).
      At a Neumann surface the outer solution's depth is shifted by
      ``h0^2/sqrt(a)`` (``h0`` = :data:`SURFACE_LAYER_H0`), so that at
      ``z_top = 0`` it starts at the surface layer's ``g(0) = (a/b) h0 a^(-1/4)``
      with a finite slope: unshifted, ``sqrt(z)``'s infinite slope made the
      first Newton step a wasted full-size correction of ``dg/dz``, and its
      surface value 0 was the largest error.  (Issue 23, counted: 105 instead
      of 132 factorisations over 50 solves -- Jop at 24 and 28 deg, H = 6 ... 3000 d,
      z_top = 0.5 and 0, Dirichlet and Robin bases; Eq. 18 at R = 2 ... 1e4.)
      The shifted outer solution still has a slope ``s0 = (a/b)/(2 sqrt(shift))`` at
      the surface, where ``dg/dz = 0``; ``- s0 z exp(-sqrt(a) z)`` takes it out over the
      surface layer's width ``1/sqrt(a)`` and keeps ``g(0)``: the flux ``H dg/dz``, the
      largest part of the unknowns, was the first step's largest error (0.1-0.4 of
      ``max |H w|``).  (Issue 23, counted over 30 solves -- Jop at 24 deg, H = 6 ... 3000 d,
      z_top = 0 and 0.5, Dirichlet and Robin:1 bases; Eq. 18 at R = 2.5 ... 1e4: 54
      instead of 64 factorisations; one solve is 0.77-1.01x the time it took, measured.)

    The steady operator is concave in ``g`` (``-b g^2``), so Newton from the
    composite, which lies above the flowing state in the interior, descends to
    it without crossing ``g = 0`` (measured: 5-15 iterations at every R tried
    from 1.001 to 1e4).
    """
    a, b, H, zt = problem.a, problem.b, problem.H, problem.z_top
    if problem.paper_bcs and problem.R < _ONSET_PREDICTOR_R:
        k = 0.5 * math.pi / H
        c1, c3 = _two_mode_amplitudes(a, b, H, zt)

        def two_mode(z: np.ndarray) -> np.ndarray:
            kz = k * np.asarray(z)
            return c1 * np.cos(kz) + c3 * np.cos(3.0 * kz)

        return two_mode
    ra = math.sqrt(a)
    ell_s, ell_b = problem.surface.ell, problem.base.ell
    shift = zt if math.isfinite(ell_s) else zt + SURFACE_LAYER_H0**2 / ra
    # at a Neumann surface, the outer solution's slope there, taken out over the surface layer
    slope = 0.0 if math.isfinite(ell_s) else (a / b) * 0.5 / math.sqrt(shift)

    def guess(z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        g = (a / b) * np.sqrt(z + shift)
        if slope:
            g = g - slope * z * np.exp(-ra * z)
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
