"""LU factors of the piecewise collocation Jacobian, piece by piece.

The structure
    The collocated fluidity equation (:mod:`ngf_spectral.solvers.collocated`)
    has ``2 S`` unknowns ``[g; H w]`` at the Lobatto nodes of ``p`` pieces
    (``s_j = n_j + 1`` nodes each, ``S = sum s_j``) and ``2 S`` rows: the
    ``g``-equation rows of every piece (``n_j`` first-kind points each), the
    ``w``-equation rows, then ``2 p`` constraints: the surface condition,
    continuity of ``g`` and of ``w`` at each of the ``p - 1`` interfaces,
    the base condition.  The ``2 n_j`` equation rows of piece ``j`` involve
    only its ``2 s_j`` unknowns; a continuity row involves the last node of
    one piece and the first of the next; a boundary row one end node.  With
    the unknowns ordered piece by piece, ``[g_j; w_j]``, and the rows
    ``surface, piece 0, interface 0|1, piece 1, ..., piece p-1, base``, the
    matrix is *almost block diagonal* (de Boor & Weiss 1980, SOLVEBLOK; the
    structure of every collocation code for boundary-value problems): block
    ``j`` is the ``2 s_j + 1`` rows from the last row of the block before to
    the interface rows after, over the ``2 s_j`` columns of piece ``j`` plus
    the two first-node columns of piece ``j + 1``; consecutive blocks overlap
    in one row.

The algorithm
    Gaussian elimination with partial pivoting on that column-permuted
    matrix, block by block: LAPACK ``getrf`` of the ``(2 s_j + 1) x
    (2 s_j + 2)`` block eliminates the ``2 s_j`` columns of piece ``j``
    (pivoting among all rows that have an entry in them: every row of the
    block, and no other) and leaves one row, nonzero only in the two
    first-node columns of piece ``j + 1``, which becomes the first row of the
    next block; the last block is square.  The candidates for every pivot
    are those partial pivoting has on the whole permuted matrix (the rows
    outside a block are zero in its columns), so this *is* dense ``getrf``
    of the permuted matrix with the zeros skipped, and as stable (the
    pivots can differ only where two candidates tie to round-off); an
    exactly zero pivot (the only singularity ``getrf`` reports) gives None
    as it does.
    The factors are written in ``getrf``'s own format (interchanges of a
    later block applied to the multipliers of the row it carries), so a
    solve is one ``getrs`` of the permuted right-hand side: the same O(n^2)
    kernel as the dense solve.

Cost
    Factorisation ``sum_j (2/3)(2 s_j)^3`` flops instead of
    ``(2/3)(2 S)^3``: at ``p`` equal pieces ``p^2`` times fewer, e.g. 8
    pieces of 404 unknowns (``froude_curve([1e4])``) 0.8 M flops instead
    of 44 M.  At these sizes the time is one ``getrf`` call per piece
    (~15 us for a 47 x 48 block) plus ~10 us per block of copies and
    bookkeeping: 0.16-0.3 ms at 404 unknowns against 1.4-4 ms for dense
    ``getrf`` (one BLAS thread; the range is the machine's load), so the
    factorisation grows with the number of pieces, i.e. like the mesh,
    O(log R).  The blocks are filled from the piece operators directly
    (:meth:`PieceStructure.assemble`,
    :meth:`~ngf_spectral.solvers.collocated.CollocatedEquation.jacobian_blocks`),
    without the dense Jacobian or the dense system template.  The solve is
    unchanged: ``getrs`` on the
    dense factors, O((2S)^2), ~30 us at 404 unknowns, plus the two
    permutations (~5 us); a solve block by block would save flops but pay
    the per-block call overhead again at every chord step.

Crossover
    :func:`use_blocks`: blocks for two or more pieces and at least
    :data:`BLOCK_MIN_SIZE` = 80 unknowns, dense ``getrf`` otherwise (a
    single piece is one dense block anyway; below ~80 unknowns the
    blocks' fixed cost per block exceeds the flops saved).  Measured with
    one BLAS thread (the solvers' policy, :mod:`ngf_spectral.blas`) on
    meshes of 2-8 equal pieces, Jacobian build and factorisation together:
    60 unknowns in 2 pieces 29 us dense, 33 us blocks; 84 in 2: 49 against
    42; 112 in 8: 80 against 74; 336 in 8: 1.9 ms against 0.17 ms; and on
    the a-priori meshes of ``froude_curve([R])``: R = 10 (116 unknowns, 2
    pieces) 99 against 76 us, R = 1e4 (404, 8) 4.0 ms against 0.32 ms
    (benchmarks/README.md, "Block LU").
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ngf_spectral.solvers.newton import lu_factor, lu_solve

__all__ = ["PieceStructure", "structure_of", "LUFactors", "BLOCK_MIN_SIZE", "use_blocks", "factor_dense", "factor_blocks"]

_GETRF = sla.lapack.get_lapack_funcs("getrf", (np.zeros((2, 2)),))

#: Smallest system (unknowns) factored block by block when it has two or more pieces
#: (module notes, Crossover: dense getrf is faster below ~80 unknowns, 2 pieces of degree 14
#: 29 us against 33, 3 of degree 10 33 against 39; the blocks from ~85).
BLOCK_MIN_SIZE = 80


@dataclass(frozen=True, eq=False)
class LUFactors:
    """``getrf`` factors ``(lu, piv)`` of ``J[rows][:, cols]``; a :data:`~ngf_spectral.solvers.newton.Solve`.

    ``rows``/``cols`` are None for the dense factors of ``J`` itself.
    Calling it solves ``J x = b`` (``b`` a vector or a matrix of columns).
    """

    lu: np.ndarray
    piv: np.ndarray
    rows: np.ndarray | None = None
    cols: np.ndarray | None = None
    #: the new column of every old one (the inverse of ``cols``): the solution is one gather
    #: of the permuted one (the same numbers as scattering it through ``cols``, one array
    #: operation fewer at every one of a sweep's ~800 solves)
    cols_inverse: np.ndarray | None = None

    @property
    def size(self) -> int:
        return int(self.lu.shape[0])

    def __call__(self, b: np.ndarray) -> np.ndarray:
        if self.rows is None or self.cols is None:
            return lu_solve((self.lu, self.piv), b)
        xp = lu_solve((self.lu, self.piv), b[self.rows])
        if self.cols_inverse is not None:
            return xp[self.cols_inverse]
        x = np.empty_like(xp)
        x[self.cols] = xp
        return x


def factor_dense(J: np.ndarray) -> LUFactors | None:
    """Dense ``getrf`` factors of ``J`` (:func:`~ngf_spectral.solvers.newton.lu_factor`; ``J``
    is overwritten), or None if ``J`` is not finite or exactly singular."""
    lu = lu_factor(J)
    return None if lu is None else LUFactors(*lu)


class PieceStructure:
    """Where the blocks of the collocated Jacobian are (module notes).

    Parameters
    ----------
    offsets : array of int
        Start of every piece's nodes, and ``S`` last (``PiecewiseChebyshev.offsets``).
    row_offsets : array of int
        Start of every piece's collocation rows, and their total ``N`` last.
    """

    def __init__(self, offsets: np.ndarray, row_offsets: np.ndarray) -> None:
        offsets = np.asarray(offsets, dtype=int)
        row_offsets = np.asarray(row_offsets, dtype=int)
        nodes = np.diff(offsets)
        rows_per_piece = np.diff(row_offsets)
        if np.any(rows_per_piece != nodes - 1):
            raise ValueError("each piece needs one collocation row fewer than it has nodes")
        p, S, N = nodes.size, int(offsets[-1]), int(row_offsets[-1])
        self.pieces: int = int(p)
        self.size: int = 2 * S
        #: nodes per unknown field (S) and collocation rows per equation (N)
        self.S, self.N = S, N
        #: old column of every new column; old row of every new row (built as lists of ints:
        #: a sweep's first pass makes ~15 of these, and a dozen small arrays per piece cost more
        #: than the numbers, issue 23)
        starts, row_starts = offsets.tolist(), row_offsets.tolist()
        cols: list[int] = []
        rows: list[int] = [2 * N]
        for j in range(p):
            o0, o1, r0, r1 = starts[j], starts[j + 1], row_starts[j], row_starts[j + 1]
            cols += [*range(o0, o1), *range(S + o0, S + o1)]
            rows += [*range(r0, r1), *range(N + r0, N + r1)]
            rows += [2 * N + 1 + 2 * j, 2 * N + 2 + 2 * j] if j < p - 1 else [2 * N + 2 * p - 1]
        self.cols: np.ndarray = np.array(cols)
        self.rows: np.ndarray = np.array(rows)
        #: new column of every old column (``cols_inverse[cols] = arange``)
        self.cols_inverse: np.ndarray = np.empty_like(self.cols)
        self.cols_inverse[self.cols] = np.arange(self.cols.size)
        #: first new column of every block, its width 2 s_j, and the column of w_j[0] inside it
        self.start: list[int] = [int(2 * o) for o in offsets[:-1]]
        self.width: list[int] = [int(2 * s) for s in nodes]
        self.w_first: list[int] = [int(s) for s in nodes]
        #: collocation rows (n_j) and first node and row of every piece
        self._piece_rows = [int(n) for n in rows_per_piece]
        self._offsets, self._row_offsets = offsets, row_offsets
        # every block's old rows and old columns (its carried row, row 0 of blocks j >= 1, reads
        # the surface row as a placeholder: the factorisation fills it in), and where the block
        # sits in the concatenated blocks, each Fortran-ordered for getrf
        self._block_old: list[tuple[np.ndarray, np.ndarray]] = []
        self.block_slices: list[tuple[int, int, int, int]] = []
        at = 0
        for j in range(p):
            c0, m = self.start[j], self.width[j]
            block_rows = rows[c0 : c0 + m + (1 if j < p - 1 else 0)]
            block_cols = cols[c0 : c0 + m]
            if j < p - 1:
                c1 = self.start[j + 1]
                block_cols += [cols[c1], cols[c1 + self.w_first[j + 1]]]
            if j > 0:
                block_rows[0] = rows[0]  # placeholder, overwritten by the carried row
            nr, nc = len(block_rows), len(block_cols)
            self._block_old.append((np.array(block_rows), np.array(block_cols)))
            self.block_slices.append((at, at + nr * nc, nr, nc))
            at += nr * nc
        #: the number of entries of all blocks together (the length of :meth:`blocks_of`)
        self.entries: int = at
        for a in (self.cols, self.rows, self.cols_inverse):
            a.setflags(write=False)  # shared by every mesh of these degrees (structure_of)

    @functools.cached_property
    def gather(self) -> np.ndarray:
        """The flat (old-order, C-contiguous) index into the Jacobian of every entry of
        :meth:`blocks_of` (read-only; made on demand: the steady Newton assembles its blocks
        from the pieces, :meth:`assemble`, and never gathers them)."""
        out = np.concatenate([(old_r[None, :] * self.size + old_c[:, None]).ravel()  # column-major block
                              for old_r, old_c in self._block_old])
        out.setflags(write=False)
        return out

    @functools.cached_property
    def carried(self) -> np.ndarray:
        """The entries of :meth:`blocks_of` that are the carried row (filled in by the
        factorisation), not J's (read-only)."""
        out = np.zeros(self.entries, dtype=bool)
        for a, b, nr, _ in self.block_slices[1:]:
            out[a:b:nr] = True  # row 0 of the column-major block
        out.setflags(write=False)
        return out

    @property
    def pattern(self) -> np.ndarray:
        """Where the Jacobian (old order) may have nonzeros: inside the blocks (boolean matrix)."""
        mask = np.zeros((self.size, self.size), dtype=bool)
        mask.ravel()[self.gather[~self.carried]] = True
        return mask

    def blocks_of(self, J: np.ndarray) -> np.ndarray:
        """All blocks of ``J`` (old order), concatenated column-major (input of :func:`factor_blocks`)."""
        return np.take(J, self.gather)

    def assemble(self, pieces: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]],
                 constraints: np.ndarray) -> np.ndarray:
        """:meth:`blocks_of` of the matrix given by its pieces, without the matrix.

        ``pieces[j]`` holds the four ``n_j x s_j`` quadrants ``(A00, A01, A10, A11)`` of piece
        ``j``'s rows: equation ``e``'s rows (old rows ``row_offsets[j] + e N + i``) over field
        ``f``'s nodes (old columns ``offsets[j] + f S + k``) -- every other entry of those rows is
        zero; ``A10`` may be None (zero).  ``constraints`` is the ``2 p x 2 S`` matrix of the
        constraint rows (old rows from ``2 N``).  The same numbers as ``blocks_of`` of the
        assembled matrix, bit for bit, the carried row's placeholder included (issue 23: the
        blocks of a layout from its piece operators, instead of a gather out of a dense
        system template that a first sweep had to build and page in for every layout).
        """
        out = np.zeros(self.entries)
        for j, ((a, b, nr, nc), (old_r, old_c)) in enumerate(zip(self.block_slices, self._block_old, strict=True)):
            n, s = self._piece_rows[j], self.w_first[j]
            block = out[a:b].reshape(nc, nr).T  # the Fortran-ordered block (a view)
            a00, a01, a10, a11 = pieces[j]
            block[1 : 1 + n, :s] = a00
            block[1 : 1 + n, s : 2 * s] = a01
            if a10 is not None:
                block[1 + n : 1 + 2 * n, :s] = a10
            block[1 + n : 1 + 2 * n, s : 2 * s] = a11
            # its constraint rows: row 0 (the surface's, or the carried placeholder) and the
            # interface (or base) rows after the equations
            for i in (0, *range(1 + 2 * n, nr)):
                block[i] = constraints[old_r[i] - 2 * self.N, old_c]
        return out

    @functools.cached_property
    def coefficient_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(at, row, col)``: the entries ``at`` of :meth:`blocks_of` that lie in the second
        equation's rows (``N <= old row < 2 N``) and the first field's columns of their own
        piece (``old column < S``), and their old row minus ``N`` and old column: where a
        coefficient times the resampling goes (:meth:`~ngf_spectral.solvers.collocated.CollocatedEquation.jacobian_blocks`).
        Read-only; they depend on the degrees alone, so the layouts of one set of degrees
        share them (issue 23)."""
        ats, rows, cols = [], [], []
        for j, (a, _, nr, _) in enumerate(self.block_slices):
            n, s = self._piece_rows[j], self.w_first[j]
            i = np.arange(1 + n, 1 + 2 * n)  # the block's rows of the second equation
            k = np.arange(s)  # and its columns of the first field
            ats.append((a + k[:, None] * nr + i[None, :]).ravel())
            rows.append(np.broadcast_to(self._row_offsets[j] + i - 1 - n, (s, n)).ravel())
            cols.append(np.repeat(self._offsets[j] + k, n))
        out = (np.concatenate(ats), np.concatenate(rows), np.concatenate(cols))
        for arr in out:
            arr.setflags(write=False)
        return out


@functools.lru_cache(maxsize=64)
def structure_of(degrees: tuple[int, ...]) -> PieceStructure:
    """The :class:`PieceStructure` of pieces of these degrees (built once: ~0.25 ms at 8 pieces,
    which a sweep that rebuilds its mesh at every point would otherwise pay every time)."""
    offsets = np.concatenate([[0], np.cumsum([n + 1 for n in degrees])])
    return PieceStructure(offsets, np.concatenate([[0], np.cumsum(degrees)]))


def use_blocks(structure: PieceStructure) -> bool:
    """Factor block by block (True) or dense (module notes, Crossover)."""
    return structure.pieces >= 2 and structure.size >= BLOCK_MIN_SIZE


def _final_position(piv: list[int]) -> int:
    """Where row 0 of a block ends up after ``getrf``'s interchanges ``k <-> piv[k]``, in turn."""
    pos, k, steps = 0, 0, len(piv)
    while k < steps:
        if k == pos:  # the row is the candidate at step k: it stays (a pivot) or moves down
            if piv[k] == k:
                return pos
            pos, k = piv[k], k + 1
            continue
        try:  # an earlier step that takes it as its pivot fixes it there
            return piv.index(pos, k, pos)
        except ValueError:
            k = pos
    return pos


