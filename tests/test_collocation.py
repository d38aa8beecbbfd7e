"""Direct tests of ngf_spectral.spectral.collocation.Mesh against closed forms.

Quadrature and integrals are checked on polynomials (exact) and on smooth
non-polynomial functions (spectral accuracy), on one piece and on several
pieces, for both coordinates; interpolation against the function itself; the
constraint rows against functions with known boundary values and derivatives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.solvers.collocated import constraint_rows, elimination, mass_matrix, system_matrix
from ngf_spectral.spectral.collocation import Mesh, build_mesh, layer_breakpoints

BREAKPOINTS = ([0.0, 1.0], [0.0, 0.3, 1.0], [0.0, 0.1, 0.45, 0.7, 1.0])


def problem(H: float = 2.0, z_top: float = 0.0, surface: RobinBC = NEUMANN,
            base: RobinBC = DIRICHLET, a: float = 1.0) -> FluidityProblem:
    return FluidityProblem(a=a, b=1.0, H=H, z_top=z_top, surface=surface, base=base)


def mesh(bp, n=16, coordinate="sqrt", **kw) -> Mesh:
    return Mesh(problem(**kw), bp, n, coordinate)


# ---------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_nodes_cover_layer(coordinate: str, z_top: float) -> None:
    m = mesh([0.0, 0.3, 1.0], 8, coordinate, z_top=z_top, H=3.0)
    # (on the sqrt map with z_top > 0, z = x^2 - z_top lands within an ulp of 0 and H)
    assert abs(m.z[0]) <= 1e-15 and m.z[-1] == pytest.approx(3.0, rel=1e-15)
    assert np.all(np.diff(m.z) >= 0)
    assert m.S == 18 and m.size == 36 and m.N == 16
    y = np.linspace(0, 1, 11)
    assert np.allclose(m.y_of_z(m.z_of_y(y)), y, rtol=0, atol=1e-14)
    if coordinate == "sqrt":
        # sqrt(z + z_top) is linear in y
        x = np.sqrt(m.z + z_top)
        assert np.allclose(x, math.sqrt(z_top) + (math.sqrt(3.0 + z_top) - math.sqrt(z_top)) * m.y,
                           rtol=0, atol=1e-14)


def test_mesh_validation() -> None:
    p = problem()
    with pytest.raises(ValueError, match="breakpoints"):
        Mesh(p, [0.0, 0.5], 8)
    with pytest.raises(ValueError, match="breakpoints"):
        Mesh(p, [0.0, 0.6, 0.4, 1.0], 8)
    with pytest.raises(ValueError, match="coordinate"):
        Mesh(p, [0.0, 1.0], 8, "log")
    with pytest.raises(ValueError, match="n must"):
        Mesh(p, [0.0, 1.0], 3)
    with pytest.raises(ValueError, match="n must"):
        Mesh(p, [0.0, 0.5, 1.0], [8])


# ---------------------------------------------------------------------------
# quadrature
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_quadrature_polynomials_exact(bp, z_top: float) -> None:
    """int_0^H z^k dz = H^(k+1)/(k+1): exact for k <= n on the linear map and
    for 2k + 1 <= n on the sqrt map (z is quadratic in y, z_y linear); 1e-14."""
    H, n = 2.0, 16
    for coordinate, kmax in (("linear", n), ("sqrt", (n - 1) // 2)):
        m = mesh(bp, n, coordinate, H=H, z_top=z_top)
        for k in range(kmax + 1):
            exact = H ** (k + 1) / (k + 1)
            assert m.quadrature_weights @ m.z**k == pytest.approx(exact, rel=1e-14), (coordinate, k)


@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_quadrature_sqrt(bp, z_top: float) -> None:
    """int_0^H sqrt(z + z_top) dz = (2/3)((H + z_top)^(3/2) - z_top^(3/2)).

    Exact on the sqrt map (integrand 2 L x^2, a quadratic in y) even at
    z_top = 0; spectrally accurate on the linear map when z_top > 0."""
    H = 2.0
    exact = 2.0 / 3.0 * ((H + z_top) ** 1.5 - z_top**1.5)
    m = mesh(bp, 8, "sqrt", H=H, z_top=z_top)
    assert m.quadrature_weights @ np.sqrt(m.z + z_top) == pytest.approx(exact, rel=1e-14)
    if z_top > 0:
        m = mesh(bp, 32, "linear", H=H, z_top=z_top)
        assert m.quadrature_weights @ np.sqrt(m.z + z_top) == pytest.approx(exact, rel=1e-13)


@pytest.mark.parametrize("bp", BREAKPOINTS)
def test_quadrature_spectral(bp) -> None:
    """int_0^H cos(3 z) e^(-z) dz against the closed form, error falls to round-off."""
    H = 2.0
    exact = (math.exp(-H) * (3 * math.sin(3 * H) - math.cos(3 * H)) + 1) / 10
    errs = []
    for n in (8, 16, 32):
        m = mesh(bp, n, "sqrt", H=H)
        errs.append(abs(m.quadrature_weights @ (np.cos(3 * m.z) * np.exp(-m.z)) - exact))
    assert errs[-1] < 1e-14
    assert errs[0] > errs[-1]


@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_integrate_rsq(bp, z_top: float) -> None:
    """int_0^H f/sqrt(z + z_top) dz for f = 1 and f = z (finite at z = 0 on the sqrt map)."""
    H = 2.0
    m = mesh(bp, 12, "sqrt", H=H, z_top=z_top)
    s0, s1 = math.sqrt(z_top), math.sqrt(H + z_top)
    assert m.integrate_rsq(np.ones(m.S)) == pytest.approx(2 * (s1 - s0), rel=1e-14)
    # int z/sqrt(z+c) = (2/3)(z+c)^(3/2) - 2c sqrt(z+c)
    exact = 2.0 / 3.0 * (s1**3 - s0**3) - 2 * z_top * (s1 - s0)
    assert m.integrate_rsq(m.z) == pytest.approx(exact, rel=1e-14)


# ---------------------------------------------------------------------------
# integral to the base
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
def test_integral_to_base(bp, coordinate: str) -> None:
    """int_z^H f dz' for f = z^2 (exact) and f = sin z (spectral), at every node."""
    H = 2.0
    m = mesh(bp, 24, coordinate, H=H, z_top=0.25)
    got = m.integral_to_base(m.z**2)
    assert np.max(np.abs(got - (H**3 - m.z**3) / 3)) < 1e-13
    got = m.integral_to_base(np.sin(m.z))
    assert np.max(np.abs(got - (np.cos(m.z) - math.cos(H)))) < 1e-13
    assert got[-1] == 0.0


