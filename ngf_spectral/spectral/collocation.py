"""The piecewise Chebyshev mesh of the fluidity equation's first-order form.

The steady fluidity equation (the steady form of Eqs. 7 and 17 on the incline,
Eq. 9; Eq. 18 scaled) and its linearisations are solved as a first-order
system for ``g`` and the flux ``w = dg/dz`` in a reference coordinate
``y in [0, 1]`` (the rows are :mod:`ngf_spectral.solvers.collocated`'s)::

    g_y = z_y w,        w_y = -z_y f(g, sqrt(z + z_top)),

where ``z(y)`` is the ``"sqrt"`` map ``sqrt(z + z_top) = x0 + (x1 - x0) y``
(then ``z_y`` and ``z_y / sqrt(z + z_top)`` are polynomials, so the
``z^(-1/2)`` singularity of the exact problem, ``z_top = 0``, and the
``z^(3/2)`` term it puts into ``g`` are gone: ``g`` and ``w`` are analytic in
``y`` and collocation converges spectrally) or the ``"linear"`` map ``z = H y``
(for the static state or ``z_top > 0``).  A second-order form in ``x`` would
need a degenerate-point condition and lose digits like ``N^4``; this
first-order form keeps round-off level accuracy (tests/test_collocation.py).

Three objects here, one seam each, and none knows the equation (as Chebfun's
chebtech / chebcolloc split):

* :class:`~ngf_spectral.spectral.piecewise.PiecewiseChebyshev` -- the pieces in
  ``y``: nodes, collocation points, resampling and differentiation blocks,
  interpolation, quadrature, transfer between layouts;
* :class:`~ngf_spectral.spectral.grid.LayerGrid` -- those pieces on the layer
  through a :class:`~ngf_spectral.spectral.grid.DepthMap`: depths, the metric
  ``z_y``, integrals and interpolation in ``z``;
* :class:`Mesh` (here) -- a grid labelled with the problem it was laid out
  for, and the layout of the unknowns ``[g; H w]`` (values of ``g`` then of
  ``w`` at the Chebyshev--Lobatto points of every piece).  Immutable.

The operator rows, the boundary and interface constraints, the mass matrix
and the residual of the collocated equation are the solver layer's
(:mod:`ngf_spectral.solvers.collocated`): each equation is collocated at
``n_j`` first-kind points of piece ``j`` (rectangular collocation, Driscoll &
Hale, IMA J. Numer. Anal. 36, 108 (2016)), the constraints complete the
square system.

The module also holds the layout policy: layer-adapted breakpoints
(:func:`layer_breakpoints`) and a-priori degrees (:func:`apriori_degrees`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property, lru_cache

import numpy as np

from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import ReadOnlyAttributes
from ngf_spectral.spectral.grid import DepthMap, LayerGrid
from ngf_spectral.spectral.piecewise import Layout, Piece, PiecewiseChebyshev

__all__ = ["Piece", "Mesh", "build_mesh", "layer_breakpoints", "relayout", "apriori_degrees", "apriori_mesh"]


class Mesh(ReadOnlyAttributes):
    """A :class:`~ngf_spectral.spectral.grid.LayerGrid` for one problem, and the layout of the unknowns.

    The grid (pieces, map, quadrature, interpolation) is :attr:`grid`; the
    mesh adds the unknowns ``[g; H w]`` (:meth:`split`, :meth:`join`,
    :meth:`transfer`) and the problem it was laid out for (:attr:`problem`:
    its ``H`` and ``z_top`` are the map's, its boundary conditions and local
    term are read by the solver layer, which builds the equation's rows,
    :func:`ngf_spectral.solvers.collocated.collocated`).  The grid's
    attributes are also the mesh's (``mesh.z``, ``mesh.evaluate``, ...).
    A mesh is immutable (a new problem or degree is a new mesh).

    Parameters
    ----------
    problem : FluidityProblem
        Supplies ``H`` and ``z_top`` (the map).
    breakpoints : sequence of float
        Increasing, from 0 to 1, in the reference coordinate ``y``.
    n : int or sequence of int
        Polynomial degree of each piece (>= 4).
    coordinate : {"sqrt", "linear"}
    """

    problem: FluidityProblem
    grid: LayerGrid
    #: number of Lobatto nodes (interfaces counted once per piece)
    S: int
    #: total polynomial degree, the resolution reported in results
    N: int
    layout: Layout

    def __init__(
        self,
        problem: FluidityProblem,
        breakpoints: Sequence[float] | np.ndarray,
        n: int | Sequence[int] | np.ndarray,
        coordinate: str = "sqrt",
    ) -> None:
        bp = np.asarray(breakpoints, dtype=float)
        if bp.ndim == 1 and isinstance(coordinate, str):
            degrees = tuple(int(v) for v in n) if isinstance(n, Sequence | np.ndarray) else int(n)
            grid = _shared_grid(tuple(bp.tolist()), degrees, problem.H, problem.z_top, coordinate)
        else:  # not a layout: the constructors say why
            grid = LayerGrid(PiecewiseChebyshev(bp, n), DepthMap(problem.H, problem.z_top, coordinate))
        self._attach(problem, grid)

    @classmethod
    def on_grid(cls, problem: FluidityProblem, grid: LayerGrid) -> Mesh:
        """The mesh of ``problem`` on an existing grid, shared (its map must be the problem's H and z_top)."""
        if (grid.map.H, grid.map.z_top) != (problem.H, problem.z_top):
            raise ValueError(f"the grid maps H = {grid.map.H!r}, z_top = {grid.map.z_top!r}; the problem has "
                             f"H = {problem.H!r}, z_top = {problem.z_top!r}")
        mesh = cls.__new__(cls)
        mesh._attach(problem, grid)
        return mesh

    def _attach(self, problem: FluidityProblem, grid: LayerGrid) -> None:
        # plain attributes: read in every residual evaluation; read-only, as a mesh is part of
        # the results built on it (``flow.state.mesh.N = 3`` would contradict the state's N)
        self._set_attributes(problem=problem, grid=grid, S=grid.S, N=grid.N, layout=grid.layout)

    def __repr__(self) -> str:
        return f"Mesh({self.problem!r}, {self.grid!r})"

    # -- the unknowns -------------------------------------------------------------
    @property
    def size(self) -> int:
        """Number of unknowns: g and w at every node."""
        return 2 * self.S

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

    # -- other meshes ---------------------------------------------------------------
    def with_problem(self, problem: FluidityProblem) -> Mesh:
        """The same pieces for another problem (e.g. another H along a branch).

        With the same ``H`` and ``z_top`` the grid itself is shared (only the
        coefficients or the BCs differ), else its basis on the new map.
        """
        grid = self.grid
        if (problem.H, problem.z_top) != (grid.map.H, grid.map.z_top):
            grid = grid.with_map(DepthMap(problem.H, problem.z_top, grid.map.coordinate))
        return Mesh.on_grid(problem, grid)

    def refined(self, factor: float = 1.5, which: Sequence[bool] | None = None) -> Mesh:
        """The same pieces with the degrees of ``which`` (default all) multiplied by ``factor``."""
        return Mesh.on_grid(self.problem, self.grid.refined(factor, which))

    def transfer(self, u: np.ndarray, other: Mesh) -> np.ndarray:
        """A state ``[g; H w]`` on ``other``, identified through ``y``.

        The values are matched pointwise in ``y`` (the scaled flux ``H w``
        too), which is what continuation in H needs: a smooth predictor.
        """
        if other.layout == self.layout:
            return np.array(u, dtype=float)
        T = self.grid.basis.transfer_matrix(other.grid.basis)
        return np.concatenate([T @ u[: self.S], T @ u[self.S :]])

    # -- the grid's, under the mesh's names (delegation, see LayerGrid) -----------------
    # (the arrays the residual and the Jacobian read at every Newton step are cached on the
    # mesh itself, so that reading them costs no more than before the grid was split out)
    @property
    def coordinate(self) -> str:
        return self.grid.map.coordinate

    @property
    def breakpoints(self) -> np.ndarray:
        return self.grid.basis.breakpoints

    @property
    def pieces(self) -> list[Piece]:
        return self.grid.basis.pieces

    @property
    def offsets(self) -> np.ndarray:
        """Start of each piece in a value vector (its last entry is S)."""
        return self.grid.basis.offsets

    @property
    def row_offsets(self) -> np.ndarray:
        """Start of each piece's collocation points."""
        return self.grid.basis.row_offsets

    @property
    def y(self) -> np.ndarray:
        """All Lobatto nodes (interfaces appear twice, once per piece)."""
        return self.grid.y

    @cached_property
    def t(self) -> np.ndarray:
        """All collocation points."""
        return self.grid.t

    @cached_property
    def z(self) -> np.ndarray:
        """Depths of the nodes."""
        return self.grid.z

    @cached_property
    def z_t(self) -> np.ndarray:
        """Depths of the collocation points."""
        return self.grid.z_t

    @cached_property
    def zy_t(self) -> np.ndarray:
        """``z_y`` at the collocation points."""
        return self.grid.zy_t

    @cached_property
    def zy_rsq_t(self) -> np.ndarray:
        """``z_y / sqrt(z + z_top)`` at the collocation points."""
        return self.grid.zy_rsq_t

    @cached_property
    def dz_dy(self) -> np.ndarray:
        """``z_y`` at the nodes."""
        return self.grid.dz_dy

    @cached_property
    def P(self) -> np.ndarray:
        """Block-diagonal resampling: nodal values -> values at collocation points."""
        return self.grid.basis.P

    @cached_property
    def PD(self) -> np.ndarray:
        """Block-diagonal: nodal values -> y-derivative at collocation points."""
        return self.grid.basis.PD

    @cached_property
    def quadrature_weights(self) -> np.ndarray:
        """Weights for ``int_0^H f dz`` from the nodal values of ``f``."""
        return self.grid.quadrature_weights

    def z_of_y(self, y: np.ndarray | float) -> np.ndarray:
        return self.grid.map.z_of_y(y)

    def y_of_z(self, z: np.ndarray | float) -> np.ndarray:
        return self.grid.map.y_of_z(z)

    def integrate_rsq(self, values: np.ndarray) -> float:
        """``int_0^H f / sqrt(z + z_top) dz`` from nodal values (finite at z = 0 on the sqrt map)."""
        return self.grid.integrate_rsq(values)

    def piece_values(self, values: np.ndarray) -> list[np.ndarray]:
        return self.grid.basis.piece_values(values)

    def coefficients(self, values: np.ndarray) -> list[np.ndarray]:
        """Chebyshev coefficients of each piece of nodal values (length S)."""
        return self.grid.basis.coefficients(values)

    def evaluate_y(self, values: np.ndarray, y: np.ndarray | float) -> np.ndarray:
        """Interpolate nodal values (length S) to reference coordinates ``y``."""
        return self.grid.basis.evaluate(values, y)

    def evaluate(self, values: np.ndarray, z: np.ndarray | float) -> np.ndarray:
        """Interpolate nodal values (length S) to depths ``z``."""
        return self.grid.evaluate(values, z)

    def integral_to_base(self, values: np.ndarray) -> np.ndarray:
        """Nodal values of ``int_z^H f dz'`` (the velocity, Eq. 19, up to mu)."""
        return self.grid.integral_to_base(values)

    def diff_y(self, values: np.ndarray) -> np.ndarray:
        """``d/dy`` of nodal values (length S), piece by piece (spectral differentiation)."""
        return self.grid.basis.diff(values)


@lru_cache(maxsize=128)
def _shared_grid(breakpoints: tuple[float, ...], n: int | tuple[int, ...], H: float, z_top: float,
                 coordinate: str) -> LayerGrid:
    """The grid of a layout on a map, one per process (issue 23): a grid is immutable and
    depends on nothing else, so the meshes of repeated solves -- a solve asked again, the
    problems of one sweep in R (Eq. 18 has ``H = 1`` at every R) -- share it, and with it
    the nodes, metric and quadrature it has computed (its cached properties)."""
    return LayerGrid(PiecewiseChebyshev(breakpoints, list(n) if isinstance(n, tuple) else n),
                     DepthMap(H, z_top, coordinate))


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
    depth_map = DepthMap(H, z_top, coordinate)
    y_pts: list[float] = []
    width = 2.0 / math.sqrt(R)
    while width < 0.4:
        y_pts.append(width)
        width *= 3.0
    depth = 2.0 * H / R
    while depth < 0.4 * H:
        y_pts.append(float(depth_map.y_of_z(np.array([H - depth]))[0]))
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
