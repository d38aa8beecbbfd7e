"""The collocated rows without the dense template (solvers/collocated.py) against the template.

The steady Newton and the chord steps take the linear rows of the residual from one product
with the stacked piece operators ``[P; PD]`` and the small constraint matrix
(``CollocatedEquation.linear_rows``), and the Jacobian's blocks from the operators piece by
piece (``PieceStructure.assemble``); neither builds the dense system template.  Reference: the
dense template itself (``system_template``: ``[PD, -z_y/H P; 0, PD; constraints]`` assembled
entry by entry) multiplied in one product -- the same rows summed in another order.  Two such
dot products of length ``m`` each carry at most ``m eps |T| |u|`` of round-off (Higham,
*Accuracy and Stability of Numerical Algorithms*, 2nd ed., Eq. 3.5), so they must agree to
``2 m eps (|T| |u|)`` row by row; the blocks must be the template's entries bit for bit, and
``assemble`` must give ``blocks_of`` of the matrix assembled densely from the same pieces.
Meshes: 1 to 8 pieces with Neumann/Dirichlet, Robin and Dirichlet/Neumann conditions, and the
a-priori meshes of the Fr curve at R = 3, 50 and 1e4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.solvers.block_lu import PieceStructure
from ngf_spectral.solvers.collocated import collocated, system_template
from ngf_spectral.spectral.collocation import Mesh, apriori_mesh

EPS = float(np.finfo(float).eps)


def _meshes() -> list[Mesh]:
    out = []
    for surface, base in [(NEUMANN, DIRICHLET), (RobinBC(0.3), RobinBC(2.0)), (DIRICHLET, NEUMANN)]:
        problem = FluidityProblem(a=1.2, b=0.9, H=30.0, z_top=0.5, surface=surface, base=base)
        for pieces in (1, 2, 4, 8):
            bp = np.linspace(0.0, 1.0, pieces + 1) ** 2
            out.append(Mesh(problem, bp, [14 + j % 3 for j in range(pieces)]))
    for R in (3.0, 50.0, 1e4):  # Eq. 18 scaled (beta = 0.136), as froude_curve poses it
        a = 0.25 * math.pi**2 * R * R
        out.append(apriori_mesh(FluidityProblem(a=a, b=a * 2.0 / (5.0 * 0.136), H=1.0, z_top=0.0), tol=1e-10))
    return out


MESHES = _meshes()


def _state(mesh: Mesh, phase: float = 0.0) -> np.ndarray:
    # smooth, not a solution: g = 0.3 cos(pi z/2H + phase) and its derivative as w
    H = mesh.problem.H
    arg = 0.5 * math.pi * mesh.z / H + phase
    return mesh.join(0.3 * np.cos(arg), -0.3 * 0.5 * math.pi / H * np.sin(arg))


def _assert_round_off(F: np.ndarray, T: np.ndarray, U: np.ndarray) -> None:
    ref = T @ U
    bound = 2.0 * T.shape[1] * EPS * (np.abs(T) @ np.abs(U))
    assert np.all(np.abs(F - ref) <= bound + 1e-300)


@pytest.mark.parametrize("mesh", MESHES, ids=lambda m: f"{len(m.pieces)}p-{m.size}")
def test_linear_rows_are_the_template_product(mesh: Mesh) -> None:
    eq = collocated(mesh)
    T = np.array(system_template(mesh))
    u = _state(mesh)
    F, gt = eq.linear_rows(u)
    assert F.shape == (mesh.size,)
    _assert_round_off(F, T, u)
    _assert_round_off(gt, np.array(mesh.P), u[: mesh.S])
    U = np.column_stack([_state(mesh, ph) for ph in (0.0, 0.1, 0.7)])  # the chord steps' matrix form
    G, GT = eq.linear_rows(U)
    assert G.shape == U.shape
    _assert_round_off(G, T, U)
    _assert_round_off(GT, np.array(mesh.P), U[: mesh.S])
    # and the residual adds the local term on the flux rows, as the template's product would
    R = mesh.P.shape[0]
    local = eq.term.weighted_value(mesh.P @ u[: mesh.S], eq.points, eq.flux_scale)
    res = eq.residual(u)
    ref = T @ u
    ref[R : 2 * R] += local
    scale = np.abs(T) @ np.abs(u)
    scale[R : 2 * R] += np.abs(local)
    assert np.all(np.abs(res - ref) <= 4.0 * mesh.size * EPS * scale + 1e-300)


@pytest.mark.parametrize("mesh", [m for m in MESHES if len(m.pieces) > 1], ids=lambda m: f"{len(m.pieces)}p-{m.size}")
def test_blocks_are_the_template_entries(mesh: Mesh) -> None:
    """The Jacobian's blocks, filled from the operators, are the dense Jacobian's entries (the
    template's plus the coefficient rows) bit for bit; the carried row's entries are the
    factorisation's own."""
    eq = collocated(mesh)
    st = eq.structure
    real = ~st.carried
    for phase in (0.0, 0.4):
        u = _state(mesh, phase)
        assert np.array_equal(eq.jacobian_blocks(u)[real], st.blocks_of(eq.jacobian(u))[real])


@pytest.mark.parametrize("ns", [[4], [5, 9], [12, 4, 7], [6, 6, 6, 6, 6, 6, 6, 6]])
def test_assemble_is_blocks_of_the_assembled_matrix(ns: list[int]) -> None:
    """``PieceStructure.assemble`` from random quadrants and constraint rows gives ``blocks_of``
    of the dense matrix put together from the same pieces, every entry bit for bit (the carried
    row's placeholder included), also with the second equation's first-field quadrants written
    through ``coefficient_entries`` instead."""
    offsets = np.concatenate([[0], np.cumsum([n + 1 for n in ns])])
    row_offsets = np.concatenate([[0], np.cumsum(ns)])
    st = PieceStructure(offsets, row_offsets)
    rng = np.random.default_rng(len(ns))
    N, S = st.N, st.S
    J = np.zeros((st.size, st.size))
    pieces = []
    for j, n in enumerate(ns):
        quads = [rng.standard_normal((n, n + 1)) for _ in range(4)]
        for e in range(2):
            for f in range(2):
                J[e * N + row_offsets[j] : e * N + row_offsets[j + 1], f * S + offsets[j] : f * S + offsets[j + 1]] = quads[2 * e + f]
        pieces.append(tuple(quads))
    constraints = np.zeros((2 * len(ns), st.size))
    for i in range(constraints.shape[0]):  # two entries per row where the real constraints have them
        if i == 0:
            cols = [0, S]
        elif i == constraints.shape[0] - 1:
            cols = [S - 1, 2 * S - 1]
        else:
            k = (i - 1) // 2
            shift = S * ((i - 1) % 2)
            cols = [shift + offsets[k + 1] - 1, shift + offsets[k + 1]]
        constraints[i, cols] = rng.standard_normal(2)
    J[2 * N :] = constraints
    assert not np.any(J[~st.pattern])  # (the random matrix has the structure's pattern)
    assert np.array_equal(st.assemble(pieces, constraints), st.blocks_of(J))
    # the second equation's first-field quadrants left out (None) and written through the
    # coefficient entries, as jacobian_blocks writes its coefficient rows
    blocks = st.assemble([(q[0], q[1], None, q[3]) for q in pieces], constraints)
    at, row, col = st.coefficient_entries
    blocks[at] = J[N + row, col]
    assert np.array_equal(blocks, st.blocks_of(J))


def test_solve_by_gather_is_the_scatter() -> None:
    """The block factors' solve puts the permuted solution back by one gather through the
    inverse column permutation: the numbers of the scatter through ``cols``, bit for bit, for
    one right-hand side and several (and the dense solve's to its forward error)."""
    from ngf_spectral.solvers.block_lu import LUFactors

    mesh = MESHES[-2]  # the Fr curve's mesh at R = 50 (4 pieces, factored block by block)
    eq = collocated(mesh)
    assert eq.structure.pieces > 1
    u = _state(mesh)
    f = eq.factor_jacobian(u)
    assert f is not None and f.cols_inverse is not None
    scatter = LUFactors(f.lu, f.piv, f.rows, f.cols)
    rng = np.random.default_rng(3)
    for b in (rng.standard_normal(mesh.size), rng.standard_normal((mesh.size, 5))):
        x = f(b)
        assert np.array_equal(x, scatter(b))
        J = eq.jacobian(u)
        assert np.max(np.abs(J @ x - b)) <= 1e3 * mesh.size * EPS * np.max(np.abs(J)) * np.max(np.abs(x))
