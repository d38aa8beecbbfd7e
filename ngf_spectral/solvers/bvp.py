"""Steady flowing states: Newton--Kantorovich on Chebyshev collocation.

We solve ``F(g) = g_zz + a g - b g^2/sqrt(z + z_top) = 0`` with the
problem's Robin conditions (the steady form of Eqs. 7, 17, and Eq. 18).
Newton--Kantorovich linearises the *continuous* operator,
``F'(g) dg = dg_zz + (a - 2 b g/sqrt(z + z_top)) dg``, and the correction
solves ``F'(g) dg = -F(g)`` on the mesh of :mod:`ngf_spectral.spectral.collocation`,
where the map ``x = sqrt(z + z_top)`` makes all coefficients polynomial so
that the iteration converges spectrally also for ``z_top = 0``.

Newton is the package's one damped Newton
(:func:`ngf_spectral.solvers.newton.damped_newton`: natural monotonicity
damping, the relative stop rule with its round-off exit, the
contraction-based error estimate).  Here it runs with chord steps: once a
full step is below 1e-3 (the quadratic phase) it continues on the same
factors, refactoring only if they contract by less than 1/2, and a
:class:`FactorCache` carries factors from one problem of a sweep to the next.

Resolution: the solvers start on the a-priori mesh of
:func:`ngf_spectral.spectral.collocation.apriori_mesh` (degrees per piece
from R and tol); the degree of every unhappy piece then grows by 1.5 until
the Chebyshev coefficients of the solution pass the happiness test of
:func:`ngf_spectral.spectral.chebyshev.piecewise_resolution` at the
requested tolerance.

BLAS threads are capped in the public entry points (:data:`BLAS_THREADS`).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.blas import BLAS_THREADS, blas_capped
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.local_term import QuadraticLocalTerm, batch_weighted_value
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import Result, readonly
from ngf_spectral.solvers.block_lu import LUFactors
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.solvers.newton import (
    NEWTON_TOL_FLOOR,
    NewtonReport,
    Solve,
    contraction_estimate,
    damped_newton,
    lu_factor,
    lu_solve,
    max_abs_scale,
)
from ngf_spectral.spectral import chebyshev as cheb
from ngf_spectral.spectral.collocation import Mesh, apriori_mesh, build_mesh, relayout

__all__ = ["NewtonReport", "SteadyState", "FactorCache", "newton", "residual", "jacobian", "solve_steady", "solve_from", "resolution", "rescaled_state", "froude_number",
           "check_flowing", "BLAS_THREADS", "blas_capped", "lu_factor", "lu_solve", "newton_tolerance",
           "chord_batch"]

_EPS = np.finfo(float).eps

@dataclass(frozen=True, repr=False, eq=False)
class SteadyState(Result):
    """A steady solution ``g(z)`` on a Chebyshev mesh, with its own error report.

    Headline quantity: the profile ``g(z)``; ``error_estimate`` is relative to ``max |g|``.

    Attributes
    ----------
    problem : FluidityProblem
    mesh : Mesh
    u : ndarray
        Nodal values ``[g; H w]`` on ``mesh`` (pieces concatenated), ``w = dg/dz``
        (the flux is scaled by H, see ``Mesh.flux_scale``).
    N : int
        Total polynomial degree used.
    coefficient_tail : float
        Largest trailing Chebyshev coefficient (after the happiness cutoff)
        relative to ``max |g|``.
    error_estimate : float
        ``max(coefficient_tail, Newton error estimate)``, relative to ``max |g|``.
    newton : NewtonReport
        The Newton report of the final resolution.
    resolution_history : list of (N, happy, tail)
    """

    problem: FluidityProblem
    mesh: Mesh
    u: np.ndarray
    coefficient_tail: float
    newton: NewtonReport
    resolution_history: list[tuple[int, bool, float]] = field(default_factory=list)

    @property
    def z(self) -> np.ndarray:
        return self.mesh.z

    @property
    def g(self) -> np.ndarray:
        """Fluidity at the nodes ``z``."""
        return self.u[: self.mesh.S]  # (mesh.split's g, without computing w)

    @property
    def w(self) -> np.ndarray:
        """``dg/dz`` at the nodes ``z``."""
        return self.mesh.split(self.u)[1]

    def __call__(self, z: np.ndarray | float) -> np.ndarray:
        """Interpolate ``g`` to depths ``z`` (spectrally accurate)."""
        return self.mesh.evaluate(self.g, np.asarray(z, dtype=float))

    @property
    def g_surface(self) -> float:
        return float(self.g[0])

    @property
    def max_g(self) -> float:
        return float(np.max(np.abs(self.g)))

    def integral(self, f: np.ndarray) -> float:
        """``int_0^H f dz`` for nodal values ``f`` (Clenshaw--Curtis)."""
        return float(self.mesh.quadrature_weights @ f)

    def first_moment(self) -> float:
        """``int_0^H z g dz``; the Froude number is proportional to it (Eq. 20)."""
        return self.integral(self.mesh.z * self.g)

    def froude_number(self, mu: float) -> float:
        """``Fr = <v>/sqrt(G H)`` of this state at ``mu = tan theta`` (:func:`froude_number`)."""
        return float(froude_number(self.mesh, self.g, mu))

    def integral_to_base(self) -> np.ndarray:
        """Nodal values of ``int_z^H g dz'`` (the velocity up to the factor mu, Eq. 19)."""
        return self.mesh.integral_to_base(self.g)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The problem, the report and ``z, g, dg_dz, int_z^H g`` as columns (for export)."""
        scalars = {"N": self.N, "error_estimate": self.error_estimate,
                   "coefficient_tail": self.coefficient_tail, "g_surface": self.g_surface,
                   "first_moment": self.first_moment(), "newton_converged": self.newton.converged,
                   "newton_iterations": self.newton.iterations}
        profiles = {"z": self.z, "g": self.g, "dg_dz": self.w, "integral_to_base": self.integral_to_base()}
        return self.problem.describe(), scalars, profiles

    def _derive_report(self) -> dict[str, Any]:
        # converged: Newton converged on the final mesh (a state is returned only when resolved too).
        return {"converged": bool(self.newton.converged),
                "message": f"resolved at N = {self.N} (Chebyshev tail {self.coefficient_tail:.1e} of max |g|), "
                f"Newton {'converged' if self.newton.converged else 'did not converge'} "
                f"in {self.newton.iterations} iterations"}


# -- the discrete operator ----------------------------------------------------
def residual(mesh: Mesh, u: np.ndarray) -> np.ndarray:
    """Collocation residual of ``g_y = z_y w``, ``w_y = -z_y f(g, sqrt(z + z_top))``
    followed by the constraint rows; ``u = [g; H w]`` (flux rows times H).

    ``f`` is the problem's local term (``a g - b g^2/sqrt(z + z_top)`` unless
    it has another); the rows are :class:`ngf_spectral.solvers.collocated.CollocatedEquation`'s.
    """
    return collocated(mesh).residual(u)


#: Relative Newton step below which :func:`newton` continues with chord
#: steps on the same factors, while each is at most :data:`_CHORD_CONTRACTION`
#: times the one before (then it refactors).  Measured (issue 23: 23 single
#: solves from the leading-order predictor, Eq. 18 at R = 1.0001 ... 1e4 and the
#: Jop layer at 24 deg, H = 4 ... 3000 d, z_top = 0.5 and 0): 58 factorisations
#: in all and at most 10 iterations, against 75 and 9 with the former 1e-3 and
#: 1/2; 1/2 with 3e-2 took 51 but up to 17 iterations of slow chord steps.
#: Same convergence test and error estimate.
_CHORD_SWITCH = 3e-2
_CHORD_CONTRACTION = 0.2


def jacobian(mesh: Mesh, u: np.ndarray) -> np.ndarray:
    """Fréchet derivative of :func:`residual` at ``u`` (exact, not differenced)."""
    return collocated(mesh).jacobian(u)


@dataclass
class FactorCache:
    """A Jacobian factorisation kept between solves of neighbouring problems.

    Along a sweep the Jacobian changes little from one parameter value to the
    next; :func:`newton` first tries chord (simplified Newton) steps with the
    cached LU factors and only refactors when they contract too slowly.
    Valid only for meshes of the same layout (checked).
    """

    layout: tuple[tuple[int, float, float], ...] | None = None
    #: the factors (:meth:`~ngf_spectral.solvers.collocated.CollocatedEquation.factor_jacobian`), a Solve
    lu: LUFactors | None = None
    refactorisations: int = 0
    chord_solves: int = 0


@blas_capped  # public: called directly too (analysis.convergence), not only inside a capped solve
def newton(
    mesh: Mesh,
    u0: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iter: int = 40,
    cache: FactorCache | None = None,
) -> tuple[np.ndarray, NewtonReport]:
    """Damped Newton for ``residual(mesh, u) = 0`` from ``u0 = [g; H w]``.

    The package's one Newton (:func:`ngf_spectral.solvers.newton.damped_newton`)
    with chord steps below :data:`_CHORD_SWITCH`: stops when the relative
    correction is below ``tol`` (floored at a few hundred ulps so that the
    test is always reachable), or when corrections stop contracting below
    ``sqrt(tol)`` (round-off reached).  With a ``cache`` holding factors for
    this mesh layout, chord steps with them come first, and every new
    factorisation is kept in it for the next problem.
    """

    equation = collocated(mesh)
    if cache is None:  # (the single solve: no bookkeeping around the factors)
        return damped_newton(equation.residual, equation.factor_jacobian, u0, tol=tol, max_iter=max_iter,
                             scale=max_abs_scale, chord_switch=_CHORD_SWITCH, chord_contraction=_CHORD_CONTRACTION)

    def factorize(u: np.ndarray) -> Solve | None:
        lu = equation.factor_jacobian(u)
        if lu is None:
            return None
        if cache is not None:
            cache.layout, cache.lu = mesh.layout, lu
            cache.refactorisations += 1
        return lu

    chord_factors: Solve | None = None
    on_chord_step = None
    if cache is not None:
        if cache.lu is not None and cache.layout == mesh.layout:
            chord_factors = cache.lu

        def on_chord_step() -> None:
            cache.chord_solves += 1

    return damped_newton(equation.residual, factorize, u0, tol=tol, max_iter=max_iter, scale=max_abs_scale,
                         chord_switch=_CHORD_SWITCH, chord_contraction=_CHORD_CONTRACTION,
                         chord_factors=chord_factors, on_chord_step=on_chord_step)


def resolution(mesh: Mesh, u: np.ndarray, tol: float) -> tuple[list[bool], float]:
    """Per piece, is g resolved to ``tol``?  And the error estimate, relative to max |g|.

    The rule is :func:`ngf_spectral.spectral.chebyshev.piecewise_resolution`
    applied to ``g``, with ``max |g|`` as the scale: the estimate is the
    truncation error of the interpolant.  Tolerances below the round-off
    floor (~1e-13 relative) are met only up to it.
    """
    g = u[: mesh.S]  # (mesh.split's g, without computing w)
    return cheb.piecewise_resolution(mesh.coefficients(g), tol, max(float(np.abs(g).max()), _EPS))


def froude_number(mesh: Mesh, g: np.ndarray, mu: float) -> float | np.ndarray:
    """The one Froude integral: ``Fr = <v>/sqrt(G H) = mu int_0^H z g dz / H^(3/2)`` (Eqs. 19-20).

    ``<v> = (1/H) int_0^H v dz`` with ``v(z) = mu int_z^H g`` (Eq. 19), by parts
    ``= (mu/H) int_0^H z g dz``; lengths in d, g in sqrt(G/d).  For the scaled
    problem Eq. 18 (lengths in H, ``H = 1``) pass ``mu = R``: Eq. 20.  ``g`` holds
    nodal values on ``mesh`` (shape ``(S,)``, or ``(T, S)`` for T states at once).
    """
    w = mesh.quadrature_weights
    out = mu * (np.asarray(g) @ (w * mesh.z)) / mesh.problem.H ** 1.5
    return float(out) if np.ndim(out) == 0 else out


def rescaled_state(state: SteadyState, problem: FluidityProblem) -> SteadyState:
    """``state`` as the solution of ``problem``, which differs from ``state.problem`` only in ``b``.

    The steady equation ``g'' + a g - b g^2/sqrt(z + z_top) = 0`` (and its Robin
    conditions) is invariant under ``(g, b) -> (c g, b/c)``: with
    ``c = state.problem.b / problem.b`` the scaled values solve ``problem``
    exactly, with the same resolution and the same relative error estimate.
    Solvers use it to work at ``b = a`` (``g`` of order one) whatever the
    material's scales, and report the answer for the problem asked.
    """
    old = state.problem
    same_but_b = type(old) is type(problem) and _fields_but_b(type(problem))(old) == _fields_but_b(type(problem))(problem)
    if same_but_b and old.b == problem.b:  # (state.problem == problem)
        return state
    local = problem.local  # (problem.local_term is this, or the QuadraticLocalTerm of a and b when None)
    if not same_but_b or not problem.b > 0 or not (local is None or type(local) is QuadraticLocalTerm):
        raise ValueError("rescaled_state: the problems must differ only in b > 0 (quadratic local term)")
    c = old.b / problem.b
    mesh = state.mesh.with_problem(problem)
    if type(state) is SteadyState:
        # the state's fields with three replaced, without the constructor: the others are frozen
        # already, and the derived report (converged, message) reads only newton, N and
        # coefficient_tail, which rescaling keeps (issue 23: a construction was ~3 % of a solve)
        rescaled = object.__new__(SteadyState)
        fields = rescaled.__dict__
        fields.update(state.__dict__)
        fields.update(problem=problem, mesh=mesh, u=readonly(state.u * c))
        return rescaled
    # (dataclasses.replace, written out: the fields but the report, which is derived again)
    return type(state)(problem, mesh, state.u * c, state.coefficient_tail, state.newton,
                       state.resolution_history, N=state.N, error_estimate=state.error_estimate, status=state.status)


_FIELDS_BUT_B: dict[type, Callable[[Any], tuple[Any, ...]]] = {}


def _fields_but_b(cls: type) -> Callable[[Any], tuple[Any, ...]]:
    """The fields of a problem class other than ``b``, as one getter of their tuple (what
    :func:`rescaled_state` compares)."""
    getter = _FIELDS_BUT_B.get(cls)
    if getter is None:
        names = tuple(f.name for f in dataclasses.fields(cls) if f.name != "b")  # type: ignore[arg-type]
        getter = _FIELDS_BUT_B[cls] = operator.attrgetter(*names)
    return getter


def check_flowing(mesh: Mesh, u: np.ndarray, tol: float) -> str | None:
    """Why ``u`` is not a physical flowing state, or None if it is one.

    Physical means: not the trivial state, and ``g > 0`` inside the layer
    (docs/design.md, section 3: sign-changing solutions exist and solvers do
    converge to them).
    """
    g = u[: mesh.S]  # (mesh.split's g, without computing w)
    gmax = float(np.abs(g).max())
    p = mesh.problem
    # relative to the natural magnitude a sqrt(z)/b of the state: an absolute floor would call
    # a legal tiny-scale state (phi = 1e-100: g ~ 1e-50) trivial
    local = abs(p.a) / p.b * math.sqrt(p.H + p.z_top) if p.b > 0 else 1.0
    if gmax < 1e-8 * (local if local > 0 else 1.0):
        return f"converged to the trivial state g = 0 (max |g| = {gmax:.3g})"
    # the nodes inside, and the ends that are not Dirichlet (a Dirichlet end is zero to round-off)
    inner = g[(0 if p.surface.ell != 0 else 1) : (g.size if p.base.ell != 0 else g.size - 1)]
    gmin = float(inner.min())
    # (max g <= 0 needs max g only when the inner nodes do not show g > 0 already)
    if gmin <= -max(tol, 1e3 * _EPS) * gmax or (gmin <= 0 and float(g.max()) <= 0):
        return f"solution changes sign (min g = {gmin:.3g}, max |g| = {gmax:.3g}): not the physical branch"
    return None


def initial_state(mesh: Mesh, guess: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``[g; H w]`` on ``mesh`` from a callable ``g(z)``; ``w`` by spectral differentiation."""
    g = np.asarray(guess(mesh.z), dtype=float)
    gy, zy = mesh.diff_y(g), mesh.dz_dy
    # (mesh.join, written into one vector: H w = H (g_y / z_y), 0 where z_y = 0)
    u = np.zeros(2 * g.size)
    u[: g.size] = g
    flux = np.divide(gy, zy, out=u[g.size :], where=zy > 0)
    flux *= mesh.flux_scale
    return u


