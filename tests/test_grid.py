"""The spectral layer's grid objects on their own, against closed forms.

:class:`PiecewiseChebyshev` (pieces in y) and :class:`LayerGrid` (those pieces
on the layer through a :class:`DepthMap`) were split out of ``Mesh``; here they
are checked without any equation: quadrature against closed-form integrals,
interpolation, differentiation and integration of polynomials exact to
round-off, the map against its inverse and its exact derivative, and the
sharing of one grid by the meshes of one geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.solvers.collocated import constraint_rows, system_matrix
from ngf_spectral.spectral import chebyshev as cb
from ngf_spectral.spectral.collocation import Mesh
from ngf_spectral.spectral.grid import DepthMap, LayerGrid
from ngf_spectral.spectral.piecewise import PiecewiseChebyshev

LAYOUTS = (([0.0, 1.0], 12), ([0.0, 0.3, 1.0], [9, 14]), ([0.0, 0.1, 0.45, 0.7, 1.0], [8, 11, 10, 13]))


def _poly(k: int):
    """A polynomial of degree k with O(1) coefficients, and its derivative and antiderivative."""
    c = np.cos(np.arange(k + 1) + 0.5)  # fixed, not all equal
    p = np.polynomial.Polynomial(c)
    return p, p.deriv(), p.integ()


# ---------------------------------------------------------------------------
# PiecewiseChebyshev
# ---------------------------------------------------------------------------
def test_basis_sizes_and_validation() -> None:
    b = PiecewiseChebyshev([0.0, 0.3, 1.0], [9, 14])
    assert (b.S, b.N, b.layout) == (25, 23, ((9, 0.0, 0.3), (14, 0.3, 1.0)))
    assert list(b.offsets) == [0, 10, 25] and list(b.row_offsets) == [0, 9, 23]
    assert b.y.shape == (25,) and b.t.shape == (23,) and b.P.shape == (23, 25) and b.PD.shape == (23, 25)
    assert b.y[9] == b.y[10] == 0.3  # an interface appears once in each piece, exactly
    with pytest.raises(ValueError, match="breakpoints"):
        PiecewiseChebyshev([0.0, 0.5], 8)
    with pytest.raises(ValueError, match="breakpoints"):
        PiecewiseChebyshev([0.0, 0.6, 0.4, 1.0], 8)
    with pytest.raises(ValueError, match="n must"):
        PiecewiseChebyshev([0.0, 1.0], 3)
    with pytest.raises(ValueError, match="n must"):
        PiecewiseChebyshev([0.0, 0.5, 1.0], [8])


@pytest.mark.parametrize(("bp", "n"), LAYOUTS)
def test_basis_quadrature_exact_for_polynomials(bp, n) -> None:
    """int_0^1 y^k dy = 1/(k + 1) for k up to the smallest degree (Clenshaw--Curtis is exact there)."""
    b = PiecewiseChebyshev(bp, n)
    kmax = min(p.n for p in b.pieces)
    for k in range(kmax + 1):
        assert b.quadrature_weights @ b.y**k == pytest.approx(1.0 / (k + 1), rel=1e-14), k


@pytest.mark.parametrize(("bp", "n"), LAYOUTS)
def test_basis_polynomials_exact(bp, n) -> None:
    """A polynomial of the smallest degree is interpolated, differentiated, resampled at the
    collocation points and integrated to the end exactly (to round-off)."""
    b = PiecewiseChebyshev(bp, n)
    p, dp, ip = _poly(min(q.n for q in b.pieces))
    v = p(b.y)
    yy = np.concatenate([np.linspace(0.0, 1.0, 41), bp, [0.3 + 1e-15, 1e-300]])
    assert np.max(np.abs(b.evaluate(v, yy) - p(yy))) < 1e-14
    assert np.max(np.abs(b.diff(v) - dp(b.y))) < 1e-11
    assert np.max(np.abs(b.P @ v - p(b.t))) < 1e-14
    assert np.max(np.abs(b.PD @ v - dp(b.t))) < 1e-11
    got = b.integral_to_end(v)
    assert np.max(np.abs(got - (ip(1.0) - ip(b.y)))) < 1e-14
    assert got[-1] == 0.0
    # the coefficients of each piece reproduce its values
    for piece, c in zip(b.pieces, b.coefficients(v), strict=True):
        t = (2 * piece.y - piece.y0 - piece.y1) / (piece.y1 - piece.y0)
        assert np.max(np.abs(np.polynomial.chebyshev.chebval(t, c) - p(piece.y))) < 1e-14


def test_basis_transfer_and_refine() -> None:
    src = PiecewiseChebyshev([0.0, 0.2, 0.7, 1.0], [12, 20, 9])
    dst = PiecewiseChebyshev([0.0, 0.5, 0.9, 0.95, 1.0], [7, 30, 11, 5])
    T = src.transfer_matrix(dst)
    v = np.random.default_rng(1).standard_normal(src.S)
    assert T.shape == (dst.S, src.S) and not T.flags.writeable
    assert np.max(np.abs(T @ v - src.evaluate(v, dst.y))) <= 1e-13 * np.max(np.abs(v))
    p, _, _ = _poly(9)
    assert np.max(np.abs(T @ p(src.y) - p(dst.y))) < 1e-13
    fine = src.refined(1.5, [True, False, True])
    assert [q.n for q in fine.pieces] == [18, 20, 14] and np.array_equal(fine.breakpoints, src.breakpoints)


def _transfer_by_interp_matrix(src: PiecewiseChebyshev, dst: PiecewiseChebyshev) -> np.ndarray:
    """The transfer matrix as it was built before issue 23: ``interp_matrix`` of every source
    piece at the target nodes that fall in it (its right end in the next piece, 1 in the last)."""
    y = dst.y
    idx = np.clip(np.searchsorted(src.breakpoints, y, side="right") - 1, 0, len(src.pieces) - 1)
    T = np.zeros((y.size, src.S))
    for j, p in enumerate(src.pieces):
        sel = np.flatnonzero(idx == j)
        if sel.size:
            T[sel, src.offsets[j] : src.offsets[j + 1]] = cb.interp_matrix(p.n, y[sel], p.y0, p.y1)
    return T


@pytest.mark.parametrize("k_src", range(len(LAYOUTS)))
@pytest.mark.parametrize("k_dst", range(len(LAYOUTS)))
def test_transfer_matrix_is_the_per_piece_interp_matrix(k_src: int, k_dst: int) -> None:
    """The cached transfer (nodes and weights reused, one call per source piece) is the old
    per-piece ``interp_matrix`` assembly bit for bit, shared breakpoints and equal layouts
    included (exact unit rows where a target node is a source node)."""
    src, dst = PiecewiseChebyshev(*LAYOUTS[k_src]), PiecewiseChebyshev(*LAYOUTS[k_dst])
    T = src.transfer_matrix(dst)
    assert np.array_equal(T, _transfer_by_interp_matrix(src, dst))
    if k_src == k_dst:  # every target node is a source node: unit rows (an interface's from the right piece)
        assert np.all((T == 0.0) | (T == 1.0)) and np.all(T.sum(axis=1) == 1.0)
        assert np.array_equal(T @ src.y, dst.y)


def test_quadrature_and_resampling_shared_per_degree() -> None:
    """Weights per piece are ``clenshaw_curtis_weights(n, y0, y1)`` bit for bit (one reference
    vector per degree, scaled); layouts with the same degrees share one resampling matrix,
    the block-diagonal of ``interp_matrix`` to the first-kind points."""
    a = PiecewiseChebyshev([0.0, 0.3, 1.0], [9, 14])
    b = PiecewiseChebyshev([0.0, 0.55, 1.0], [9, 14])
    for basis in (a, b):
        ref = np.concatenate([cb.clenshaw_curtis_weights(p.n, p.y0, p.y1) for p in basis.pieces])
        assert np.array_equal(basis.quadrature_weights, ref)
    assert a.P is b.P and not a.P.flags.writeable
    P = np.zeros((a.N, a.S))
    for j, p in enumerate(a.pieces):
        P[a.row_offsets[j] : a.row_offsets[j + 1], a.offsets[j] : a.offsets[j + 1]] = cb.interp_matrix(
            p.n, cb.cheb_points_first_kind(p.n))
    assert np.array_equal(a.P, P)
    assert not np.array_equal(a.PD, b.PD)  # (differentiation scales with the widths)


# ---------------------------------------------------------------------------
# DepthMap
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_depth_map(coordinate: str, z_top: float) -> None:
    H = 3.0
    m = DepthMap(H, z_top, coordinate)
    y = np.linspace(0.0, 1.0, 21)
    z = m.z_of_y(y)
    assert abs(z[0]) <= 1e-15 and z[-1] == pytest.approx(H, rel=1e-15)
    assert np.allclose(m.y_of_z(z), y, rtol=0, atol=1e-14)
    # z(y) is a polynomial (degree 1 or 2), so spectral differentiation of it is exact: the metric
    b = PiecewiseChebyshev([0.0, 0.4, 1.0], 6)
    assert np.max(np.abs(b.diff(m.z_of_y(b.y)) - m.dz_dy(b.y))) < 1e-13
    inside = y > 0 if z_top == 0 else slice(None)  # the linear map's z_y/sqrt(z) is infinite at z = 0
    assert np.allclose(m.dz_dy_rsq(y[inside]) * np.sqrt(z[inside] + z_top), m.dz_dy(y[inside]), rtol=1e-14, atol=0)
    if coordinate == "sqrt":
        assert np.all(m.dz_dy_rsq(y) == 2.0 * (math.sqrt(H + z_top) - math.sqrt(z_top)))  # finite at z = 0


def test_depth_map_validation() -> None:
    with pytest.raises(ValueError, match="coordinate"):
        DepthMap(1.0, 0.0, "log")
    for H, zt in ((0.0, 0.0), (math.inf, 0.0), (1.0, -0.1), (1.0, math.nan)):
        with pytest.raises(ValueError, match="H"):
            DepthMap(H, zt)
    assert DepthMap(2.0, 0.5) == DepthMap(2.0, 0.5, "sqrt") != DepthMap(2.0, 0.5, "linear")


# ---------------------------------------------------------------------------
# LayerGrid
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("bp", "n"), LAYOUTS)
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_grid_on_the_sqrt_map(bp, n, z_top: float) -> None:
    """On the sqrt map, x = sqrt(z + z_top) is linear in y: powers of x -- the z^(3/2)
    of the singular surface among them -- are integrated and interpolated exactly."""
    H = 2.0
    g = LayerGrid.build(bp, n, H, z_top)
    nmin = min(p.n for p in g.pieces)
    x = np.sqrt(g.z + z_top)
    s0, s1 = math.sqrt(z_top), math.sqrt(H + z_top)
    for k in range(nmin):  # integrand x^k z_y = 2 L x^(k + 1): degree k + 1 in y
        exact = 2.0 / (k + 2) * (s1 ** (k + 2) - s0 ** (k + 2))
        assert g.quadrature_weights @ x**k == pytest.approx(exact, rel=1e-14), k
    assert g.integrate_rsq(x**3) == pytest.approx(0.5 * (s1**4 - s0**4), rel=1e-14)  # int x^3/x dz = int 2 x^3 dx
    zz = np.linspace(0.0, H, 37)
    f = (g.z + z_top) ** 1.5
    assert np.max(np.abs(g.evaluate(f, zz) - (zz + z_top) ** 1.5)) < 1e-13
    got = g.integral_to_base(f)  # int_z^H (z' + z_top)^(3/2) dz'
    assert np.max(np.abs(got - 0.4 * (s1**5 - (g.z + z_top) ** 2.5))) < 1e-13
    assert np.max(np.abs(g.diff_y(f) - 1.5 * x * g.dz_dy)) < 1e-12  # d/dy x^3 = 3 x^2 L
    for arr in (g.z, g.z_t, g.zy_t, g.zy_rsq_t, g.dz_dy, g.quadrature_weights):
        assert not arr.flags.writeable  # shared by every mesh on the grid


def test_grid_linear_map_polynomials() -> None:
    H, k = 1.7, 9
    g = LayerGrid.build([0.0, 0.35, 1.0], [10, 12], H, 0.25, "linear")
    assert g.quadrature_weights @ g.z**k == pytest.approx(H ** (k + 1) / (k + 1), rel=1e-14)
    zz = np.linspace(0.0, H, 23)
    assert np.max(np.abs(g.evaluate(g.z**k, zz) - zz**k)) < 1e-13
    assert np.array_equal(g.z_t, H * g.t)


# ---------------------------------------------------------------------------
# meshes on a shared grid
# ---------------------------------------------------------------------------
def _problem(a: float = 1.0, H: float = 2.0, surface: RobinBC = NEUMANN) -> FluidityProblem:
    return FluidityProblem(a=a, b=1.0, H=H, z_top=0.0, surface=surface, base=DIRICHLET)


def test_meshes_share_their_grid() -> None:
    m = Mesh(_problem(), [0.0, 0.3, 1.0], [10, 14])
    same_geometry = m.with_problem(_problem(a=3.0, surface=RobinBC(0.5)))
    assert same_geometry.grid is m.grid and same_geometry.z is m.z
    other_H = m.with_problem(_problem(H=5.0))
    assert other_H.grid is not m.grid and other_H.grid.basis is m.grid.basis
    assert other_H.z[-1] == pytest.approx(5.0, rel=1e-15)
    fresh = Mesh(_problem(H=5.0), [0.0, 0.3, 1.0], [10, 14])
    for name in ("z", "z_t", "zy_t", "zy_rsq_t", "quadrature_weights"):
        assert np.array_equal(getattr(fresh, name), getattr(other_H, name)), name
    assert np.array_equal(constraint_rows(fresh), constraint_rows(other_H))
    assert np.array_equal(system_matrix(fresh, fresh.zy_t), system_matrix(other_H, other_H.zy_t))
    assert Mesh.on_grid(_problem(a=2.0), m.grid).grid is m.grid
    with pytest.raises(ValueError, match="the grid maps"):
        Mesh.on_grid(_problem(H=3.0), m.grid)


def test_block_operators_are_the_block_diagonals_of_the_pieces() -> None:
    """P and PD over a layout equal scipy's block_diag of the pieces' own matrices, bit for bit."""
    import scipy.linalg as sla

    pw = PiecewiseChebyshev([0.0, 0.3, 0.45, 1.0], [12, 20, 9])
    assert np.array_equal(pw.P, sla.block_diag(*[p.P for p in pw.pieces]))
    assert np.array_equal(pw.PD, sla.block_diag(*[p.PD for p in pw.pieces]))
    assert pw.P.shape == (sum(p.n for p in pw.pieces), pw.S) and not pw.P.flags.writeable