def factor_blocks(structure: PieceStructure, blocks: np.ndarray) -> LUFactors | None:
    """LU factors of the Jacobian whose blocks are ``blocks`` (:meth:`PieceStructure.blocks_of`;
    overwritten), or None if it is not finite or exactly singular (module notes)."""
    if not np.isfinite(blocks).all():
        return None
    n = structure.size
    G = np.zeros((n, n), order="F")
    piv_all = np.empty(n, dtype=np.int32)
    carry_g = carry_w = 0.0
    carried_from = 0  # first column of the multipliers the carried row holds
    last = structure.pieces - 1
    for j, (a, b, nr, nc) in enumerate(structure.block_slices):
        c0, m = structure.start[j], structure.width[j]
        block = blocks[a:b].reshape(nc, nr).T  # Fortran-ordered view
        if j > 0:
            block[0, :] = 0.0
            block[0, 0], block[0, structure.w_first[j]] = carry_g, carry_w
        lu, piv, info = _GETRF(block, overwrite_a=True)
        if 0 < info <= m:
            return None
        pos = _final_position(piv.tolist())
        if pos and c0 > carried_from:  # the carried row's multipliers follow it (getrf's convention)
            G[c0 + pos, carried_from:c0] = G[c0, carried_from:c0]
            G[c0, carried_from:c0] = 0.0
        G[c0 : c0 + nr, c0 : c0 + m] = lu[:, :m]
        piv_all[c0 : c0 + m] = piv[:m] + c0
        if j < last:
            c1 = structure.start[j + 1]
            G[c0 : c0 + m, c1] = lu[:m, m]
            G[c0 : c0 + m, c1 + structure.w_first[j + 1]] = lu[:m, m + 1]
            carry_g, carry_w = lu[m, m], lu[m, m + 1]
            if pos != m:
                carried_from = c0
    return LUFactors(G, piv_all, structure.rows, structure.cols, structure.cols_inverse)