# ---------------------------------------------------------------------------
# interpolation and transfer
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
def test_evaluate_reproduces_smooth_function(bp, coordinate: str) -> None:
    H = 2.0
    m = mesh(bp, 24, coordinate, H=H, z_top=0.0)

    def f(z):
        return np.cos(1.3 * z) * np.exp(0.4 * z)

    zz = np.linspace(0.0, H, 57)
    assert np.max(np.abs(m.evaluate(f(m.z), zz) - f(zz))) < 1e-12
    # also exactly at the breakpoints
    zb = m.z_of_y(np.asarray(bp))
    assert np.max(np.abs(m.evaluate(f(m.z), zb) - f(zb))) < 1e-13


def test_transfer_between_meshes() -> None:
    """[g; H w] from (f, f') moved to a mesh with other pieces and degrees, both coordinates."""
    H = 2.0
    src = mesh([0.0, 0.3, 1.0], 24, "sqrt", H=H)
    for dst in (mesh([0.0, 1.0], 17, "sqrt", H=H), mesh([0.0, 0.5, 0.8, 1.0], 10, "sqrt", H=H)):
        u = src.join(np.sin(src.z) + 2.0, np.cos(src.z))
        v = src.transfer(u, dst)
        g, w = dst.split(v)
        assert v.shape == (dst.size,)
        assert np.max(np.abs(g - (np.sin(dst.z) + 2.0))) < 1e-12
        assert np.max(np.abs(w - np.cos(dst.z))) < 1e-12


# ---------------------------------------------------------------------------
# constraints and operator rows
# ---------------------------------------------------------------------------
def _state(m: Mesh, f, df) -> np.ndarray:
    return m.join(f(m.z), df(m.z))


