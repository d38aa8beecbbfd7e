"""Folds of the flowing branch, and pseudo-arclength continuation through them.

A fold (limit point, saddle-node) of ``F(u, H) = 0`` -- the collocated steady
equation ``g_zz + f(g, s) = 0`` of :mod:`ngf_spectral.solvers.bvp` with the
thickness ``H`` as parameter -- is where the Jacobian ``J = F_u`` has a null
vector ``v`` while ``F_H`` is not in its range.  There the branch cannot be
followed in ``H``, but the point is a *regular* solution of the extended
system (Moore & Spence, SIAM J. Numer. Anal. 17, 567 (1980); Seydel,
*Practical Bifurcation and Stability Analysis*, Sec. 5.3) ::

    F(u, H) = 0,     J(u, H) v = 0,     <v, v>_W = 1,

``2 n + 1`` equations for ``(u, v, H)``.  :func:`locate_fold` solves it
directly by Newton: the blocks ``J`` are exact, ``d(J v)/du`` uses the local
term's second derivative (``LocalTerm.dgg``), and the ``H``-derivatives
(the mesh metric depends on H) are central differences -- they only shape the
Newton matrix, not the equations, so the converged fold is exact to the
residual.  The error estimate compares the fold on the mesh of degree ``n``
with the fold on degree ``1.5 n`` (Chebyshev convergence is geometric, so the
difference bounds the coarse error; the fine value is returned).

:func:`trace_branch` follows a branch by pseudo-arclength (secant predictor,
bordered Newton corrector, step control by Newton count) in ``(g/g_scale, H/H_scale)``
and records every point with the leading eigenvalue of its linearisation, so
a fold shows as a turning point of ``H`` where that eigenvalue crosses zero.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import FrozenResult, Result, relative_error
from ngf_spectral.solvers.bvp import check_flowing, jacobian, residual, resolution
from ngf_spectral.solvers.eigen import mesh_eigenvalues
from ngf_spectral.solvers.newton import damped_newton, dense_lu, max_abs_scale
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["FoldPoint", "BranchTrace", "TracePoint", "locate_fold", "trace_branch", "leading_eigenvalue"]

_EPS = float(np.finfo(float).eps)
Family = Callable[[float], FluidityProblem]


@dataclass(frozen=True, repr=False, eq=False)
class FoldPoint(Result):
    """The fold of a branch, from the extended system.

    Attributes
    ----------
    H : float
        Thickness at the fold (the value on the finer mesh).
    u, v : ndarray
        State ``[g; H w]`` and null vector on ``mesh``.
    mesh : Mesh
    N : int
        Total degree of the finer mesh.
    converged : bool
    message : str
    iterations : int
        Newton iterations on the finer mesh.
    residual_norm : float
        Max-norm of the extended residual at the answer (relative to ``max |F_rows|`` scale 1).
    error_estimate : float
        ``H_error / |H|``: the relative error bound of ``H``.
    H_coarse : float
        The fold on degree ``n`` (for the error estimate).
    H_error : float
        ``|H_n - H_1.5n| + tol H``: absolute bound on the error of ``H`` (units of ``H``).

    ``H`` is the family's parameter at the fold: a thickness for :func:`locate_fold` on
    a family in H, an angle for a family in theta.
    """

    record_report = {"N": "mesh", "converged": "N", "message": "converged", "error_estimate": "residual_norm"}

    H: float
    u: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    mesh: Mesh = field(repr=False)
    iterations: int
    residual_norm: float
    H_coarse: float
    H_error: float

    @property
    def g(self) -> np.ndarray:
        return self.mesh.split(self.u)[0]


def _weights(mesh: Mesh) -> np.ndarray:
    """Weights of <., .>_W: the g values only, as an RMS (the flux follows g)."""
    w = np.zeros(mesh.size)
    w[: mesh.S] = 1.0 / mesh.S
    return w


def _dF_dH(family: Family, mesh: Mesh, u: np.ndarray, H: float) -> np.ndarray:
    h = 1e-6 * H
    return (residual(mesh.with_problem(family(H + h)), u) - residual(mesh.with_problem(family(H - h)), u)) / (2 * h)


def _dJv_dH(family: Family, mesh: Mesh, u: np.ndarray, v: np.ndarray, H: float) -> np.ndarray:
    h = 1e-6 * H
    Jp = jacobian(mesh.with_problem(family(H + h)), u)
    Jm = jacobian(mesh.with_problem(family(H - h)), u)
    return (Jp @ v - Jm @ v) / (2 * h)


def _dJv_du(mesh: Mesh, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``d(J(u) v)/du``: only the flux rows depend on u, through ``f_gg``."""
    p = mesh.problem
    S, R = mesh.S, mesh.P.shape[0]
    gt = mesh.P @ u[:S]
    vt = mesh.P @ v[:S]
    s = np.sqrt(mesh.z_t + p.z_top)
    if p.local is not None:
        fgg_zy = mesh.zy_t * np.asarray(p.local.dgg(gt, s), dtype=float)
    else:
        fgg_zy = -2.0 * p.b * mesh.zy_rsq_t
    M = np.zeros((mesh.size, mesh.size))
    M[R : 2 * R, :S] = (mesh.flux_scale * fgg_zy * vt)[:, None] * mesh.P
    return M


