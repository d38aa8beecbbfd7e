"""Piecewise Chebyshev representation on the reference interval ``y in [0, 1]``.

The interval is cut at breakpoints ``0 = y_0 < y_1 < ... < y_P = 1``; piece
``j`` carries the values of a function at its ``n_j + 1`` Chebyshev--Lobatto
points (interfaces appear once in each neighbouring piece) and is collocated
at its ``n_j`` first-kind points (rectangular collocation, Driscoll & Hale,
IMA J. Numer. Anal. 36, 108 (2016)).  Everything here is in ``y`` and knows
nothing of depths, maps or equations (:mod:`ngf_spectral.spectral.grid` maps
it onto the layer, :mod:`ngf_spectral.spectral.collocation` poses the
fluidity equation on it) -- in the way Dedalus keeps its bases apart from its
operators and chebpy its functions apart from their domains.

The matrices of a piece depend only on its degree (resampling) or scale with
its width (differentiation), and those of a whole layout ``((n, y0, y1),
...)`` are shared by every object with that layout: continuation and sweeps
rebuild the discretisation at every parameter value with the same few
layouts, so they are cached here, read-only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ngf_spectral.results import ReadOnlyAttributes, readonly
from ngf_spectral.spectral import chebyshev as cheb

__all__ = ["Layout", "Piece", "PiecewiseChebyshev"]

#: ``((n_0, y_0, y_1), (n_1, y_1, y_2), ...)``: the degree and the ends of every
#: piece, hashable, so that caches (matrices, templates, factorisations) can key on it.
Layout = tuple[tuple[int, float, float], ...]


@lru_cache(maxsize=256)
def _reference_matrices(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Lobatto points, first-kind points, P, P @ D) on [-1, 1]; every piece is an affine image."""
    y = cheb.cheb_points(n)
    t = cheb.cheb_points_first_kind(n)
    P = cheb.barycentric_matrix(y, _reference_weights(n), t)  # cheb.interp_matrix(n, t), number for number
    PD = P @ cheb.diff_matrix(n)
    for arr in (y, t, P, PD):
        arr.setflags(write=False)
    return y, t, P, PD


@lru_cache(maxsize=256)
def _reference_weights(n: int) -> np.ndarray:
    """Barycentric weights of the ``n + 1`` Lobatto points (read-only; they do not depend on the interval)."""
    w = cheb.barycentric_weights(n)
    w.setflags(write=False)
    return w


def _piece_nodes(n: int, y0: float, y1: float) -> np.ndarray:
    """The Lobatto points of the piece ``[y0, y1]`` (the numbers of ``cheb.cheb_points(n, y0, y1)``)."""
    half, mid = 0.5 * (y1 - y0), 0.5 * (y1 + y0)
    yy = mid + half * _reference_matrices(n)[0]
    yy[0], yy[-1] = y0, y1  # the ends exactly, so that interfaces match bit for bit
    return yy


def _piece_matrices(n: int, y0: float, y1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Lobatto points, collocation points, P, P @ D) of the piece ``[y0, y1]``.

    Resampling does not depend on the interval and differentiation only
    scales, so all pieces of degree ``n`` share one set of reference matrices.
    """
    _, t, P, PD = _reference_matrices(n)
    half, mid = 0.5 * (y1 - y0), 0.5 * (y1 + y0)
    return _piece_nodes(n, y0, y1), mid + half * t, P, PD / half


def _block_diagonal(blocks: Sequence[np.ndarray]) -> np.ndarray:
    """``scipy.linalg.block_diag`` of 2-D float blocks, without its generic checks (~10x faster
    here: a first sweep assembles some 40 layouts, issue 23)."""
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    i = j = 0
    for b in blocks:
        out[i : i + b.shape[0], j : j + b.shape[1]] = b
        i, j = i + b.shape[0], j + b.shape[1]
    return out


@lru_cache(maxsize=256)
def _block_resampling(degrees: tuple[int, ...]) -> np.ndarray:
    """P assembled over pieces of these degrees (read-only): resampling does not depend on the
    pieces' ends, so the layouts of one set of degrees share it (a first Fr curve has 25
    layouts but 14 sets of degrees: less to build, less fresh memory to touch, issue 23)."""
    P = _block_diagonal([_reference_matrices(n)[2] for n in degrees])
    P.setflags(write=False)
    return P


@lru_cache(maxsize=256)
def _block_operators(layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, PD, t) assembled over all pieces of a layout (read-only, shared)."""
    mats = [_piece_matrices(*key) for key in layout]
    P = _block_resampling(tuple(n for n, _, _ in layout))
    PD = _block_diagonal([m[3] for m in mats])
    t = np.concatenate([m[1] for m in mats])
    for arr in (PD, t):
        arr.setflags(write=False)
    return P, PD, t


