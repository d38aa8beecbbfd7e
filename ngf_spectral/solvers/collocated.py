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
``a`` and ``b`` change), the constraint rows and the elimination of the
constraints, the mass matrix of the eigenproblem, and the residual and
Jacobian that :mod:`ngf_spectral.solvers.bvp`, :mod:`~ngf_spectral.solvers.eigen`,
:mod:`~ngf_spectral.solvers.dynamics`, continuation and the fold solve read, and
the LU factors of the Jacobian the steady Newton uses
(:meth:`CollocatedEquation.factor_jacobian`: block by block on the
almost-block-diagonal structure of the pieces, built from the template without
the dense matrix, or dense below the crossover; :mod:`ngf_spectral.solvers.block_lu`).
Another stability problem (other rows on the same mesh) would sit beside it.
"""

from __future__ import annotations

import threading
import weakref
from functools import cached_property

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

#: Templates of :meth:`CollocatedEquation.system_matrix` shared by the meshes of one
#: geometry.  Keyed by (layout, coordinate, H, z_top, surface, base).
_TEMPLATES: dict[tuple[object, ...], np.ndarray] = {}
#: Most bytes :data:`_TEMPLATES` holds (the templates of a sweep to R = 1e4 fit).
_TEMPLATE_BYTES = 64 * 2**20
#: The bytes :data:`_TEMPLATES` holds, kept as templates come and go (under the lock): summing
#: them at every fetch (one per mesh) was ~1/4 of a `hysteresis` run's time, 3.9 s -> 3.0 s
#: with 70 templates held (issue 23).
_TEMPLATES_NBYTES = 0
_TEMPLATES_LOCK = threading.Lock()

#: :attr:`CollocatedEquation._block_rows` of the templates in ``_TEMPLATES``, by the same key.
_BLOCK_ROWS: dict[tuple[object, ...], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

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
        self.PD: np.ndarray = basis.PD
        self.zy_t: np.ndarray = mesh.grid.zy_t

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
        global _TEMPLATES_NBYTES
        key = self._template_key
        with _TEMPLATES_LOCK:  # (the count and the dict change together, also under a thread pool)
            A = _TEMPLATES.pop(key, None)
            if A is None:
                A = self._build_template()
                A.setflags(write=False)
                _TEMPLATES_NBYTES += A.nbytes
            _TEMPLATES[key] = A  # (re)inserted last: the dict's order is least recently used first
            # bounded in bytes, least recently used out first (a template of 800 unknowns is 5 MB);
            # a count of 24 that cleared the cache when full rebuilt every template of a 200-point
            # Fr curve (25 layouts) ~3 times per curve (issue 23)
            while len(_TEMPLATES) > 1 and _TEMPLATES_NBYTES > _TEMPLATE_BYTES:
                oldest = next(iter(_TEMPLATES))
                _TEMPLATES_NBYTES -= _TEMPLATES.pop(oldest).nbytes
                _BLOCK_ROWS.pop(oldest, None)  # (its blocks go with it)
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
        """BCs at both ends and continuity of g and w across every interface."""
        rows = [self._bc_row(self.problem.surface, "surface")]
        offsets = self.grid.basis.offsets
        for j in range(len(self.grid.basis.pieces) - 1):
            i_end, i_start = offsets[j + 1] - 1, offsets[j + 1]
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

    # -- the steady equation -------------------------------------------------------------
    def residual(self, u: np.ndarray) -> np.ndarray:
        """The rows at ``u = [g; H w]``: one product with the template, plus
        ``H z_y f(g, s)`` on the flux rows (two matrix-vector products instead
        of six: the residual is evaluated several times per Newton solve)."""
        gt = self.P @ u[: self.S]
        F = self.template @ u
        R = gt.size
        F[R : 2 * R] += self.term.weighted_value(gt, self.points, self.flux_scale)
        return F

    def residual_change(self, other: CollocatedEquation, u: np.ndarray) -> np.ndarray:
        """``residual(u) - other.residual(u)``, for ``other`` on the same pieces (another H or
        other coefficients: a parameter derivative's difference), without either template.

        The rows that do not depend on the map or the coefficients (``g_y``, ``w_y``) cancel
        exactly and are not formed; what remains is the metric term of the first rows, the
        local term and the constraints.  A continuation step in H built two templates per
        Newton iteration for this difference alone (issue 23).
        """
        if other.grid.basis is not self.grid.basis:
            return self.residual(u) - other.residual(u)
        S = self.S
        gt = self.P @ u[:S]
        R = gt.size
        change = np.empty(self.size)
        change[:R] = (other.zy_t / other.flux_scale - self.zy_t / self.flux_scale) * (self.P @ u[S:])
        change[R : 2 * R] = (self.term.weighted_value(gt, self.points, self.flux_scale)
                             - other.term.weighted_value(gt, other.points, other.flux_scale))
        change[2 * R :] = (self.constraint_rows - other.constraint_rows) @ u
        return change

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
        template = self.template
        found = _BLOCK_ROWS.get(self._template_key)
        if found is not None:
            return found
        st = self.structure
        at, rows, cols = st.coefficient_entries  # (shared by the layouts of these degrees)
        out = (st.blocks_of(template), at, rows, self.P[rows, cols])
        for a in (out[0], out[3]):
            a.setflags(write=False)
        _BLOCK_ROWS[self._template_key] = out
        return out

    def jacobian_blocks(self, u: np.ndarray) -> np.ndarray:
        """The blocks of :meth:`jacobian` at ``u`` (:meth:`PieceStructure.blocks_of`, the same
        numbers), built without the dense matrix."""
        gt = self.P @ u[: self.S]
        coef = self.term.weighted_dg(gt, self.points) * self.flux_scale
        template, at, rows, p_values = self._block_rows
        blocks = template.copy()
        blocks[at] = coef[rows] * p_values
        return blocks

    def factor_jacobian(self, u: np.ndarray) -> LUFactors | None:
        """LU factors of :meth:`jacobian` at ``u`` (block by block or dense, :func:`~ngf_spectral.solvers.block_lu.use_blocks`),
        or None if it is singular or not finite."""
        if use_blocks(self.structure):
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