def _extended_newton(family: Family, mesh: Mesh, u: np.ndarray, v: np.ndarray, H: float,
                     tol: float, max_iter: int) -> tuple[np.ndarray, np.ndarray, float, int, float, bool]:
    """The extended system (module notes) by the package's damped Newton:
    ``(u, v, H, iterations, residual_norm, converged)``.

    The stop rule measures ``u`` relative to ``max |u|`` and ``H`` relative to
    itself; the null vector ``v`` is left out of it: it is normalised, and it
    converges with ``u``, whose Jacobian it spans.
    """
    n = mesh.size
    W = _weights(mesh)
    v = v / math.sqrt(float(v @ (W * v)))

    def parts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        return x[:n], x[n : 2 * n], float(x[2 * n])

    def extended_residual(x: np.ndarray) -> np.ndarray:
        u, v, H = parts(x)
        if not H > 0:  # outside the family: the damping backs off
            return np.full(2 * n + 1, math.nan)
        m = mesh.with_problem(family(H))
        return np.concatenate([residual(m, u), jacobian(m, u) @ v, [0.5 * (float(v @ (W * v)) - 1.0)]])

    def extended_jacobian(x: np.ndarray) -> np.ndarray:
        u, v, H = parts(x)
        A = np.zeros((2 * n + 1, 2 * n + 1))
        if not H > 0:
            return A + math.nan
        m = mesh.with_problem(family(H))
        J = jacobian(m, u)
        A[:n, :n] = J
        A[:n, 2 * n] = _dF_dH(family, m, u, H)
        A[n : 2 * n, :n] = _dJv_du(m, u, v)
        A[n : 2 * n, n : 2 * n] = J
        A[n : 2 * n, 2 * n] = _dJv_dH(family, m, u, v, H)
        A[2 * n, n : 2 * n] = W * v
        return A

    def scale(x: np.ndarray) -> np.ndarray:
        u, _, H = parts(x)
        return np.concatenate([np.full(n, max_abs_scale(u)), np.full(n, math.inf), [max(abs(H), _EPS)]])

    x, report = damped_newton(extended_residual, dense_lu(extended_jacobian), np.concatenate([u, v, [H]]),
                              tol=tol, max_iter=max_iter, scale=scale)
    u, v, H = parts(x)
    res = math.inf
    if report.converged:
        m = mesh.with_problem(family(H))
        res = float(np.max(np.abs(np.concatenate([residual(m, u), jacobian(m, u) @ v]))))
    return u, v, H, report.iterations, res, report.converged


