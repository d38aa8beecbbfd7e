"""Steady flowing states: Newton--Kantorovich on Chebyshev collocation.

We solve ``F(g) = g_zz + a g - b g^2/sqrt(z + z_top) = 0`` with the
problem's Robin conditions (the steady form of Eqs. 7, 17, and Eq. 18).
Newton--Kantorovich linearises the *continuous* operator,
``F'(g) dg = dg_zz + (a - 2 b g/sqrt(z + z_top)) dg``, and the correction
solves ``F'(g) dg = -F(g)`` on the mesh of :mod:`ngf_spectral.collocation`,
where the map ``x = sqrt(z + z_top)`` makes all coefficients polynomial so
that the iteration converges spectrally also for ``z_top = 0``.

Newton is damped by the natural monotonicity test (Deuflhard): a step
``lambda dg`` is accepted when the simplified correction at the new point,
computed with the *same* factorisation, is smaller than ``(1 - lambda/4)``
times ``dg``.  It stops when the relative correction is below the Newton
tolerance, or when it no longer contracts at round-off level; its error
estimate is ``|dg| c/(1 - c)`` with ``c`` the observed contraction.

Resolution adapts: the degree of every piece grows by 1.5 until the
Chebyshev coefficients of the solution pass the happiness test of
:func:`ngf_spectral.chebyshev.is_happy` at the requested tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ngf_spectral import validation as check
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import FrozenResult
from ngf_spectral.spectral import chebyshev as cheb
from ngf_spectral.spectral.collocation import Mesh, build_mesh, relayout

__all__ = ["NewtonReport", "SteadyState", "FactorCache", "newton", "residual", "jacobian", "solve_steady", "solve_from", "resolution",
           "check_flowing"]

_EPS = np.finfo(float).eps
#: Relative size of the Chebyshev tail that round-off leaves in a converged
#: solution; tolerances below it are met only up to it (and say so).


@dataclass(frozen=True)
class NewtonReport(FrozenResult):
    """What one Newton solve did.

    Attributes
    ----------
    converged : bool
    iterations : int
    step_history : list of float
        Relative corrections ``|dg|_inf / |g|_inf``, one per iteration.
    damping_history : list of float
        Accepted damping factors.
    contraction : float
        Last observed ratio of successive corrections.
    error_estimate : float
        Contraction-based bound on the remaining relative error.
    """

    converged: bool
    iterations: int
    step_history: list[float] = field(default_factory=list)
    damping_history: list[float] = field(default_factory=list)
    contraction: float = 0.0
    error_estimate: float = math.inf


@dataclass(frozen=True)
class SteadyState(FrozenResult):
    """A steady solution ``g(z)`` on a Chebyshev mesh, with its own error report.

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
    N: int
    coefficient_tail: float
    error_estimate: float
    newton: NewtonReport
    resolution_history: list[tuple[int, bool, float]] = field(default_factory=list)

    @property
    def z(self) -> np.ndarray:
        return self.mesh.z

    @property
    def g(self) -> np.ndarray:
        """Fluidity at the nodes ``z``."""
        return self.mesh.split(self.u)[0]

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

    def integral_to_base(self) -> np.ndarray:
        """Nodal values of ``int_z^H g dz'`` (the velocity up to the factor mu, Eq. 19)."""
        return self.mesh.integral_to_base(self.g)


# -- the discrete operator ----------------------------------------------------
def residual(mesh: Mesh, u: np.ndarray) -> np.ndarray:
    """Collocation residual of ``g_y = z_y w``, ``w_y = -z_y (a g - b g^2/sqrt(z + z_top))``
    followed by the constraint rows; ``u = [g; H w]`` (flux rows times H)."""
    p = mesh.problem
    Hs = mesh.flux_scale
    g, wt = u[: mesh.S], u[mesh.S :]  # wt = H w, see Mesh.flux_scale
    gt = mesh.P @ g
    top = mesh.PD @ g - (mesh.zy_t / Hs) * (mesh.P @ wt)
    if p.local is not None:  # a general local term f(g, s), s = sqrt(z + z_top)
        bottom = mesh.PD @ wt + Hs * mesh.zy_t * p.local.value(gt, np.sqrt(mesh.z_t + p.z_top))
        return np.concatenate([top, bottom, mesh.constraint_rows @ u])
    bottom = mesh.PD @ wt + Hs * (p.a * mesh.zy_t * gt - p.b * mesh.zy_rsq_t * gt * gt)
    return np.concatenate([top, bottom, mesh.constraint_rows @ u])


def jacobian(mesh: Mesh, u: np.ndarray) -> np.ndarray:
    """Fréchet derivative of :func:`residual` at ``u`` (exact, not differenced)."""
    p = mesh.problem
    gt = mesh.P @ mesh.split(u)[0]
    if p.local is not None:
        return mesh.system_matrix(np.asarray(p.local.dg(gt, np.sqrt(mesh.z_t + p.z_top)), dtype=float))
    return mesh.system_matrix(np.full(gt.size, p.a), -2.0 * p.b * mesh.zy_rsq_t * gt)


