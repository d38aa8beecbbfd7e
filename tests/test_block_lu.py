"""The block LU of the collocated Jacobian (solvers/block_lu.py) against dense LU.

References: the matrix itself (the factors must reproduce the permuted matrix, ``P A' = L U``,
to a backward error of a few hundred ulps of ``|L||U|``), and NumPy's dense solve (the
solutions must agree to ``FORWARD * size * eps * cond(J)``: two backward-stable solvers differ
by at most their two forward errors).  Matrices: random almost-block-diagonal ones with the
mesh's structure (1 to 8 pieces, random degrees), and real Jacobians (regular states,
Robin/Dirichlet/Neumann conditions, and a Jacobian shifted onto its discrete fold, where the
linearisation has an eigenvalue ~1e-12 times its scale).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.analysis.froude import froude_curve
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.solvers import block_lu
from ngf_spectral.solvers.block_lu import PieceStructure, factor_blocks, factor_dense, use_blocks
from ngf_spectral.solvers.bvp import newton
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.spectral.collocation import Mesh

EPS = float(np.finfo(float).eps)
#: forward-error constant: |x_blocks - x_dense| <= FORWARD * size * eps * cond(J) |x|
FORWARD = 1.0
#: backward-error constant of the factors: |P A' - L U| <= BACKWARD * eps * (|L| |U|), elementwise max
BACKWARD = 16.0


def _structure(ns: list[int]) -> PieceStructure:
    offsets = np.concatenate([[0], np.cumsum([n + 1 for n in ns])])
    row_offsets = np.concatenate([[0], np.cumsum(ns)])
    return PieceStructure(offsets, row_offsets)


def _random_abd(ns: list[int], rng: np.random.Generator) -> np.ndarray:
    st = _structure(ns)
    return np.where(st.pattern, rng.standard_normal((st.size, st.size)), 0.0)


def _check_factors(J: np.ndarray, st: PieceStructure) -> None:
    """The block factors reproduce the permuted J (getrf's convention) and solve like a dense solve."""
    f = factor_blocks(st, st.blocks_of(J))
    assert f is not None
    n = J.shape[0]
    L = np.tril(f.lu, -1) + np.eye(n)
    U = np.triu(f.lu)
    A = J[st.rows][:, st.cols]
    for k, pk in enumerate(f.piv):  # getrf's interchanges, in turn
        A[[k, pk]] = A[[pk, k]]
    scale = np.abs(L) @ np.abs(U)
    assert np.max(np.abs(A - L @ U) / np.maximum(scale, np.max(scale) * EPS)) <= BACKWARD * EPS
    b = np.random.default_rng(1).standard_normal((n, 3))
    x_ref = np.linalg.solve(J, b)
    cond = np.linalg.cond(J, np.inf)
    for rhs in (b, b[:, 0]):  # several right-hand sides and one
        x = f(rhs)
        ref = x_ref if rhs.ndim == 2 else x_ref[:, 0]
        assert x.shape == rhs.shape
        assert np.max(np.abs(x - ref)) <= FORWARD * n * EPS * cond * np.max(np.abs(ref))


@pytest.mark.parametrize("pieces", [1, 2, 3, 5, 8])
def test_random_almost_block_diagonal(pieces: int) -> None:
    rng = np.random.default_rng(pieces)
    for _ in range(3):
        ns = [int(v) for v in rng.integers(4, 16, size=pieces)]
        _check_factors(_random_abd(ns, rng), _structure(ns))


def _mesh(problem: FluidityProblem, pieces: int, n: int = 14) -> Mesh:
    bp = np.linspace(0.0, 1.0, pieces + 1) ** 2  # finer near the surface, as the a-priori mesh
    return Mesh(problem, bp, [n + j % 3 for j in range(pieces)])


def _state(mesh: Mesh) -> np.ndarray:
    # a smooth flowing-like profile: g = g0 cos(pi z / 2H) (not a solution; any u gives a Jacobian)
    H = mesh.problem.H
    g = 0.3 * np.cos(0.5 * math.pi * mesh.z / H)
    w = -0.3 * 0.5 * math.pi / H * np.sin(0.5 * math.pi * mesh.z / H)
    return mesh.join(g, w)


@pytest.mark.parametrize("surface,base", [(NEUMANN, DIRICHLET), (RobinBC(0.3), RobinBC(2.0)), (DIRICHLET, NEUMANN)])
@pytest.mark.parametrize("pieces", [1, 2, 4, 8])
def test_real_jacobians(surface: RobinBC, base: RobinBC, pieces: int) -> None:
    problem = FluidityProblem(a=1.2, b=0.9, H=30.0, z_top=0.5, surface=surface, base=base)
    mesh = _mesh(problem, pieces)
    eq = collocated(mesh)
    u = _state(mesh)
    J = eq.jacobian(u)
    # every nonzero of the Jacobian is inside the blocks, and the blocks built without J are J's
    assert not np.any(J[~eq.structure.pattern])
    blocks = eq.jacobian_blocks(u)
    ref = eq.structure.blocks_of(J)
    real = ~eq.structure.carried
    assert np.array_equal(blocks[real], ref[real])
    _check_factors(J, eq.structure)


@pytest.mark.parametrize("pieces", [2, 6])
def test_jacobian_on_its_discrete_fold(pieces: int) -> None:
    """J - lambda0 M with lambda0 the eigenvalue of the linearisation nearest 0: the Jacobian of the
    problem whose branch folds right there (an eigenvalue ~1e-12 of its scale).  Both solvers lose
    the same digits (cond ~1e13-1e16); they must agree to that, and the block one reports no
    singularity where dense getrf reports none."""
    import scipy.linalg as sla

    problem = FluidityProblem(a=1.2, b=0.9, H=30.0, z_top=0.5)
    mesh = _mesh(problem, pieces)
    eq = collocated(mesh)
    u = _state(mesh)
    gt = eq.P @ u[: eq.S]
    coef = eq.term.weighted_dg(gt, eq.points)
    vals = sla.eigvals(eq.system_matrix(coef), eq.mass_matrix)
    lam0 = float(vals[np.argmin(np.abs(vals))].real)
    J = eq.system_matrix(coef - lam0 * eq.zy_t)  # M = H z_y P on the coefficient rows
    assert np.linalg.cond(J, np.inf) > 1e11
    assert factor_dense(J.copy()) is not None
    _check_factors(J, eq.structure)


def test_singular_and_not_finite_give_none() -> None:
    rng = np.random.default_rng(7)
    ns = [6, 9, 5]
    st = _structure(ns)
    J = _random_abd(ns, rng)
    for col in (0, 9, st.size - 1):  # a zero column in the first, a middle and the last block
        Z = J.copy()
        Z[:, col] = 0.0
        assert factor_dense(Z.copy()) is None
        assert factor_blocks(st, st.blocks_of(Z)) is None
    for bad in (np.nan, np.inf):
        Z = J.copy()
        Z[st.pattern.nonzero()[0][5], st.pattern.nonzero()[1][5]] = bad
        assert factor_blocks(st, st.blocks_of(Z)) is None
    # through the Newton's hook, on a block mesh and on a dense one: an iterate off the finite numbers
    problem = FluidityProblem(a=1.2, b=0.9, H=30.0, z_top=0.5)
    for mesh in (_mesh(problem, 4), _mesh(problem, 1)):
        eq = collocated(mesh)
        u = _state(mesh)
        u[3] = np.nan
        assert eq.factor_jacobian(u) is None
        assert eq.factor_jacobian(_state(mesh)) is not None


def test_crossover_and_newton_unchanged(monkeypatch: pytest.MonkeyPatch) -> None:
    """One piece, or fewer than BLOCK_MIN_SIZE unknowns: dense.  Newton with blocks converges
    to the dense Newton's state within its tolerance (iterates differ in the last bits)."""
    problem = FluidityProblem(a=1.2, b=0.9, H=30.0, z_top=0.5)
    assert not use_blocks(collocated(_mesh(problem, 1, 60)).structure)
    assert not use_blocks(collocated(_mesh(problem, 2, 8)).structure)  # 2 x 2 x 10 nodes = 40 unknowns
    st = froude_curve([1e3], tol=1e-10, profiles=True).states[0]  # Eq. 18 at R = 1000: 6 pieces, 312 unknowns
    mesh = st.mesh
    assert use_blocks(collocated(mesh).structure)
    g, w = mesh.split(st.u)
    u0 = mesh.join(g * (1.0 + 0.05 * mesh.z / mesh.problem.H), w)  # 5% off the solution: a few full steps
    u_blocks, rep_blocks = newton(mesh, u0, tol=1e-13)
    monkeypatch.setattr(block_lu, "BLOCK_MIN_SIZE", 10**9)
    assert not use_blocks(collocated(mesh).structure)
    u_dense, rep_dense = newton(mesh, u0, tol=1e-13)
    assert rep_blocks.converged and rep_dense.converged and rep_blocks.iterations >= 3
    # the two states agree within the sum of the two Newtons' own error estimates, plus the
    # round-off of evaluating the residual (a few ulps: with chord steps that contract by ~4e-4
    # both estimates are at their one-ulp floor, and the iterates of two factorisations still
    # differ in the last bits -- measured 4 ulps)
    diff = np.max(np.abs(u_blocks - u_dense)) / np.max(np.abs(u_dense))
    assert diff <= rep_blocks.error_estimate + rep_dense.error_estimate + 32 * np.finfo(float).eps
    assert rep_blocks.error_estimate <= 1e-11


def test_near_hstop_jacobian_and_newton(monkeypatch: pytest.MonkeyPatch) -> None:
    """Eq. 18 at R = 1.0001: the flowing branch 1e-4 from its bifurcation at H_stop, where the
    Jacobian's smallest eigenvalue is ~2(R - 1) of its scale (cond ~4e7 on this mesh).  On a
    3-piece mesh (blocks): the factors pass the checks, and Newton converges to the dense
    Newton's state within their error estimates."""
    st = froude_curve([1.0001], tol=1e-10, profiles=True).states[0]
    mesh = Mesh(st.mesh.problem, [0.0, 0.3, 0.6, 1.0], [14, 14, 14], st.mesh.coordinate)
    eq = collocated(mesh)
    assert use_blocks(eq.structure)
    u = st.mesh.transfer(st.u, mesh)
    J = eq.jacobian(u)
    assert np.linalg.cond(J, np.inf) > 1e7
    _check_factors(J, eq.structure)
    g, w = mesh.split(u)
    u0 = mesh.join(g * (1.0 + 0.05 * mesh.z / mesh.problem.H), w)  # 5% off: a few full steps
    u_blocks, rep_blocks = newton(mesh, u0, tol=1e-13)
    monkeypatch.setattr(block_lu, "BLOCK_MIN_SIZE", 10**9)
    u_dense, rep_dense = newton(mesh, u0, tol=1e-13)
    assert rep_blocks.converged and rep_dense.converged and rep_blocks.iterations >= 3
    # the two states agree within the sum of the two Newtons' own error estimates, plus the
    # round-off of evaluating the residual (a few ulps: with chord steps that contract by ~4e-4
    # both estimates are at their one-ulp floor, and the iterates of two factorisations still
    # differ in the last bits -- measured 4 ulps)
    diff = np.max(np.abs(u_blocks - u_dense)) / np.max(np.abs(u_dense))
    assert diff <= rep_blocks.error_estimate + rep_dense.error_estimate + 32 * np.finfo(float).eps
    assert rep_blocks.error_estimate <= 1e-11