@blas_capped
def solve_steady(
    problem: FluidityProblem,
    guess: Callable[[np.ndarray], np.ndarray] | SteadyState,
    *,
    tol: float = 1e-10,
    n: int | None = None,
    max_n: int = 384,
    mesh: Mesh | None = None,
    require_flowing: bool = True,
) -> SteadyState:
    """Solve the steady problem to relative accuracy ``tol`` from ``guess``.

    Parameters
    ----------
    problem : FluidityProblem
    guess : callable z -> g, or SteadyState
        Initial iterate.  A ``SteadyState`` (e.g. the previous point of a
        continuation) is transferred through the reference coordinate.
    tol : float
        Relative accuracy in ``max |g|``, in [1e-14, 1e-2].
    n : int, optional
        Starting degree per piece (default: that of ``guess``, or the
        a-priori degrees of :func:`ngf_spectral.spectral.collocation.apriori_degrees`).
    max_n : int
        Largest degree per piece before giving up.
    mesh : Mesh, optional
        Start on this mesh instead of a layer-adapted one.
    require_flowing : bool
        Reject (with ConvergenceError) the trivial and sign-changing states.

    Raises
    ------
    ConvergenceError
        Newton fails, the resolution limit is reached, or the result is not
        on the flowing branch; ``diagnostics`` holds the best iterate.
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    if not (isinstance(guess, SteadyState) or callable(guess)):
        raise ValueError(f"guess must be a callable z -> g(z) or a SteadyState, got {guess!r}")
    tol = check.tolerance("tol", tol)
    if mesh is None:
        if isinstance(guess, SteadyState) and n is None:
            mesh = relayout(guess.mesh, problem)
        else:
            mesh = (apriori_mesh(problem, tol) if n is None
                    else build_mesh(problem, n=check.integer("n", n, 4, max_n)))
    if isinstance(guess, SteadyState):
        u = guess.mesh.transfer(guess.u, mesh)
    else:
        u = initial_state(mesh, guess)
        if not np.all(np.isfinite(u)):
            raise ValueError("guess must return finite values at the nodes (it gave NaN or inf)")
    return solve_from(mesh, u, tol=tol, max_n=max_n, require_flowing=require_flowing)


@blas_capped
def solve_from(
    mesh: Mesh,
    u: np.ndarray,
    *,
    tol: float = 1e-10,
    max_n: int = 384,
    require_flowing: bool = True,
    cache: FactorCache | None = None,
    converged: NewtonReport | None = None,
) -> SteadyState:
    """:func:`solve_steady` from nodal values ``u = [g; H w]`` on ``mesh`` (the problem is ``mesh.problem``).

    ``converged``: the report of a Newton (chord) solve that already brought
    ``u`` to :func:`newton_tolerance` on this mesh (e.g. :func:`chord_batch`);
    the first Newton solve is then skipped and everything else (resolution,
    refinement, the flowing-branch check, the error estimate) is as usual.
    """
    tol = check.tolerance("tol", tol)
    max_n = check.integer("max_n", max_n, 4, 4096)
    history: list[tuple[int, bool, float]] = []
    newton_tol = newton_tolerance(tol)
    report = _NO_NEWTON

    def fail(message: str, suggestion: str) -> ConvergenceError:
        return ConvergenceError(message, best_iterate=mesh.split(u)[0], z=mesh.z, N=mesh.N,
                                newton=report, resolution_history=history, suggestion=suggestion)

    while True:
        if converged is not None and converged.converged:
            report, converged = converged, None
        else:
            u, report = newton(mesh, u, tol=newton_tol, cache=cache)
        happy, tail = resolution(mesh, u, tol)
        history.append((mesh.N, all(happy), tail))
        if not report.converged:
            raise fail(f"Newton did not converge at N = {mesh.N}",
                       "start from a state on the branch (continuation), or refine the guess")
        if require_flowing:
            why = check_flowing(mesh, u, tol)
            if why is not None:
                raise fail(why, "use continuation from H_stop (ngf_spectral.solvers.continuation)")
        if all(happy):
            break
        if max(p.n for p in mesh.pieces) >= max_n:
            raise fail(f"solution not resolved to tol = {tol:g} by degree {max_n} per piece (tail {tail:.2e})",
                       "loosen tol or raise max_n")
        finer = mesh.refined(1.5, [not h for h in happy])
        u = mesh.transfer(u, finer)
        mesh = finer
    err = max(tail, report.error_estimate)
    return SteadyState(mesh.problem, mesh, u, N=mesh.N, coefficient_tail=tail, error_estimate=err, newton=report, resolution_history=history)


#: The report of a solve before its first Newton (what a failure then carries); immutable, shared.
_NO_NEWTON = NewtonReport(False, 0)


def newton_tolerance(tol: float) -> float:
    """Relative Newton tolerance used by :func:`solve_from` for accuracy ``tol``
    (``1e-2 tol``, at most 1e-12, floored at 200 ulps)."""
    return max(min(1e-2 * tol, 1e-12), NEWTON_TOL_FLOOR)


@blas_capped
def chord_batch(
    meshes: list[Mesh], U: np.ndarray, cache: FactorCache, tol: float, max_steps: int = 25,
) -> list[NewtonReport | None]:
    """Chord iterations for several problems at once, with one set of factors.

    ``meshes`` share one layout and one system template (e.g. Eq. 18 at
    neighbouring R: only ``a`` and ``b`` differ); ``U`` holds their iterates as
    columns and is updated in place.  Every iteration is one product with the
    template and one LAPACK solve with all columns as right-hand sides -- the
    per-point Python cost of a sweep is what this removes.  Each column obeys
    the rules of the chord steps in :func:`newton`: it stops when its
    relative step is below :func:`newton_tolerance` (report: converged, with
    the contraction-based error estimate), and it is abandoned (None) as soon
    as it contracts by less than 1/2 or leaves the finite numbers -- the
    caller then solves that problem on its own.  The factors are those in
    ``cache`` if it holds this layout, else of the Jacobian at the first column.
    """
    m0 = meshes[0]
    K = len(meshes)
    tol_eff = max(newton_tolerance(tol), NEWTON_TOL_FLOOR)
    eq0 = collocated(m0)
    factors = cache.lu if cache.layout == m0.layout else None
    if factors is None:
        factors = eq0.factor_jacobian(U[:, 0])
        if factors is None:
            return [None] * K
        cache.layout, cache.lu = m0.layout, factors
        cache.refactorisations += 1
    T, P, S, points = eq0.template, m0.P, m0.S, eq0.points
    R = P.shape[0]
    terms = [m.problem.local_term for m in meshes]
    Hs = m0.flux_scale
    steps: list[list[float]] = [[] for _ in range(K)]
    status: list[int] = [0] * K  # 0 active, 1 converged, -1 abandoned
    contraction = np.zeros(K)
    for _ in range(max_steps):
        act = np.flatnonzero(np.asarray(status) == 0)
        if act.size == 0:
            break
        Ua = U[:, act]
        gt = P @ Ua[:S]
        F = T @ Ua
        F[R : 2 * R] += batch_weighted_value([terms[k] for k in act.tolist()], gt, points, Hs)
        D = -factors(F)
        cache.chord_solves += 1
        with np.errstate(invalid="ignore", over="ignore"):
            rel = np.max(np.abs(D), axis=0) / np.maximum(np.max(np.abs(Ua), axis=0), _EPS)
        for i, k in enumerate(act.tolist()):
            r = float(rel[i])
            if not math.isfinite(r):
                status[k] = -1
                continue
            if steps[k]:
                contraction[k] = r / steps[k][-1] if steps[k][-1] > 0 else 0.0
                if contraction[k] > 0.5:
                    status[k] = -1
                    continue
            U[:, k] += D[:, i]
            steps[k].append(r)
            if r <= tol_eff:
                status[k] = 1
    out: list[NewtonReport | None] = []
    for k in range(K):
        if status[k] != 1:
            out.append(None)
            continue
        c, last = float(contraction[k]), steps[k][-1]
        out.append(NewtonReport(True, len(steps[k]), steps[k], [1.0] * len(steps[k]), c, contraction_estimate(last, c)))
    return out