def locate_fold(family: Family, mesh: Mesh, u0: np.ndarray, H0: float, v0: np.ndarray | None = None, *,
                tol: float = 1e-12, max_iter: int = 30) -> FoldPoint:
    """The fold nearest ``(u0, H0)`` as a regular point of the extended system (module notes).

    Parameters
    ----------
    family : callable H -> FluidityProblem
    mesh : Mesh
        Mesh of ``u0`` (its layout is kept; the metric follows H).
    u0, H0 : initial state ``[g; H w]`` and thickness (e.g. the turning point of :func:`trace_branch`).
    v0 : ndarray, optional
        Initial null vector; default the eigenvector of the linearisation at
        ``u0`` with eigenvalue nearest zero.
    tol : float
        Relative Newton tolerance on ``u`` and ``H``.

    Raises
    ------
    ConvergenceError
        Newton fails on either mesh (diagnostics: last iterate).
    """
    if v0 is None:
        v0 = _null_guess(mesh.with_problem(family(H0)), u0)
    u, v, H, it, res, ok = _extended_newton(family, mesh, u0, v0, H0, tol, max_iter)
    if not ok:
        raise ConvergenceError(f"fold Newton did not converge on N = {mesh.N} (last H = {H:.6g})",
                               H=H, N=mesh.N, suggestion="start closer to the turning point of the branch")
    if float(np.max(np.abs(mesh.split(u)[0]))) < 1e-8 * float(np.max(np.abs(mesh.split(u0)[0]))):
        raise ConvergenceError(f"fold Newton slid to the branch point g = 0 at H = {H:.6g}", H=H, N=mesh.N,
                               suggestion="start on the branch nearer the fold")
    fine = mesh.refined(1.5)
    uf = mesh.transfer(u, fine)
    vf = mesh.transfer(v, fine)
    u2, v2, H2, it2, res2, ok2 = _extended_newton(family, fine, uf, vf, H, tol, max_iter)
    if not ok2:
        raise ConvergenceError(f"fold Newton did not converge on N = {fine.N}", H=H, N=fine.N,
                               suggestion="start closer to the turning point of the branch")
    happy, tail = resolution(fine.with_problem(family(H2)), u2, 1e-10)
    err = abs(H2 - H) + tol * H2
    msg = "fold located" if all(happy) else f"fold located, state under-resolved (tail {tail:.1e})"
    return FoldPoint(H2, u2, v2, fine.with_problem(family(H2)), N=fine.N, converged=True, message=msg, iterations=it2, residual_norm=res2,
                     error_estimate=relative_error(err, H2), H_coarse=H, H_error=err)


def _null_guess(mesh: Mesh, u: np.ndarray) -> np.ndarray:
    g = mesh.split(u)[0]
    vals, vecs = mesh_eigenvalues(mesh, lambda z: mesh.evaluate(g, z), 0.0)
    assert vecs is not None
    i = int(np.argmin(np.abs(vals)))
    vec = vecs[:, i].real
    gv = mesh.split(vec)[0]
    return vec / gv[np.argmax(np.abs(gv))]


def leading_eigenvalue(mesh: Mesh, u: np.ndarray) -> float:
    """Leading eigenvalue ``sigma/kappa`` of the linearisation about ``u`` on ``mesh`` (one resolution)."""
    g = mesh.split(u)[0]
    vals, _ = mesh_eigenvalues(mesh, lambda z: mesh.evaluate(g, z), 0.0, vectors=False)
    return float(vals[0].real)


@dataclass(frozen=True, eq=False)
class TracePoint(FrozenResult):
    """One point of :func:`trace_branch`: thickness, state, leading eigenvalue (times kappa: 1/t0)."""

    H: float
    u: np.ndarray = field(repr=False)
    mesh: Mesh = field(repr=False)
    sigma: float
    newton_iterations: int

    @property
    def g(self) -> np.ndarray:
        return self.mesh.split(self.u)[0]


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


