"""Piecewise Chebyshev rectangular collocation of the fluidity equation.

The fluidity equation is written as a first-order system for ``g`` and the
flux ``w = dg/dz`` in a reference coordinate ``y in [0, 1]``::

    g_y = z_y w,        w_y = -z_y (c(z) g - b g^2 / sqrt(z + z_top)),

where ``z(y)`` is one of two maps:

``"sqrt"``
    ``sqrt(z + z_top) = x0 + (x1 - x0) y``.  Then ``z_y = 2 x L`` and
    ``z_y / sqrt(z + z_top) = 2 L`` are polynomials, so the ``z^(-1/2)``
    singularity of the exact problem (``z_top = 0``) and the ``z^(3/2)`` term
    it puts into ``g`` are gone: ``g`` and ``w`` are analytic in ``y`` and
    collocation converges spectrally.  (A second-order form in ``x`` needs a
    degenerate-point condition and loses digits like ``N^4``; this first-order
    form keeps round-off level accuracy -- see tests/test_collocation.py.)
``"linear"``
    ``z = H y``, for the static state ``g = 0`` (no ``1/sqrt`` term) or
    ``z_top > 0``.

The unknowns are the values of ``g`` then of ``w`` at the Chebyshev--Lobatto
points of every piece.  The boundary conditions and the continuity of ``g``
and ``w`` between pieces are constraints; each equation is collocated at
``n_j`` first-kind points of piece ``j`` with coefficients evaluated there
(rectangular collocation, Driscoll & Hale, IMA J. Numer. Anal. 36, 108
(2016)), so the discrete system is square and no boundary row is mixed into
the operator -- which keeps spurious eigenvalues out of the spectrum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import scipy.linalg as sla

from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.spectral import chebyshev as cheb

__all__ = ["Piece", "Mesh", "build_mesh", "layer_breakpoints", "relayout", "apriori_degrees", "apriori_mesh"]


@lru_cache(maxsize=256)
def _reference_matrices(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Lobatto points, first-kind points, P, P @ D) on [-1, 1]; every piece is an affine image."""
    y = cheb.cheb_points(n)
    t = cheb.cheb_points_first_kind(n)
    P = cheb.interp_matrix(n, t)
    PD = P @ cheb.diff_matrix(n)
    for arr in (y, t, P, PD):
        arr.setflags(write=False)
    return y, t, P, PD


def _piece_matrices(n: int, y0: float, y1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Lobatto points, collocation points, P, P @ D) of the piece ``[y0, y1]``.

    Resampling does not depend on the interval and differentiation only
    scales, so all pieces of degree ``n`` share one set of reference matrices.
    """
    y, t, P, PD = _reference_matrices(n)
    half, mid = 0.5 * (y1 - y0), 0.5 * (y1 + y0)
    yy = mid + half * y
    yy[0], yy[-1] = y0, y1
    return yy, mid + half * t, P, PD / half


@lru_cache(maxsize=256)
def _block_operators(layout: tuple[tuple[int, float, float], ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, PD, t) assembled over all pieces of a layout ``((n, y0, y1), ...)``.

    A continuation rebuilds the mesh for every parameter value with the same
    layout; only the metric (z_y, ...) changes, so these blocks are shared.
    """
    mats = [_piece_matrices(*key) for key in layout]
    P = sla.block_diag(*[m[2] for m in mats])
    PD = sla.block_diag(*[m[3] for m in mats])
    t = np.concatenate([m[1] for m in mats])
    for arr in (P, PD, t):
        arr.setflags(write=False)
    return P, PD, t


@lru_cache(maxsize=64)  # a few MB at most for the largest layouts
def _transfer_matrix(source: tuple[tuple[int, float, float], ...],
                     target: tuple[tuple[int, float, float], ...]) -> np.ndarray:
    """Interpolation from the nodes of layout ``source`` to those of ``target``
    (the matrix of :meth:`Mesh.evaluate_y`, row for row): a sweep transfers
    between the same two layouts many times."""
    bp = np.array([y0 for _, y0, _ in source] + [source[-1][2]])
    y = np.clip(np.concatenate([_piece_matrices(*key)[0] for key in target]), 0.0, 1.0)
    offsets = np.concatenate([[0], np.cumsum([n + 1 for n, _, _ in source])]).astype(int)
    T = np.zeros((y.size, int(offsets[-1])))
    idx = np.clip(np.searchsorted(bp, y, side="right") - 1, 0, len(source) - 1)
    for j, (n, y0, y1) in enumerate(source):
        sel = np.flatnonzero(idx == j)
        if sel.size:
            T[sel, offsets[j] : offsets[j + 1]] = cheb.interp_matrix(n, y[sel], y0, y1)
    T.setflags(write=False)
    return T


