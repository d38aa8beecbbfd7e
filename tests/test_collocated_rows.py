"""The Jacobian's blocks from the piece operators (solvers/collocated.py, solvers/block_lu.py).

The steady Newton fills the blocks its block LU factors from the pieces' own matrices
(``PieceStructure.assemble``), not by a gather out of the dense matrix.  References: the dense
Jacobian (``CollocatedEquation.jacobian``: the template plus the coefficient rows) and
``blocks_of`` of it -- the blocks must be its entries bit for bit -- and, for ``assemble``
alone, ``blocks_of`` of the matrix assembled densely from the same random pieces; the solve of
the block factors against the scatter it replaced (bit for bit) and the dense residual.
Meshes: 1 to 8 pieces with Neumann/Dirichlet, Robin and Dirichlet/Neumann conditions, and the
a-priori meshes of the Fr curve at R = 3, 50 and 1e4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.solvers.block_lu import PieceStructure
from ngf_spectral.solvers.collocated import collocated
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
