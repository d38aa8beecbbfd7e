"""The fluidity equation collocated on a mesh: its rows, residual and Jacobian.

On a :class:`~ngf_spectral.spectral.collocation.Mesh` (pieces and map, no
equation) the steady equation ``g_zz + f(g, s) = 0``, ``s = sqrt(z + z_top)``
(Eqs. 7, 17 with Eq. 9; Eq. 18 scaled), is the first-order system ::

    g_y - z_y w = 0,        w_y + z_y f(g, s) = 0,

for the unknowns ``u = [g; H w]`` at the Lobatto nodes (flux rows multiplied
by ``H``, :attr:`Mesh.flux_scale`), collocated at the first-kind points of
every piece (rectangular collocation, Driscoll & Hale 2016), followed by the
constraints: the problem's Robin conditions ``c_g g + c_n dg/dn = 0`` at both
ends and the continuity of ``g`` and ``w`` across every interface.  The
local term ``f`` is the problem's :class:`~ngf_spectral.model.local_term.LocalTerm`
(``problem.local_term``), evaluated at the collocation points through
:class:`~ngf_spectral.model.local_term.WeightedPoints`.

:class:`CollocatedEquation` holds these rows for one mesh (built once and
shared, :func:`collocated`): the coefficient-free template (shared by all
meshes of one geometry: a sweep in R rebuilds the mesh at every point and only
``a`` and ``b`` change; dense, built only for the dense Jacobian: the residual
takes its linear rows from the stacked piece operators, :meth:`CollocatedEquation.linear_rows`),
the constraint rows and the elimination of the
constraints, the mass matrix of the eigenproblem, and the residual and
Jacobian that :mod:`ngf_spectral.solvers.bvp`, :mod:`~ngf_spectral.solvers.eigen`,
:mod:`~ngf_spectral.solvers.dynamics`, continuation and the fold solve read, and
the LU factors of the Jacobian the steady Newton uses
(:meth:`CollocatedEquation.factor_jacobian`: block by block on the
almost-block-diagonal structure of the pieces, filled from the piece operators
without any dense matrix, or dense below the crossover; :mod:`ngf_spectral.solvers.block_lu`).
Another stability problem (other rows on the same mesh) would sit beside it.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from functools import cached_property
from typing import Any

import numpy as np
import scipy.linalg as sla

from ngf_spectral.model.local_term import LocalTerm, WeightedPoints
from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.solvers.block_lu import (
    LUFactors,
    PieceStructure,
    factor_blocks,
    factor_dense,
    structure_of,
    use_blocks,
)
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["CollocatedEquation", "collocated", "system_matrix", "system_template", "mass_matrix",
           "constraint_rows", "elimination"]

class _BytesLRU:
    """Read-only arrays (or tuples of them) by key, the least recently used dropped first once
    they hold more than ``max_bytes`` (thread-safe: the count and the dict change together,
    also under a thread pool).  Bounded in bytes, not in count: a count of 24 that cleared
    the cache when full rebuilt every template of a 200-point Fr curve (25 layouts) ~3 times
    per curve; the byte count is kept as items come and go (summing it at every fetch was
    ~1/4 of a `hysteresis` run's time, issue 23)."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.items: dict[tuple[object, ...], Any] = {}
        self.nbytes = 0
        self.lock = threading.Lock()

    @staticmethod
    def _size(value: Any) -> int:
        return sum(a.nbytes for a in value) if isinstance(value, tuple) else int(value.nbytes)

    def get(self, key: tuple[object, ...], build: Callable[[], Any]) -> Any:
        """The item of ``key``, built by ``build()`` if it is not held (and then held)."""
        with self.lock:
            value = self.items.pop(key, None)
            if value is None:
                value = build()
                self.nbytes += self._size(value)
            self.items[key] = value  # (re)inserted last: the dict's order is least recently used first
            while len(self.items) > 1 and self.nbytes > self.max_bytes:
                self.nbytes -= self._size(self.items.pop(next(iter(self.items))))
        return value


#: Dense templates of :meth:`CollocatedEquation.system_matrix` shared by the meshes of one
#: geometry, keyed by (layout, coordinate, H, z_top, surface, base): the dense Jacobian's
#: (small meshes, the eigenproblem, the method of lines); the steady Newton on two or more
#: pieces never builds them (a template of 800 unknowns is 5 MB).
_TEMPLATES = _BytesLRU(64 * 2**20)
#: :attr:`CollocatedEquation._block_rows` by the same key (the templates of a sweep to R = 1e4 fit).
_BLOCK_ROWS = _BytesLRU(64 * 2**20)
#: :attr:`CollocatedEquation.constraint_rows` by the same key.
_CONSTRAINTS = _BytesLRU(16 * 2**20)

#: :attr:`CollocatedEquation.points` of every live grid, by z_top.
_POINTS: weakref.WeakKeyDictionary[object, dict[float, WeightedPoints]] = weakref.WeakKeyDictionary()

#: The equation of every live mesh (a mesh is immutable, so its rows are too).
_EQUATIONS: weakref.WeakKeyDictionary[Mesh, CollocatedEquation] = weakref.WeakKeyDictionary()


class CollocatedEquation:
    """The rows of the collocated fluidity equation of ``mesh.problem`` on ``mesh`` (module notes).

    Build it with :func:`collocated` (one per mesh, cached).  It keeps the
    mesh's grid and problem, not the mesh (which would keep every mesh alive
    in the cache of :func:`collocated`).
    """

    def __init__(self, mesh: Mesh) -> None:
        self.grid = mesh.grid
        self.problem: FluidityProblem = mesh.problem
        self.term: LocalTerm = mesh.problem.local_term
        #: number of nodes, of unknowns, and the flux scale H of the unknowns [g; H w]
        self.S: int = mesh.S
        self.size: int = mesh.size
        self.flux_scale: float = mesh.flux_scale
        basis = mesh.grid.basis
        self.P: np.ndarray = basis.P
        self.P_D: np.ndarray = basis.P_D
        self.half_width: np.ndarray = basis.half_width
        self.zy_t: np.ndarray = mesh.grid.zy_t
        self._basis = basis

    @cached_property
    def PD(self) -> np.ndarray:
        """The dense ``d/dy`` at the collocation points (the template's; the steady Newton on
        two or more pieces does without it)."""
        return self._basis.PD

    # -- where the local term is evaluated ------------------------------------------
    @cached_property
    def points(self) -> WeightedPoints:
        """The collocation points: ``s = sqrt(z + z_top)``, ``z_y`` and ``z_y/s`` (shared by the
        equations on one grid with one z_top: a solve lays out a new mesh per problem)."""
        g, z_top = self.grid, self.problem.z_top
        by_z_top = _POINTS.get(g)
        if by_z_top is None:
            by_z_top = _POINTS[g] = {}
        found = by_z_top.get(z_top)
        if found is None:
            found = by_z_top[z_top] = WeightedPoints(np.sqrt(g.z_t + z_top), g.zy_t, g.zy_rsq_t)
        return found

    # -- the operator ------------------------------------------------------------------
    def system_matrix(self, coef_t: np.ndarray) -> np.ndarray:
        """Rows of the linear system ``g_y - z_y w = 0``, ``w_y + coef g = 0`` followed by the
        constraints, for the unknowns ``[g; H w]`` (flux rows multiplied by H).

        ``coef_t`` is the coefficient of ``g`` *already multiplied by* ``z_y``
        at the collocation points (e.g. ``z_y df/dg``: finite also where
        ``df/dg`` alone is singular, ``-2 b g0 z_y/sqrt(z)`` on the sqrt map).
        """
        coef = coef_t * self.flux_scale
        A = self.template.copy()
        R = self.P.shape[0]
        np.multiply(coef[:, None], self.P, out=A[R : 2 * R, : self.S])
        return A

    @cached_property
    def _template_key(self) -> tuple[object, ...]:
        p = self.problem
        return (self.grid.layout, self.grid.map.coordinate, p.H, p.z_top, p.surface, p.base)

    @cached_property
    def template(self) -> np.ndarray:
        """:meth:`system_matrix` with no coefficient (read-only, shared by the meshes of one geometry)."""
        return _TEMPLATES.get(self._template_key, self._build_template)

    def _build_template(self) -> np.ndarray:
        R, S = self.P.shape
        A = np.zeros((self.size, self.size))
        A[:R, :S] = self.PD
        A[:R, S:] = -(self.zy_t / self.flux_scale)[:, None] * self.P
        A[R : 2 * R, S:] = self.PD
        A[2 * R :] = self.constraint_rows
        A.setflags(write=False)
        return A

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """``M`` with ``(system @ u)`` = ``lambda M u`` for ``g_zz + c g = lambda g``."""
        M = np.zeros((self.size, self.size))
        R = self.P.shape[0]
        M[R : 2 * R, : self.S] = (self.flux_scale * self.zy_t)[:, None] * self.P
        return M

    # -- constraints -------------------------------------------------------------------
    def _bc_row(self, bc: RobinBC, end: str) -> np.ndarray:
        # c_g g + c_n dg/dn = 0, outward normal -z at the surface, +z at the base
        c_g, c_n = bc.coefficients
        row = np.zeros(self.size)
        i = 0 if end == "surface" else self.S - 1
        row[i] = c_g
        row[self.S + i] = (-1.0 if end == "surface" else 1.0) * c_n / self.flux_scale
        return row

    @cached_property
    def constraint_rows(self) -> np.ndarray:
        """BCs at both ends and continuity of g and w across every interface (read-only, shared
        by the meshes of one geometry like the template: the residual reads them at every
        evaluation, and a sweep builds a new mesh at every point)."""
        return _CONSTRAINTS.get(self._template_key, self._build_constraint_rows)

    def _build_constraint_rows(self) -> np.ndarray:
        rows = [self._bc_row(self.problem.surface, "surface")]
        offsets = self.grid.basis.offsets
        for j in range(len(self.grid.basis.pieces) - 1):
            i_end, i_start = offsets[j + 1] - 1, offsets[j + 1]
            for shift in (0, self.S):
                r = np.zeros(self.size)
                r[shift + i_end], r[shift + i_start] = 1.0, -1.0
                rows.append(r)
        rows.append(self._bc_row(self.problem.base, "base"))
        C = np.array(rows)
        C.setflags(write=False)
        return C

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

    # -- the steady equation -------------------------------------------------------------
    @cached_property
    def _flux_metric(self) -> np.ndarray:
        # z_y / H at the collocation points: the first equation's coefficient of H w
        return self.zy_t / self.flux_scale

    def linear_rows(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(template @ U, P @ g)`` for a state ``U = [g; H w]`` or a matrix of them (columns);
        on a mesh factored block by block without the dense template: the values and reference
        derivatives of both fields at the collocation points come from one product with
        :attr:`P_D` (half the template's entries, shared by the layouts of one set of degrees;
        no template to build and page in for every layout of a sweep: issue 23), the derivative
        is the reference one over the piece's half-width, and the constraint rows come from
        their own small matrix.  The same rows as the template's product up to round-off (the
        sums run in another order).  For a matrix the results are views of column-major arrays
        (the chord steps' iterates are columns picked out of a matrix: column-major already,
        so that no copy is made)."""
        S, R = self.S, self.P.shape[0]
        if not self._blocked:
            # a mesh whose Jacobian is factored dense has the template anyway (system_matrix),
            # and at these sizes (< 80 unknowns, or one piece) two products beat the six
            # operations below
            return self.template @ U, self.P @ U[:S]
        if U.ndim == 1:
            X = U.reshape(2, S) @ self.P_D.T  # row k: field k's values, then its reference derivative
            F = np.empty(self.size)
            np.divide(X[0, R:], self.half_width, out=F[:R])  # g_y
            F[:R] -= self._flux_metric * X[1, :R]  # - z_y w
            np.divide(X[1, R:], self.half_width, out=F[R : 2 * R])  # w_y
            F[2 * R :] = self.constraint_rows @ U
            return F, X[0, :R]
        K = U.shape[1]
        Ut = U.T  # (K, 2S), a view: C-contiguous when U is column-major
        Y = (Ut.reshape(2 * K, S) @ self.P_D.T).reshape(K, 2, 2 * R)  # (column, field, values then derivative)
        G = np.empty((K, self.size))
        np.divide(Y[:, 0, R:], self.half_width, out=G[:, :R])
        G[:, :R] -= self._flux_metric * Y[:, 1, :R]
        np.divide(Y[:, 1, R:], self.half_width, out=G[:, R : 2 * R])
        G[:, 2 * R :] = Ut @ self.constraint_rows.T
        return G.T, Y[:, 0, :R].T

    def residual(self, u: np.ndarray) -> np.ndarray:
        """The rows at ``u = [g; H w]``: the linear rows (:meth:`linear_rows`) plus
        ``H z_y f(g, s)`` on the flux rows (the residual is evaluated several times per
        Newton solve)."""
        F, gt = self.linear_rows(u)
        R = gt.size
        F[R : 2 * R] += self.term.weighted_value(gt, self.points, self.flux_scale)
        return F

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """Fréchet derivative of :meth:`residual` at ``u`` (exact, not differenced)."""
        gt = self.P @ u[: self.S]
        return self.system_matrix(self.term.weighted_dg(gt, self.points))

    # -- its factors (the Newton's linear algebra) ----------------------------------------
    @cached_property
    def structure(self) -> PieceStructure:
        """Where the blocks of the Jacobian are (:mod:`ngf_spectral.solvers.block_lu`)."""
        return structure_of(tuple(p.n for p in self.grid.basis.pieces))

    @cached_property
    def _block_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # the blocks of the template, and where in them the coefficient rows (coef * P) go:
        # position in the blocks, collocation row of coef, value of P (shared like the template)
        return _BLOCK_ROWS.get(self._template_key, self._build_block_rows)

    def _build_block_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # the template's entries inside the blocks, from the piece operators (the numbers of
        # blocks_of(template), bit for bit, without the dense template: issue 23, a first Fr
        # curve built and paged in 25 of them)
        basis, flux = self.grid.basis, -self._flux_metric
        pieces = []
        for j, piece in enumerate(basis.pieces):
            rows = slice(basis.row_offsets[j], basis.row_offsets[j + 1])
            PD_j = piece.PD  # (the dense PD's block, the piece's own matrix)
            pieces.append((PD_j, flux[rows, None] * piece.P, None, PD_j))
        blocks = self.structure.assemble(pieces, self.constraint_rows)
        at, rows_at, cols_at = self.structure.coefficient_entries  # (shared by the layouts of these degrees)
        out = (blocks, at, rows_at, self.P[rows_at, cols_at])
        for a in (out[0], out[3]):
            a.setflags(write=False)
        return out

    def jacobian_blocks(self, u: np.ndarray) -> np.ndarray:
        """The blocks of :meth:`jacobian` at ``u`` (:meth:`PieceStructure.blocks_of`, the same
        numbers), built without the dense matrix."""
        gt = self.P @ u[: self.S]
        coef = self.term.weighted_dg(gt, self.points) * self.flux_scale
        base, at, rows, p_values = self._block_rows
        blocks = base.copy()
        blocks[at] = coef[rows] * p_values
        return blocks

    @cached_property
    def _blocked(self) -> bool:
        # the Jacobian is factored block by block (use_blocks), not dense
        return use_blocks(self.structure)

    def factor_jacobian(self, u: np.ndarray) -> LUFactors | None:
        """LU factors of :meth:`jacobian` at ``u`` (block by block or dense, :func:`~ngf_spectral.solvers.block_lu.use_blocks`),
        or None if it is singular or not finite."""
        if self._blocked:
            return factor_blocks(self.structure, self.jacobian_blocks(u))
        return factor_dense(self.jacobian(u))


def collocated(mesh: Mesh) -> CollocatedEquation:
    """The :class:`CollocatedEquation` of ``mesh`` (built once per mesh)."""
    eq = _EQUATIONS.get(mesh)
    if eq is None:
        eq = _EQUATIONS[mesh] = CollocatedEquation(mesh)
    return eq


# -- the rows by mesh (what tests and the eigen solver read) ----------------------------
def system_matrix(mesh: Mesh, coef_t: np.ndarray) -> np.ndarray:
    """:meth:`CollocatedEquation.system_matrix` of ``mesh``."""
    return collocated(mesh).system_matrix(coef_t)


def system_template(mesh: Mesh) -> np.ndarray:
    """:attr:`CollocatedEquation.template` of ``mesh``."""
    return collocated(mesh).template


def mass_matrix(mesh: Mesh) -> np.ndarray:
    """:attr:`CollocatedEquation.mass_matrix` of ``mesh``."""
    return collocated(mesh).mass_matrix


def constraint_rows(mesh: Mesh) -> np.ndarray:
    """:attr:`CollocatedEquation.constraint_rows` of ``mesh``."""
    return collocated(mesh).constraint_rows


def elimination(mesh: Mesh) -> np.ndarray:
    """:attr:`CollocatedEquation.elimination` of ``mesh``."""
    return collocated(mesh).elimination
