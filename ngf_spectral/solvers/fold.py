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

:func:`trace_branch` (the continuation engine's convenience,
:mod:`ngf_spectral.solvers.continuation`, re-exported here) follows a branch by
pseudo-arclength in ``(g/g_scale, H/H_scale)`` and records every point with the
leading eigenvalue of its linearisation, so a fold shows as a turning point of
``H`` where that eigenvalue crosses zero; its turning point is where
:func:`locate_fold` starts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ngf_spectral.blas import blas_capped
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import jacobian, residual, resolution
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.solvers.continuation import (
    BranchTrace,
    LinearParameter,
    TracePoint,
    parameter_derivative,
    trace_branch,
)
from ngf_spectral.solvers.eigen import leading_eigenvalue, mesh_eigenvalues
from ngf_spectral.solvers.newton import damped_newton, dense_lu, max_abs_scale
from ngf_spectral.spectral.collocation import Mesh

#: :func:`trace_branch`, :class:`BranchTrace`, :class:`TracePoint` and :func:`leading_eigenvalue`
#: live in :mod:`ngf_spectral.solvers.continuation` and :mod:`ngf_spectral.solvers.eigen`; they
#: are re-exported here under the names they always had.
__all__ = ["FoldPoint", "BranchTrace", "TracePoint", "locate_fold", "trace_branch", "leading_eigenvalue",
           "FOLD_CHECK_REFINEMENT"]

#: :func:`locate_fold` solves on the given mesh, then again on one with the degrees times this
#: factor; the returned ``FoldPoint.mesh`` is that finer (check) mesh.
FOLD_CHECK_REFINEMENT = 1.5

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
    """``dF/dH`` by a central difference (the continuation engine's, with ``lambda = H``)."""
    return parameter_derivative(family, LinearParameter(), mesh, u, H)


def _dJv_dH(family: Family, mesh: Mesh, u: np.ndarray, v: np.ndarray, H: float) -> np.ndarray:
    h = 1e-6 * H
    Jp = jacobian(mesh.with_problem(family(H + h)), u)
    Jm = jacobian(mesh.with_problem(family(H - h)), u)
    return (Jp @ v - Jm @ v) / (2 * h)


def _dJv_du(mesh: Mesh, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``d(J(u) v)/du``: only the flux rows depend on u, through ``f_gg``."""
    eq = collocated(mesh)
    S, R = mesh.S, mesh.P.shape[0]
    gt = mesh.P @ u[:S]
    vt = mesh.P @ v[:S]
    fgg_zy = eq.term.weighted_dgg(gt, eq.points)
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


@blas_capped  # its bordered dense solves: one BLAS thread, as every solver (blas.py)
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
    fine = mesh.refined(FOLD_CHECK_REFINEMENT)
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