@lru_cache(maxsize=64)  # a few MB at most for the largest layouts
def _transfer_matrix(source: Layout, target: Layout) -> np.ndarray:
    """Interpolation from the nodes of layout ``source`` to those of ``target``
    (the matrix of :meth:`PiecewiseChebyshev.evaluate`, row for row): a sweep
    transfers between the same two layouts many times."""
    y = np.concatenate([_piece_nodes(*key) for key in target])
    np.clip(y, 0.0, 1.0, out=y)
    T = np.zeros((y.size, sum(n + 1 for n, _, _ in source)))
    # y is sorted (every piece's nodes ascend, the pieces follow each other), so the points
    # each source piece takes -- those from its left end to before the next piece's, the
    # pieces' ends clipped to [0, 1] as in evaluate -- are one slice of y
    starts = [0, *np.searchsorted(y, [y0 for _, y0, _ in source[1:]], side="left").tolist(), y.size]
    col = 0
    for j, (n, y0, y1) in enumerate(source):
        lo, hi = starts[j], starts[j + 1]
        if hi > lo:
            # cheb.interp_matrix(n, y[lo:hi], y0, y1), number for number, with the piece's nodes
            # and weights cached (issue 23: a first Fr curve builds 35 of these matrices; the
            # checks and node construction of ~100 interp_matrix calls were half their cost)
            T[lo:hi, col : col + n + 1] = cheb.barycentric_matrix(_piece_nodes(n, y0, y1), _reference_weights(n), y[lo:hi])
        col += n + 1
    T.setflags(write=False)
    return T


@lru_cache(maxsize=512)
def _piece_operator(kind: str, n: int, y0: float, y1: float) -> np.ndarray:
    """Cached ``diff_matrix`` / ``integration_matrix`` of one piece (read-only):
    every solve of a sweep or of a single point builds the same few."""
    M = (cheb.diff_matrix if kind == "diff" else cheb.integration_matrix)(n, y0, y1)
    M.setflags(write=False)
    return M


@lru_cache(maxsize=256)
def _reference_quadrature(n: int) -> np.ndarray:
    """Clenshaw--Curtis weights of degree ``n`` on [-1, 1] (read-only)."""
    w = cheb.clenshaw_curtis_weights(n)
    w.setflags(write=False)
    return w


@lru_cache(maxsize=256)
def _quadrature_y(layout: Layout) -> np.ndarray:
    """Clenshaw--Curtis weights in ``y`` over all pieces of a layout: the reference weights
    of each degree times the half-width, the numbers of ``cheb.clenshaw_curtis_weights(n, y0,
    y1)`` (which scales the same reference weights last) with one DCT per degree, not per
    piece (issue 23: a first Fr curve has 24 layouts but 15 degrees)."""
    w = np.concatenate([_reference_quadrature(n) * (0.5 * (y1 - y0)) for n, y0, y1 in layout])
    w.setflags(write=False)
    return w


@dataclass(frozen=True)
class Piece:
    """One Chebyshev piece ``[y0, y1]`` with ``n + 1`` Lobatto points."""

    y0: float
    y1: float
    n: int

    @property
    def y(self) -> np.ndarray:
        return _piece_nodes(self.n, self.y0, self.y1)

    @property
    def t(self) -> np.ndarray:
        """The ``n`` first-kind collocation points."""
        return _piece_matrices(self.n, self.y0, self.y1)[1]

    @property
    def P(self) -> np.ndarray:
        """Lobatto values -> values at the collocation points."""
        return _piece_matrices(self.n, self.y0, self.y1)[2]

    @property
    def PD(self) -> np.ndarray:
        """Lobatto values -> derivative (in y) at the collocation points."""
        return _piece_matrices(self.n, self.y0, self.y1)[3]