@dataclass
class FactorCache:
    """A Jacobian factorisation kept between solves of neighbouring problems.

    Along a sweep the Jacobian changes little from one parameter value to the
    next; :func:`newton` first tries chord (simplified Newton) steps with the
    cached LU factors and only refactors when they contract too slowly.
    Valid only for meshes of the same layout (checked).
    """

    layout: tuple[tuple[int, float, float], ...] | None = None
    lu: tuple[np.ndarray, np.ndarray] | None = None
    refactorisations: int = 0
    chord_solves: int = 0


def _chord(
    mesh: Mesh, u: np.ndarray, cache: FactorCache, tol_eff: float, steps: list[float], max_steps: int = 12
) -> tuple[np.ndarray, bool, float]:
    """Chord iterations with the cached factors: (u, converged, contraction)."""
    assert cache.lu is not None
    c, prev = 0.0, None
    for _ in range(max_steps):
        d = -sla.lu_solve(cache.lu, residual(mesh, u))
        cache.chord_solves += 1
        if not np.all(np.isfinite(d)):
            return u, False, c
        scale = max(float(np.max(np.abs(u))), _EPS)
        rel = float(np.max(np.abs(d))) / scale
        if prev is not None:
            c = rel / prev if prev > 0 else 0.0
            if c > 0.5:
                return u, False, c  # too slow (or diverging): refactor instead
        u = u + d
        steps.append(rel)
        if rel <= tol_eff:
            return u, True, c
        prev = rel
    return u, False, c


def newton(
    mesh: Mesh,
    u0: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iter: int = 40,
    cache: FactorCache | None = None,
) -> tuple[np.ndarray, NewtonReport]:
    """Damped Newton for ``residual(mesh, u) = 0`` from ``u0 = [g; H w]``.

    Stops when the relative correction is below ``tol`` (floored at a few
    hundred ulps so that the test is always reachable), or when corrections
    stop contracting below ``sqrt(tol)`` (round-off reached).  With a
    ``cache`` holding factors for this mesh layout, chord steps come first.
    """
    g = np.array(u0, dtype=float)
    tol_eff = max(tol, 200 * _EPS)
    steps: list[float] = []
    damping: list[float] = []
    c = 0.0
    if cache is not None and cache.lu is not None and cache.layout == mesh.layout:
        g, done, c = _chord(mesh, g, cache, tol_eff, steps)
        damping.extend([1.0] * len(steps))
        if done:
            err = steps[-1] * c / (1.0 - c) if 0 < c < 1 else steps[-1]
            return g, NewtonReport(True, len(steps), steps, damping, c, max(err, _EPS))
    for it in range(len(steps) + 1, max_iter + 1):
        scale = max(float(np.max(np.abs(g))), _EPS)
        J = jacobian(mesh, g)
        try:
            lu = sla.lu_factor(J, check_finite=True)
        except (ValueError, np.linalg.LinAlgError):
            return g, NewtonReport(False, it, steps, damping, c, math.inf)
        if cache is not None:
            cache.layout, cache.lu = mesh.layout, lu
            cache.refactorisations += 1
        F = residual(mesh, g)
        if not np.all(np.isfinite(F)):  # the iterate overflowed: diverged, not a crash
            return g, NewtonReport(False, it, steps, damping, c, math.inf)
        dg = -sla.lu_solve(lu, F)
        norm_dg = float(np.max(np.abs(dg)))
        lam = 1.0
        rel = norm_dg / scale
        # natural monotonicity test with the same factorisation (skipped for
        # small corrections, where the full step is always accepted)
        while rel > 1e-6:
            trial = g + lam * dg
            F_trial = residual(mesh, trial)
            dbar = -sla.lu_solve(lu, F_trial) if np.all(np.isfinite(F_trial)) else F_trial
            ok = bool(np.all(np.isfinite(dbar))) and float(np.max(np.abs(dbar))) <= (1.0 - 0.25 * lam) * norm_dg
            if ok or lam < 1e-3:
                break
            lam *= 0.5
        g = g + lam * dg
        if steps:
            c = rel / steps[-1] if steps[-1] > 0 else 0.0
        steps.append(rel)
        damping.append(lam)
        if lam == 1.0 and rel <= tol_eff:
            err = rel * c / (1.0 - c) if c < 1.0 else rel
            return g, NewtonReport(True, it, steps, damping, c, max(err, _EPS))
        if lam == 1.0 and len(steps) >= 3 and c > 0.5 and rel < math.sqrt(tol_eff):
            # no longer contracting: round-off floor of this discretisation
            return g, NewtonReport(True, it, steps, damping, c, rel)
    return g, NewtonReport(False, max_iter, steps, damping, c, steps[-1] if steps else math.inf)