#: Templates of :meth:`Mesh.system_matrix` shared by the meshes of one
#: geometry (a sweep in R rebuilds the mesh at every point; only ``a`` and
#: ``b`` change).  Keyed by (layout, coordinate, H, z_top, surface, base).
_TEMPLATES: dict[tuple[object, ...], np.ndarray] = {}


@lru_cache(maxsize=512)
def _piece_operator(kind: str, n: int, y0: float, y1: float) -> np.ndarray:
    """Cached ``diff_matrix`` / ``integration_matrix`` of one piece (read-only):
    every solve of a sweep or of a single point builds the same few."""
    M = (cheb.diff_matrix if kind == "diff" else cheb.integration_matrix)(n, y0, y1)
    M.setflags(write=False)
    return M


@lru_cache(maxsize=256)
def _quadrature_y(layout: tuple[tuple[int, float, float], ...]) -> np.ndarray:
    """Clenshaw--Curtis weights in ``y`` over all pieces of a layout."""
    w = np.concatenate([cheb.clenshaw_curtis_weights(n, y0, y1) for n, y0, y1 in layout])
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
        return _piece_matrices(self.n, self.y0, self.y1)[0]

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


class Mesh:
    """A piecewise Chebyshev discretisation of ``[0, H]`` for one problem.

    Parameters
    ----------
    problem : FluidityProblem
        Supplies ``H`` and ``z_top`` (the map) and the boundary conditions.
    breakpoints : sequence of float
        Increasing, from 0 to 1, in the reference coordinate ``y``.
    n : int or sequence of int
        Polynomial degree of each piece (>= 4).
    coordinate : {"sqrt", "linear"}
    """

    def __init__(
        self,
        problem: FluidityProblem,
        breakpoints: np.ndarray | list[float],
        n: int | list[int],
        coordinate: str = "sqrt",
    ) -> None:
        bp = np.asarray(breakpoints, dtype=float)
        if bp.ndim != 1 or bp.size < 2 or bp[0] != 0.0 or bp[-1] != 1.0 or np.any(np.diff(bp) <= 0):
            raise ValueError(f"breakpoints must increase from 0 to 1, got {bp!r}")
        if coordinate not in ("sqrt", "linear"):
            raise ValueError(f"coordinate = {coordinate!r} is not one of sqrt, linear")
        ns = [int(v) for v in n] if isinstance(n, list | tuple | np.ndarray) else [int(n)] * (bp.size - 1)
        if len(ns) != bp.size - 1 or min(ns) < 4:
            raise ValueError(f"n must give one degree >= 4 per piece, got {n!r}")
        if coordinate == "linear" and problem.z_top == 0.0 and problem.b != 0.0:
            # the g^2 coefficient is singular at z = 0 in this coordinate
            pass
        self.problem = problem
        self.coordinate = coordinate
        self.breakpoints = bp
        self.pieces = [Piece(float(bp[j]), float(bp[j + 1]), ns[j]) for j in range(len(ns))]
        self.offsets = np.concatenate([[0], np.cumsum([p.n + 1 for p in self.pieces])]).astype(int)
        self.row_offsets = np.concatenate([[0], np.cumsum([p.n for p in self.pieces])]).astype(int)
        H, zt = problem.H, problem.z_top
        self._x0 = math.sqrt(zt)
        self._L = math.sqrt(H + zt) - self._x0

    # -- sizes ---------------------------------------------------------------
    @property
    def S(self) -> int:
        """Number of Lobatto nodes (interfaces counted once per piece)."""
        return int(self.offsets[-1])

    @property
    def size(self) -> int:
        """Number of unknowns: g and w at every node."""
        return 2 * self.S

    @property
    def N(self) -> int:
        """Total polynomial degree, the resolution reported in results."""
        return int(sum(p.n for p in self.pieces))

    # -- geometry ------------------------------------------------------------
    def z_of_y(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self.coordinate == "linear":
            return self.problem.H * y
        x = self._x0 + self._L * y
        return np.maximum(x * x - self.problem.z_top, 0.0)

    def y_of_z(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        if self.coordinate == "linear":
            return z / self.problem.H
        return (np.sqrt(z + self.problem.z_top) - self._x0) / self._L

    def _zy(self, y: np.ndarray) -> np.ndarray:
        """``dz/dy``."""
        if self.coordinate == "linear":
            return np.full_like(y, self.problem.H)
        return 2.0 * (self._x0 + self._L * y) * self._L

    def _zy_rsq(self, y: np.ndarray) -> np.ndarray:
        """``z_y / sqrt(z + z_top)``, finite on the sqrt map even at z = 0."""
        if self.coordinate == "linear":
            with np.errstate(divide="ignore"):
                return self.problem.H / np.sqrt(self.problem.H * y + self.problem.z_top)
        return np.full_like(y, 2.0 * self._L)

    @cached_property
    def y(self) -> np.ndarray:
        """All Lobatto nodes (interfaces appear twice, once per piece)."""
        return np.concatenate([p.y for p in self.pieces])

    @cached_property
    def z(self) -> np.ndarray:
        return self.z_of_y(self.y)

    @cached_property
    def layout(self) -> tuple[tuple[int, float, float], ...]:
        return tuple((p.n, p.y0, p.y1) for p in self.pieces)

    @property
    def t(self) -> np.ndarray:
        """All collocation points."""
        return _block_operators(self.layout)[2]

    @cached_property
    def z_t(self) -> np.ndarray:
        """Depths of the collocation points."""
        return self.z_of_y(self.t)

    @cached_property
    def zy_t(self) -> np.ndarray:
        return self._zy(self.t)

    @cached_property
    def zy_rsq_t(self) -> np.ndarray:
        return self._zy_rsq(self.t)

    @cached_property
    def dz_dy(self) -> np.ndarray:
        return self._zy(self.y)

    # -- block operators -----------------------------------------------------
    @property
    def P(self) -> np.ndarray:
        """Block-diagonal resampling: nodal values -> values at collocation points."""
        return _block_operators(self.layout)[0]

    @property
    def PD(self) -> np.ndarray:
        """Block-diagonal: nodal values -> y-derivative at collocation points."""
        return _block_operators(self.layout)[1]

    @property
    def flux_scale(self) -> float:
        """The unknowns are ``g`` and ``H w``: scaling the flux by the layer
        thickness balances the system (``w ~ g/H``), which otherwise loses
        accuracy in proportion to H (seen: 1e-11 at H = 1e4, 1e-5 at 1e6)."""
        return self.problem.H

    def split(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``u = [g; H w]`` -> ``(g, w)`` with ``w = dg/dz``."""
        return u[: self.S], u[self.S :] / self.flux_scale

    def join(self, g: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``(g, w)`` -> the unknown vector ``[g; H w]``."""
        return np.concatenate([g, self.flux_scale * w])

    def system_matrix(self, c_t: np.ndarray, extra_g_t: np.ndarray | None = None) -> np.ndarray:
        """Rows of the linear system ``g_y - z_y w = 0``, ``w_y + z_y c g (+ extra g) = 0``
        followed by the constraints, for the unknowns ``[g; H w]`` (flux rows
        multiplied by H).

        ``c_t`` is ``c(z)`` at the collocation points; ``extra_g_t`` an optional
        coefficient already multiplied by ``z_y`` (used where ``c`` alone is
        singular but ``z_y c`` is not, e.g. ``-2 b g0 z_y/sqrt(z)``).
        """
        coef = self.zy_t * c_t
        if extra_g_t is not None:
            coef = coef + extra_g_t
        coef = coef * self.flux_scale
        A = self._system_template.copy()
        R = self.P.shape[0]
        np.multiply(coef[:, None], self.P, out=A[R : 2 * R, : self.S])
        return A

    @property
    def system_template(self) -> np.ndarray:
        """:meth:`system_matrix` with ``c = 0`` (read-only, shared by the meshes of one geometry)."""
        return self._system_template

    @cached_property
    def _system_template(self) -> np.ndarray:
        """The parts of :meth:`system_matrix` that do not depend on the coefficients."""
        p = self.problem
        key = (self.layout, self.coordinate, p.H, p.z_top, p.surface, p.base)
        A = _TEMPLATES.get(key)
        if A is None:
            if len(_TEMPLATES) >= 24:  # a template of 800 unknowns is 5 MB
                _TEMPLATES.clear()
            A = _TEMPLATES[key] = self._build_template()
            A.setflags(write=False)
        return A

    def _build_template(self) -> np.ndarray:
        R, S = self.P.shape
        A = np.zeros((self.size, self.size))
        A[:R, :S] = self.PD
        A[:R, S:] = -(self.zy_t / self.flux_scale)[:, None] * self.P
        A[R : 2 * R, S:] = self.PD
        A[2 * R :] = self.constraint_rows
        return A

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """``M`` with ``(system @ u)`` = ``lambda M u`` for ``g_zz + c g = lambda g``."""
        M = np.zeros((self.size, self.size))
        R = self.P.shape[0]
        M[R : 2 * R, : self.S] = (self.flux_scale * self.zy_t)[:, None] * self.P
        return M

    # -- constraints ---------------------------------------------------------
    def _node(self, end: str) -> int:
        return 0 if end == "surface" else self.S - 1

    def _bc_row(self, bc: RobinBC, end: str) -> np.ndarray:
        # c_g g + c_n dg/dn = 0, outward normal -z at the surface, +z at the base
        c_g, c_n = bc.coefficients
        row = np.zeros(self.size)
        i = self._node(end)
        row[i] = c_g
        row[self.S + i] = (-1.0 if end == "surface" else 1.0) * c_n / self.flux_scale
        return row

    @cached_property
    def constraint_rows(self) -> np.ndarray:
        """BCs at both ends and continuity of g and w across every interface."""
        rows = [self._bc_row(self.problem.surface, "surface")]
        for j in range(len(self.pieces) - 1):
            i_end, i_start = self.offsets[j + 1] - 1, self.offsets[j + 1]
            for shift in (0, self.S):
                r = np.zeros(self.size)
                r[shift + i_end], r[shift + i_start] = 1.0, -1.0
                rows.append(r)
        rows.append(self._bc_row(self.problem.base, "base"))
        return np.array(rows)

    @cached_property
    def elimination(self) -> np.ndarray:
        """``E`` with ``u = E v`` spanning the null space of the constraints.

        The unknowns to eliminate are chosen by column-pivoted QR, which keeps
        the elimination well conditioned for Dirichlet, Neumann and Robin alike.
        """
        C = self.constraint_rows
        k = C.shape[0]
        _, _, piv = sla.qr(C, pivoting=True, mode="economic")
        elim, free = np.sort(piv[:k]), np.sort(piv[k:])
        E = np.zeros((self.size, free.size))
        E[free, np.arange(free.size)] = 1.0
        E[elim, :] = -np.linalg.solve(C[:, elim], C[:, free])
        return E

    # -- functions on the mesh ----------------------------------------------
    def integrate_rsq(self, values: np.ndarray) -> float:
        """``int_0^H f / sqrt(z + z_top) dz`` from nodal values (finite at z = 0 on the sqrt map)."""
        return float(_quadrature_y(self.layout) @ (values * self._zy_rsq(self.y)))

    def piece_values(self, values: np.ndarray) -> list[np.ndarray]:
        return [values[self.offsets[j] : self.offsets[j + 1]] for j in range(len(self.pieces))]

    def coefficients(self, values: np.ndarray) -> list[np.ndarray]:
        """Chebyshev coefficients of each piece of nodal values (length S)."""
        return [cheb.vals2coeffs(v) for v in self.piece_values(values)]

    @cached_property
    def quadrature_weights(self) -> np.ndarray:
        """Weights for ``int_0^H f dz`` from the nodal values of ``f``."""
        return _quadrature_y(self.layout) * self.dz_dy

    def evaluate_y(self, values: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Interpolate nodal values (length S) to reference coordinates ``y``."""
        y = np.clip(np.atleast_1d(np.asarray(y, dtype=float)), 0.0, 1.0)
        out = np.empty_like(y)
        idx = np.clip(np.searchsorted(self.breakpoints, y, side="right") - 1, 0, len(self.pieces) - 1)
        for j, (p, v) in enumerate(zip(self.pieces, self.piece_values(values), strict=True)):
            sel = idx == j
            if np.any(sel):
                out[sel] = cheb.bary_interp(v, y[sel], p.y0, p.y1)
        return out

    def evaluate(self, values: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Interpolate nodal values (length S) to depths ``z``."""
        return self.evaluate_y(values, self.y_of_z(np.atleast_1d(np.asarray(z, dtype=float))))

    def integral_to_base(self, values: np.ndarray) -> np.ndarray:
        """Nodal values of ``int_z^H f dz'`` (the velocity, Eq. 19, up to mu)."""
        f = values * self.dz_dy
        cum = []
        total = 0.0
        for p, v in zip(self.pieces, self.piece_values(f), strict=True):
            c = _piece_operator("int", p.n, p.y0, p.y1) @ v + total
            cum.append(c)
            total = float(c[-1])
        return total - np.concatenate(cum)

    def diff_y(self, values: np.ndarray) -> np.ndarray:
        """``d/dy`` of nodal values (length S), piece by piece (spectral differentiation)."""
        return np.concatenate([_piece_operator("diff", p.n, p.y0, p.y1) @ v
                               for p, v in zip(self.pieces, self.piece_values(values), strict=True)])

    def with_problem(self, problem: FluidityProblem) -> Mesh:
        """The same pieces for another problem (e.g. another H along a branch)."""
        return Mesh(problem, self.breakpoints, [p.n for p in self.pieces], self.coordinate)

    def refined(self, factor: float = 1.5, which: list[bool] | None = None) -> Mesh:
        """The same pieces with the degrees of ``which`` (default all) multiplied by ``factor``."""
        sel = [True] * len(self.pieces) if which is None else which
        ns = [int(math.ceil(p.n * factor)) if s else p.n for p, s in zip(self.pieces, sel, strict=True)]
        return Mesh(self.problem, self.breakpoints, ns, self.coordinate)

    def transfer(self, u: np.ndarray, other: Mesh) -> np.ndarray:
        """A state ``[g; H w]`` on ``other``, identified through ``y``.

        The values are matched pointwise in ``y`` (the scaled flux ``H w``
        too), which is what continuation in H needs: a smooth predictor.
        """
        if other.layout == self.layout:
            return np.array(u, dtype=float)
        T = _transfer_matrix(self.layout, other.layout)
        return np.concatenate([T @ u[: self.S], T @ u[self.S :]])


def layer_breakpoints(problem: FluidityProblem, coordinate: str = "sqrt") -> np.ndarray:
    """Breakpoints in ``y`` resolving the boundary layers of a tall layer.

    Both boundary layers are ``O(H_stop)`` thick in depth, i.e. ``1/R`` of the
    layer: at the base g falls from the local value to zero, at the surface
    ``dg/dz = 0`` meets the ``sqrt(z)`` outer solution.  In the sqrt coordinate
    ``y ~ sqrt(z/H)`` the surface layer is ``R^(-1/2)`` wide.  Below ``R = 6``
    one piece is best; above, pieces grow geometrically away from each
    boundary: widths ``2 R^(-1/2) 3^k`` in ``y`` at the surface and
    ``2 H_stop 8^k`` in depth at the base, up to 40 % of the layer, with ``R``
    rounded down to a quarter octave.  (These
    ratios minimised the total degree needed for 1e-10 at R = 200, 10^3 and
    10^4 among the layouts tried; see benchmarks/bench_bvp.py.)
    """
    R = problem.R
    if not math.isfinite(R) or R < 6.0:
        return np.array([0.0, 1.0])
    # constant over quarter octaves of R, so that sweeps reuse a layout (and
    # its matrices and factorisations) over many steps
    R = 2.0 ** (math.floor(4.0 * math.log2(R)) / 4.0)
    return _layer_breakpoints(R, problem.H, problem.z_top, coordinate).copy()


@lru_cache(maxsize=512)
def _layer_breakpoints(R: float, H: float, z_top: float, coordinate: str) -> np.ndarray:
    """:func:`layer_breakpoints` for ``R`` already rounded (cached: a sweep asks
    for the same layout at every point of a quarter octave)."""
    mesh = Mesh(FluidityProblem(a=1.0, b=0.0, H=H, z_top=z_top), [0.0, 1.0], 4, coordinate)
    y_pts: list[float] = []
    width = 2.0 / math.sqrt(R)
    while width < 0.4:
        y_pts.append(width)
        width *= 3.0
    depth = 2.0 * H / R
    while depth < 0.4 * H:
        y_pts.append(float(mesh.y_of_z(np.array([H - depth]))[0]))
        depth *= 8.0
    y = np.unique(np.concatenate([[0.0, 1.0], y_pts]))
    # merge breakpoints closer than a fraction of the base layer's width in y
    # (~1/(2R)); a fixed gap would swallow the thinnest base piece for R > 1e3
    gap = min(1e-3, 0.25 / R)
    keep = [float(y[0])]
    for v in y[1:]:
        if v - keep[-1] > gap:
            keep.append(float(v))
    keep[-1] = 1.0
    # rounded so that equal layouts compare (and cache) equal across H and R
    return np.round(np.array(keep), 12)


def apriori_degrees(problem: FluidityProblem, breakpoints: np.ndarray, tol: float = 1e-10) -> list[int]:
    """Degrees per piece of :func:`layer_breakpoints` that resolve the flowing state to ``tol``.

    A measured rule, not a guarantee: the solvers still apply the happiness
    test (:func:`ngf_spectral.spectral.chebyshev.piecewise_resolution`) and
    refine the unhappy pieces.  It was fitted (benchmarks/bench_cost_growth.py)
    to the smallest degree per piece that passes that test for Eq. 18 at
    tol 1e-10, every quarter octave of ``R`` from 1 to 1e4, plus a margin of
    about 10 %:

    * one piece (``R < 6``): ``20 + 5 (R - 1)`` (measured 18 ... 38);
    * the base piece: 20 (measured 18);
    * the piece above it: ``10 sqrt(R) + 4`` when it reaches the surface
      (``6 <= R < 25``, measured 28 ... 48), 48 when it spans most of the
      layer (``y0 < 0.5``, measured 42 ... 46), else 32 (measured 28 ... 30);
    * the wide interior piece (the third from the base, ending above
      ``y = 0.8``): 32 (measured 20 ... 32);
    * the other (surface) pieces: 22 (measured 18 ... 22).

    The needed degree grows like ``log(1/tol)`` (measured: 1.2x at 1e-12,
    0.65x at 1e-6), so the degrees are scaled by ``(log10(1/tol) + 1.5)/11.5``
    (at least 10).  The pieces number ``O(log R)`` and each has a bounded
    degree, so the total N grows like ``log R`` (target 6 of issue 11).
    """
    bp = np.asarray(breakpoints, dtype=float)
    P = bp.size - 1
    R = problem.R if math.isfinite(problem.R) else 1.0
    if P == 1:
        base = [20.0 + 5.0 * max(R - 1.0, 0.0)]
    else:
        base = []
        for j in range(P):
            y0, y1 = float(bp[j]), float(bp[j + 1])
            if j == P - 1:
                n = 20.0
            elif j == P - 2:
                n = 10.0 * math.sqrt(R) + 4.0 if j == 0 else 48.0 if y0 < 0.5 else 32.0
            elif j == P - 3 and y1 > 0.8:
                n = 32.0
            else:
                n = 22.0
            base.append(n)
    scale = (math.log10(1.0 / min(max(tol, 1e-16), 1e-1)) + 1.5) / 11.5
    return [max(10, int(math.ceil(n * scale))) for n in base]


def apriori_mesh(problem: FluidityProblem, tol: float = 1e-10, coordinate: str = "sqrt") -> Mesh:
    """The layer-adapted mesh with :func:`apriori_degrees`: one solve, no trial resolutions."""
    bp = layer_breakpoints(problem, coordinate)
    return Mesh(problem, bp, apriori_degrees(problem, bp, tol), coordinate)


def relayout(mesh: Mesh, problem: FluidityProblem, tol: float | None = None) -> Mesh:
    """A mesh for ``problem`` with its layer-adapted breakpoints, keeping the
    degrees of ``mesh`` where the layout is unchanged and, otherwise, giving
    each new piece the degree of the old piece containing its midpoint -- or,
    with ``tol``, the a-priori degrees of :func:`apriori_degrees` (which may be
    lower: a sweep then does not carry a refinement made for one R on)."""
    bp = layer_breakpoints(problem, mesh.coordinate)
    if np.array_equal(bp, mesh.breakpoints):
        return mesh.with_problem(problem)
    if tol is not None:
        return Mesh(problem, bp, apriori_degrees(problem, bp, tol), mesh.coordinate)
    mids = 0.5 * (bp[:-1] + bp[1:])
    idx = np.clip(np.searchsorted(mesh.breakpoints, mids, side="right") - 1, 0, len(mesh.pieces) - 1)
    return Mesh(problem, bp, [max(16, mesh.pieces[i].n) for i in idx], mesh.coordinate)


def build_mesh(problem: FluidityProblem, n: int = 24, coordinate: str = "sqrt") -> Mesh:
    """A mesh with layer-adapted breakpoints and degree ``n`` on every piece."""
    return Mesh(problem, layer_breakpoints(problem, coordinate), n, coordinate)