@pytest.mark.parametrize("bp", BREAKPOINTS)
@pytest.mark.parametrize(("ell_s", "ell_b"), [(math.inf, 0.0), (0.0, math.inf), (0.4, 1.7),
                                              (0.0, 0.0), (math.inf, math.inf)])
def test_constraint_rows(bp, ell_s: float, ell_b: float) -> None:
    """BC rows: alpha g + beta dg/dn with dg/dn = -g'(0) at the surface, +g'(H) at the base,
    (alpha, beta) = (1, ell)/(1 + ell); continuity rows vanish on a smooth function."""
    H = 1.5
    m = mesh(bp, 10, "sqrt", H=H, surface=RobinBC(ell_s), base=RobinBC(ell_b))
    C = constraint_rows(m)
    assert C.shape == (2 * len(bp) - 2, m.size)

    def f(z):
        return np.exp(0.7 * z) + 0.3 * z

    def df(z):
        return 0.7 * np.exp(0.7 * z) + 0.3

    r = C @ _state(m, f, df)

    def coef(ell):
        return (0.0, 1.0) if math.isinf(ell) else (1 / (1 + ell), ell / (1 + ell))

    (ags, bes), (agb, beb) = coef(ell_s), coef(ell_b)
    assert r[0] == pytest.approx(ags * f(0.0) - bes * df(0.0), abs=1e-13)
    assert r[-1] == pytest.approx(agb * f(H) + beb * df(H), abs=1e-13)
    assert np.max(np.abs(r[1:-1]), initial=0.0) < 1e-13

    # a function satisfying both conditions gives zero: the Robin eigenfunction
    # g = beta_s k cos(kz) + alpha_s sin(kz) meets the surface condition for any k
    k = 1.1
    r = C[0] @ _state(m, lambda z: bes * k * np.cos(k * z) + ags * np.sin(k * z),
                      lambda z: -bes * k * k * np.sin(k * z) + ags * k * np.cos(k * z))
    assert abs(r) < 1e-14
    # the elimination spans exactly the null space of the constraints
    E = elimination(m)
    assert E.shape == (m.size, m.size - C.shape[0])
    assert np.max(np.abs(C @ E)) < 1e-13
    assert np.linalg.matrix_rank(E) == E.shape[1]


@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
def test_system_rows_annihilate_solution(coordinate: str) -> None:
    """g = cos(k z), w = g' solves g'' + k^2 g = 0: the collocated rows vanish."""
    H, k = 1.7, 2.3
    m = mesh([0.0, 0.4, 1.0], 24, coordinate, H=H)
    u = _state(m, lambda z: np.cos(k * z), lambda z: -k * np.sin(k * z))
    rows = 2 * m.t.size
    # system_matrix takes the coefficient of g times the metric z_y
    res = system_matrix(m, k * k * m.zy_t)[:rows] @ u
    assert np.max(np.abs(res)) < 1e-11
    # with the mass matrix: (system - lam M) u = 0 for g'' + c g = lam g, c = k^2 + lam
    lam = 0.8
    res = (system_matrix(m, (k * k + lam) * m.zy_t)[:rows] - lam * mass_matrix(m)[:rows]) @ u
    assert np.max(np.abs(res)) < 1e-11


# ---------------------------------------------------------------------------
# layer-adapted breakpoints
# ---------------------------------------------------------------------------
def _problem_R(R: float) -> FluidityProblem:
    a = 2.0
    return problem(H=R * 0.5 * math.pi / math.sqrt(a), a=a)


@pytest.mark.parametrize("R", [0.5, 1.0, 3.0, 5.9])
def test_layer_breakpoints_one_piece(R: float) -> None:
    p = _problem_R(R)
    assert p.R == pytest.approx(R, rel=1e-14)
    assert np.array_equal(layer_breakpoints(p), [0.0, 1.0])
    assert len(build_mesh(p).pieces) == 1