def resolution(mesh: Mesh, u: np.ndarray, tol: float) -> tuple[list[bool], float]:
    """Per piece, is g resolved to ``tol``?  And the error estimate, relative to max |g|.

    The rule is :func:`ngf_spectral.spectral.chebyshev.piecewise_resolution`
    applied to ``g``, with ``max |g|`` as the scale: the estimate is the
    truncation error of the interpolant.  Tolerances below the round-off
    floor (~1e-13 relative) are met only up to it.
    """
    g = mesh.split(u)[0]
    return cheb.piecewise_resolution(mesh.coefficients(g), tol, max(float(np.max(np.abs(g))), _EPS))


def check_flowing(mesh: Mesh, u: np.ndarray, tol: float) -> str | None:
    """Why ``u`` is not a physical flowing state, or None if it is one.

    Physical means: not the trivial state, and ``g > 0`` inside the layer
    (docs/design.md, section 3: sign-changing solutions exist and solvers do
    converge to them).
    """
    g = mesh.split(u)[0]
    gmax = float(np.max(np.abs(g)))
    p = mesh.problem
    local = abs(p.a) / p.b * math.sqrt(p.H + p.z_top) if p.b > 0 else 1.0
    if gmax < 1e-8 * max(local, _EPS):
        return f"converged to the trivial state g = 0 (max |g| = {gmax:.3g})"
    inner = np.ones(mesh.S, dtype=bool)
    inner[0] = p.surface.ell != 0      # a Dirichlet end is zero to round-off
    inner[-1] = p.base.ell != 0
    gmin = float(np.min(g[inner]))
    if gmin <= -max(tol, 1e3 * _EPS) * gmax or float(np.max(g)) <= 0:
        return f"solution changes sign (min g = {gmin:.3g}, max |g| = {gmax:.3g}): not the physical branch"
    return None


def initial_state(mesh: Mesh, guess: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``[g; H w]`` on ``mesh`` from a callable ``g(z)``; ``w`` by spectral differentiation."""
    g = np.asarray(guess(mesh.z), dtype=float)
    w = np.empty_like(g)
    for j, p in enumerate(mesh.pieces):
        sl = slice(mesh.offsets[j], mesh.offsets[j + 1])
        gy = cheb.diff_matrix(p.n, p.y0, p.y1) @ g[sl]
        zy = mesh.dz_dy[sl]
        w[sl] = np.divide(gy, zy, out=np.zeros_like(gy), where=zy > 0)
    return mesh.join(g, w)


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
        Starting degree per piece (default 16, or that of ``guess``).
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
            mesh = build_mesh(problem, n=16 if n is None else check.integer("n", n, 4, max_n))
    if isinstance(guess, SteadyState):
        u = guess.mesh.transfer(guess.u, mesh)
    else:
        u = initial_state(mesh, guess)
        if not np.all(np.isfinite(u)):
            raise ValueError("guess must return finite values at the nodes (it gave NaN or inf)")
    return solve_from(mesh, u, tol=tol, max_n=max_n, require_flowing=require_flowing)


def solve_from(
    mesh: Mesh,
    u: np.ndarray,
    *,
    tol: float = 1e-10,
    max_n: int = 384,
    require_flowing: bool = True,
    cache: FactorCache | None = None,
) -> SteadyState:
    """:func:`solve_steady` from nodal values ``u = [g; H w]`` on ``mesh`` (the problem is ``mesh.problem``)."""
    tol = check.tolerance("tol", tol)
    max_n = check.integer("max_n", max_n, 4, 4096)
    history: list[tuple[int, bool, float]] = []
    newton_tol = max(min(1e-2 * tol, 1e-12), 200 * _EPS)
    report = NewtonReport(False, 0)

    def fail(message: str, suggestion: str) -> ConvergenceError:
        return ConvergenceError(message, best_iterate=mesh.split(u)[0], z=mesh.z, N=mesh.N,
                                newton=report, resolution_history=history, suggestion=suggestion)

    while True:
        u, report = newton(mesh, u, tol=newton_tol, cache=cache)
        happy, tail = resolution(mesh, u, tol)
        history.append((mesh.N, all(happy), tail))
        if not report.converged:
            raise fail(f"Newton did not converge at N = {mesh.N}",
                       "start from a state on the branch (continuation), or refine the guess")
        if require_flowing:
            why = check_flowing(mesh, u, tol)
            if why is not None:
                raise fail(why, "use continuation from H_stop (ngf_spectral.continuation)")
        if all(happy):
            break
        if max(p.n for p in mesh.pieces) >= max_n:
            raise fail(f"solution not resolved to tol = {tol:g} by degree {max_n} per piece (tail {tail:.2e})",
                       "loosen tol or raise max_n")
        finer = mesh.refined(1.5, [not h for h in happy])
        u = mesh.transfer(u, finer)
        mesh = finer
    err = max(tail, report.error_estimate)
    return SteadyState(mesh.problem, mesh, u, mesh.N, tail, err, report, history)