def _corrector(family: Family, mesh: Mesh, u_pred: np.ndarray, H_pred: float, tu: np.ndarray, tH: float,
               Wu: np.ndarray, WH: float, tol: float, max_iter: int = 12) -> tuple[np.ndarray, float, int] | None:
    """The pseudo-arclength corrector by the package's damped Newton: ``(u, H, iterations)``, None on failure.

    Solves ``F(u, H) = 0`` bordered by ``<t, (u, H) - predictor>_W = 0``; ``u``
    is measured relative to ``max |u|`` and ``H`` relative to itself; a
    correction above 10 times the iterate it leads to gives up (the iterate is
    collapsing: the caller retries with a shorter step).
    """
    n = mesh.size

    def bordered_residual(x: np.ndarray) -> np.ndarray:
        u, H = x[:n], float(x[n])
        if not H > 0:  # outside the family: the damping backs off
            return np.full(n + 1, math.nan)
        arc = float(tu @ (Wu * (u - u_pred)) + tH * WH * (H - H_pred))
        return np.concatenate([residual(mesh.with_problem(family(H)), u), [arc]])

    def bordered_jacobian(x: np.ndarray) -> np.ndarray:
        u, H = x[:n], float(x[n])
        if not H > 0:
            return np.full((n + 1, n + 1), math.nan)
        m = mesh.with_problem(family(H))
        return np.block([[jacobian(m, u), _dF_dH(family, m, u, H)[:, None]],
                         [(tu * Wu)[None, :], np.array([[tH * WH]])]])

    def scale(x: np.ndarray) -> np.ndarray:
        return np.concatenate([np.full(n, max_abs_scale(x[:n])), [max(abs(float(x[n])), _EPS)]])

    x, report = damped_newton(bordered_residual, dense_lu(bordered_jacobian), np.concatenate([u_pred, [H_pred]]),
                              tol=tol, max_iter=max_iter, scale=scale, give_up_above=10.0)
    if not report.converged:
        return None
    return x[:n], float(x[n]), report.iterations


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
    """Pseudo-arclength continuation of ``F(u, H) = 0`` from the solution ``(u0, H0)``.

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

    def point(u: np.ndarray, H: float, it: int) -> TracePoint:
        m = mesh.with_problem(family(H))
        return TracePoint(H, u, m, m.problem.kappa * leading_eigenvalue(m, u), it)

    pts = [point(u0, H0, 0)]
    # initial tangent: J du/dH = -F_H, oriented by direction
    m0 = mesh.with_problem(family(H0))
    du = -sla.solve(jacobian(m0, u0), _dF_dH(family, m0, u0, H0))
    nrm = math.sqrt(float(du @ (Wu * du)) + WH)
    tu, tH = direction * du / nrm, direction * 1.0 / nrm
    u, H = u0, H0
    turning: list[int] = []
    reason, happy_all, worst_tail = "max_steps", True, 0.0
    for _ in range(max_steps):
        out = _corrector(family, mesh, u + ds * tu, H + ds * tH, tu, tH, Wu, WH, tol)
        if out is None:
            ds *= 0.5
            if ds < ds_min:
                reason = f"step fell below ds_min = {ds_min:g} at H = {H:.6g}"
                break
            continue
        u_new, H_new, it = out
        left = check_flowing(mesh.with_problem(family(H_new)), u_new, 1e-9)
        if left is not None:
            if not turning and ds > 64 * ds_min:
                # before any turn, a step that leaves the branch has jumped over a fold onto
                # another branch: retry shorter
                ds *= 0.25
                continue
            # e.g. the lower branch reached g = 0 (at H_start) and crossed it
            reason = f"left the flowing branch at H = {H_new:.6g}: {left}"
            break
        # secant tangent for the next predictor
        du, dH = u_new - u, H_new - H
        nrm = math.sqrt(float(du @ (Wu * du)) + WH * dH * dH)
        if (dH > 0) != (tH > 0) and len(pts) >= 1:
            turning.append(len(pts) - 1)
        tu, tH = du / nrm, dH / nrm
        u, H = u_new, H_new
        pts.append(point(u, H, it))
        happy, tail = resolution(pts[-1].mesh, u, 1e-9)
        happy_all = happy_all and all(happy)
        worst_tail = max(worst_tail, tail)
        why = stop(H, mesh.split(u)[0])
        if why is not None:
            reason = why
            break
        ds = min(ds_max, ds * (1.5 if it <= 3 else 1.0 if it <= 5 else 0.6))
    msg = reason if happy_all else f"{reason}; some points under-resolved at N = {mesh.N}"
    return BranchTrace(pts, turning, reason, N=mesh.N, converged=reason != "max_steps" and not reason.startswith("step fell"),
                       message=msg, error_estimate=max(worst_tail, tol))