class PiecewiseChebyshev(ReadOnlyAttributes):
    """Chebyshev pieces covering ``[0, 1]``, and what one does with values on them.

    A *value vector* (length :attr:`S`) holds a function's values at the
    Lobatto nodes of every piece in turn (:attr:`y`); the pieces are
    independent (continuity across an interface is the caller's constraint).

    Parameters
    ----------
    breakpoints : sequence of float
        Increasing, from exactly 0 to exactly 1.
    n : int or sequence of int
        Polynomial degree of every piece, or one per piece (each >= 4).

    Raises
    ------
    ValueError
        Breakpoints that do not increase from 0 to 1, or degrees that are not
        one per piece and >= 4.
    """

    #: Chebyshev pieces, in order
    pieces: list[Piece]
    breakpoints: np.ndarray
    #: start of each piece in a value vector (and the total, S, last)
    offsets: np.ndarray
    #: start of each piece's collocation points
    row_offsets: np.ndarray
    #: number of Lobatto nodes, the length of a value vector (interfaces counted once per piece)
    S: int
    #: total polynomial degree, the resolution reported in results
    N: int
    layout: Layout

    def __init__(self, breakpoints: Sequence[float] | np.ndarray, n: int | Sequence[int] | np.ndarray) -> None:
        bp = np.asarray(breakpoints, dtype=float)
        if bp.ndim != 1 or bp.size < 2 or bp[0] != 0.0 or bp[-1] != 1.0 or np.any(np.diff(bp) <= 0):
            raise ValueError(f"breakpoints must increase from 0 to 1, got {bp!r}")
        ns = [int(v) for v in n] if isinstance(n, Sequence | np.ndarray) else [int(n)] * (bp.size - 1)
        if len(ns) != bp.size - 1 or min(ns) < 4:
            raise ValueError(f"n must give one degree >= 4 per piece, got {n!r}")
        pieces = [Piece(float(bp[j]), float(bp[j + 1]), ns[j]) for j in range(len(ns))]
        offsets = np.concatenate([[0], np.cumsum([p.n + 1 for p in pieces])]).astype(int)
        # read-only, as results hold bases (through their meshes)
        self._set_attributes(
            breakpoints=readonly(bp), pieces=pieces, offsets=readonly(offsets),
            row_offsets=readonly(np.concatenate([[0], np.cumsum([p.n for p in pieces])]).astype(int)),
            S=int(offsets[-1]), N=int(sum(p.n for p in pieces)), layout=tuple((p.n, p.y0, p.y1) for p in pieces))

    def __repr__(self) -> str:
        return f"PiecewiseChebyshev(breakpoints={self.breakpoints.tolist()!r}, n={[p.n for p in self.pieces]!r})"

    # -- points and block operators ---------------------------------------------
    @cached_property
    def y(self) -> np.ndarray:
        """All Lobatto nodes (interfaces appear twice, once per piece)."""
        y = np.concatenate([p.y for p in self.pieces])
        y.setflags(write=False)
        return y

    # (cached on the instance as well: the residual reads P at every evaluation,
    # and a dictionary lookup is cheaper than hashing the layout again)
    @cached_property
    def t(self) -> np.ndarray:
        """All collocation points (first kind, ``n_j`` per piece)."""
        return _block_operators(self.layout)[2]

    @cached_property
    def P(self) -> np.ndarray:
        """Block-diagonal resampling: nodal values -> values at the collocation points."""
        return _block_operators(self.layout)[0]

    @cached_property
    def PD(self) -> np.ndarray:
        """Block-diagonal: nodal values -> ``d/dy`` at the collocation points."""
        return _block_operators(self.layout)[1]

    # -- values on the pieces ---------------------------------------------------
    def piece_values(self, values: np.ndarray) -> list[np.ndarray]:
        """A value vector cut into its pieces (views)."""
        return [values[self.offsets[j] : self.offsets[j + 1]] for j in range(len(self.pieces))]

    def coefficients(self, values: np.ndarray) -> list[np.ndarray]:
        """Chebyshev coefficients of every piece of a value vector."""
        return [cheb.vals2coeffs(v) for v in self.piece_values(values)]

    def evaluate(self, values: np.ndarray, y: np.ndarray | float) -> np.ndarray:
        """Interpolate a value vector to points ``y`` (clipped to [0, 1]), piece by piece.

        A point on an interface takes the piece to its right (the last
        breakpoint the last piece); barycentric interpolation (Berrut &
        Trefethen 2004) is exact there as everywhere for polynomials of the
        piece's degree.
        """
        yy = np.clip(np.atleast_1d(np.asarray(y, dtype=float)), 0.0, 1.0)
        out = np.empty_like(yy)
        idx = np.clip(np.searchsorted(self.breakpoints, yy, side="right") - 1, 0, len(self.pieces) - 1)
        for j, (p, v) in enumerate(zip(self.pieces, self.piece_values(values), strict=True)):
            sel = idx == j
            if np.any(sel):
                out[sel] = cheb.bary_interp(v, yy[sel], p.y0, p.y1)
        return out

    def diff(self, values: np.ndarray) -> np.ndarray:
        """``d/dy`` of a value vector, piece by piece (spectral differentiation)."""
        return np.concatenate([_piece_operator("diff", p.n, p.y0, p.y1) @ v
                               for p, v in zip(self.pieces, self.piece_values(values), strict=True)])

    @property
    def quadrature_weights(self) -> np.ndarray:
        """Clenshaw--Curtis weights of ``int_0^1 f dy`` from a value vector (read-only)."""
        return _quadrature_y(self.layout)

    def integral_to_end(self, values: np.ndarray) -> np.ndarray:
        """The value vector of ``int_y^1 f dy'``: zero at ``y = 1``, continuous across the pieces."""
        cum = []
        total = 0.0
        for p, v in zip(self.pieces, self.piece_values(values), strict=True):
            c = _piece_operator("int", p.n, p.y0, p.y1) @ v + total
            cum.append(c)
            total = float(c[-1])
        return total - np.concatenate(cum)

    # -- other pieces ---------------------------------------------------------------
    def transfer_matrix(self, target: PiecewiseChebyshev) -> np.ndarray:
        """The matrix taking a value vector here to the values at the nodes of ``target``
        (:meth:`evaluate` at ``target.y``, cached per pair of layouts, read-only)."""
        return _transfer_matrix(self.layout, target.layout)

    def refined(self, factor: float = 1.5, which: Sequence[bool] | None = None) -> PiecewiseChebyshev:
        """The same breakpoints with the degrees of ``which`` (default all) multiplied by ``factor``
        (rounded up)."""
        sel = [True] * len(self.pieces) if which is None else which
        ns = [int(math.ceil(p.n * factor)) if s else p.n for p, s in zip(self.pieces, sel, strict=True)]
        return PiecewiseChebyshev(self.breakpoints, ns)