@pytest.mark.parametrize("coordinate", ["sqrt", "linear"])
@pytest.mark.parametrize("R", [6.5, 100.0, 1000.0])
def test_layer_breakpoints_tall_layer(R: float, coordinate: str) -> None:
    bp = layer_breakpoints(_problem_R(R), coordinate)
    assert bp[0] == 0.0 and bp[-1] == 1.0
    assert np.all(np.diff(bp) > 0)
    assert bp.size > 2
    if R >= 100:
        assert bp.size >= 5  # pieces at both boundary layers
    Mesh(_problem_R(R), bp, 8, coordinate)  # a valid mesh


# ---------------------------------------------------------------------------
# a-priori layout and degrees (issue 11)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("R", [1e3, 3e3, 1e4, 1e5])
def test_base_piece_kept_at_large_R(R: float) -> None:
    """The thinnest base piece (depth 2 H/R, i.e. ~1/R in y) survives the merging
    of close breakpoints: its width in y is below 2/R (it was swallowed by a fixed
    1e-3 gap for R > 1e3, which made the last piece need degree ~180)."""
    from ngf_spectral.model.problem import scaled_problem

    bp = layer_breakpoints(scaled_problem(R))
    assert np.all(np.diff(bp) > 0) and bp[0] == 0.0 and bp[-1] == 1.0
    assert 0.25 / R < 1.0 - bp[-2] < 2.0 / R


@pytest.mark.parametrize("tol", [1e-6, 1e-10, 1e-12])
@pytest.mark.parametrize("R", [1.2, 2.5, 5.5, 8.0, 20.0, 30.0, 64.0, 181.0, 1e3, 3e3, 1e4])
def test_apriori_degrees_need_no_refinement(R: float, tol: float) -> None:
    """Newton on the a-priori mesh passes the happiness test at the first
    resolution (no trial resolutions) and meets tol against the solution at
    tol 1e-12 on a 1.5x finer mesh (independent resolution)."""
    from ngf_spectral.model.problem import scaled_problem
    from ngf_spectral.solvers.bvp import initial_state, solve_from
    from ngf_spectral.solvers.continuation import leading_order_guess
    from ngf_spectral.spectral.collocation import apriori_mesh

    p = scaled_problem(R)
    m = apriori_mesh(p, tol)
    st = solve_from(m, initial_state(m, leading_order_guess(p)), tol=tol)
    assert len(st.resolution_history) == 1, st.resolution_history
    fine = apriori_mesh(p, 1e-12).refined(1.5)
    ref = solve_from(fine, st.mesh.transfer(st.u, fine), tol=1e-12)
    g_err = float(np.max(np.abs(st.mesh.transfer(st.u, ref.mesh)[: ref.mesh.S] - ref.g))) / ref.max_g
    assert g_err <= 3 * tol  # measured <= 0.3 tol
    assert abs(st.first_moment() / ref.first_moment() - 1.0) <= tol


def test_apriori_resolution_grows_like_log_R() -> None:
    """Target 6 of issue 11: total degree O(log R) -- the same increment (at most
    50) per decade of R from 100 to 1e5, where a single piece would need ~R^(1/2)."""
    from ngf_spectral.model.problem import scaled_problem
    from ngf_spectral.spectral.collocation import apriori_mesh

    Ns = [apriori_mesh(scaled_problem(R), 1e-10).N for R in (100.0, 1e3, 1e4, 1e5)]
    steps = np.diff(Ns)
    assert np.all(steps <= 50) and np.all(steps > 0), Ns  # measured 44 per decade


def test_transfer_is_evaluate_y() -> None:
    """The cached transfer matrix reproduces barycentric evaluation node by node."""
    src = mesh([0.0, 0.2, 0.7, 1.0], [12, 20, 9], H=3.0)
    dst = mesh([0.0, 0.5, 0.9, 0.95, 1.0], [7, 30, 11, 5], H=3.0)
    rng = np.random.default_rng(3)
    u = rng.standard_normal(src.size)
    out = src.transfer(u, dst)
    ref = np.concatenate([src.evaluate_y(u[: src.S], dst.y), src.evaluate_y(u[src.S :], dst.y)])
    assert np.max(np.abs(out - ref)) <= 1e-13 * np.max(np.abs(u))
    assert np.array_equal(src.transfer(u, src.with_problem(src.problem)), u)
