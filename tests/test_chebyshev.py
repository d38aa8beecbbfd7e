"""Tests of ngf_spectral.spectral.chebyshev, each against an independent reference.

References used: numpy.polynomial (Chebyshev series with a domain, exact
derivatives and integrals, chebfit, chebpts1/chebpts2), closed forms
(sin/cos, arctan), direct products for barycentric weights, and hand-derived
values for the chopping rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Chebyshev
from numpy.polynomial import chebyshev as npcheb

from ngf_spectral.spectral import chebyshev as cb

EPS = np.finfo(float).eps
SETTINGS = settings(max_examples=40, deadline=None)


# ---------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------
@st.composite
def interval(draw: st.DrawFn) -> tuple[float, float]:
    a = draw(st.floats(-10.0, 10.0, allow_nan=False))
    width = draw(st.floats(0.05, 20.0, allow_nan=False))
    return a, a + width


@st.composite
def poly_on_interval(draw: st.DrawFn, max_n: int = 64) -> tuple[int, float, float, Chebyshev]:
    """(n, a, b, p) with p a random polynomial of degree <= n on [a, b]."""
    n = draw(st.integers(2, max_n))
    a, b = draw(interval())
    deg = draw(st.integers(0, n))
    seed = draw(st.integers(0, 2**32 - 1))
    coef = np.random.default_rng(seed).uniform(-1.0, 1.0, deg + 1)
    return n, a, b, Chebyshev(coef, domain=[a, b])


def rel_err(approx: np.ndarray, exact: np.ndarray, scale: float | None = None) -> float:
    s = np.max(np.abs(exact)) if scale is None else scale
    return float(np.max(np.abs(approx - exact)) / max(s, np.finfo(float).tiny))


def sample_noise(p: Chebyshev, x: np.ndarray) -> float:
    """Size of the rounding already present in the samples ``p(x_j)``.

    Two sources: rounding of the values (eps |p|) and rounding of the mapped
    nodes themselves (eps |x| on an offset interval such as [5, 5.05], which
    moves the samples by eps |x| |p'|).  No operator can undo this; a narrow
    interval far from 0 magnifies the second term by max|x| / (b - a).
    """
    return float(EPS * (np.abs(p(x)).max() + np.abs(x).max() * np.abs(p.deriv(1)(x)).max()))


def fitted_slope(ns: np.ndarray, errs: np.ndarray, floor: float) -> float:
    """Least-squares slope of log(err) vs n over the pre-roundoff range (err > floor)."""
    keep = errs > floor
    assert keep.sum() >= 5, "not enough pre-roundoff samples to fit a slope"
    return float(np.polyfit(ns[keep], np.log(errs[keep]), 1)[0])


# ---------------------------------------------------------------------------
# points and weights
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 8, 17, 64])
def test_second_kind_points_match_numpy_and_are_symmetric(n: int) -> None:
    x = cb.cheb_points(n)
    np.testing.assert_allclose(x, npcheb.chebpts2(n + 1), rtol=0, atol=4 * EPS)
    assert np.all(np.diff(x) > 0)
    assert x[0] == -1.0 and x[-1] == 1.0
    np.testing.assert_array_equal(x, -x[::-1])  # exact symmetry from the sine formula
    if n % 2 == 0:
        assert x[n // 2] == 0.0


@pytest.mark.parametrize("m", [1, 2, 5, 16])
def test_first_kind_points_match_numpy(m: int) -> None:
    x = cb.cheb_points_first_kind(m)
    np.testing.assert_allclose(x, npcheb.chebpts1(m), rtol=0, atol=4 * EPS)
    np.testing.assert_array_equal(x, -x[::-1])
    y = cb.cheb_points_first_kind(m, 2.0, 5.0)
    assert np.all((y > 2.0) & (y < 5.0))
    assert np.all(np.diff(y) > 0)


def test_mapped_points_hit_end_points_exactly() -> None:
    x = cb.cheb_points(33, 0.1, 0.7)
    assert x[0] == 0.1 and x[-1] == 0.7
    np.testing.assert_allclose(x, 0.4 + 0.3 * npcheb.chebpts2(34), rtol=0, atol=4 * EPS)


@pytest.mark.parametrize("n", [1, 2, 5, 12, 20])
def test_barycentric_weights_proportional_to_true_weights(n: int) -> None:
    x = npcheb.chebpts2(n + 1)
    diffs = x[:, None] - x[None, :]
    np.fill_diagonal(diffs, 1.0)
    true = 1.0 / np.prod(diffs, axis=1)
    w = cb.barycentric_weights(n)
    np.testing.assert_allclose(true, (-1) ** n * 2.0 ** (n - 1) / n * w, rtol=1e-12)
    assert w[0] == 0.5 and abs(w[-1]) == 0.5


# ---------------------------------------------------------------------------
# exactness on polynomials (hypothesis)
# ---------------------------------------------------------------------------
@SETTINGS
@given(poly_on_interval())
def test_diff_matrices_exact_on_polynomials(case: tuple[int, float, float, Chebyshev]) -> None:
    n, a, b, p = case
    x = cb.cheb_points(n, a, b)
    d1, d2 = cb.diff_matrices(n, a, b, order=2)
    np.testing.assert_array_equal(cb.diff_matrix(n, a, b), d1)
    f = p(x)
    noise = sample_noise(p, x)
    for d, k in ((d1, 1), (d2, 2)):
        exact = p.deriv(k)(x)
        # 1e-11 relative to max|p^(k)|, plus the sample rounding amplified by
        # ||D_k||_inf (~ n^2k (2/(b-a))^k), which dominates when p^(k) is small
        # compared with p (e.g. p'' = 0) or on a narrow offset interval.
        amplified = 16 * np.abs(d).sum(axis=1).max() * noise
        assert np.abs(d @ f - exact).max() <= 1e-11 * np.abs(exact).max() + amplified


@SETTINGS
@given(poly_on_interval())
def test_clenshaw_curtis_exact_on_polynomials(case: tuple[int, float, float, Chebyshev]) -> None:
    n, a, b, p = case
    x = cb.cheb_points(n, a, b)
    w = cb.clenshaw_curtis_weights(n, a, b)
    exact = p.integ(lbnd=a)(b)
    scale = (b - a) * np.abs(p(x)).max()
    assert abs(w @ p(x) - exact) <= 1e-12 * scale + 16 * (b - a) * sample_noise(p, x)
    assert np.all(w > 0)


@SETTINGS
@given(poly_on_interval())
def test_integration_matrix_exact_on_polynomials(case: tuple[int, float, float, Chebyshev]) -> None:
    n, a, b, p = case
    x = cb.cheb_points(n, a, b)
    q = cb.integration_matrix(n, a, b)
    f = p(x)
    anti = p.integ(lbnd=a)
    tol = 1e-12 * (b - a) * np.abs(f).max() + 16 * (b - a) * sample_noise(p, x)
    assert np.abs(q @ f - anti(x)).max() <= tol
    # The integral from x to b, as used for v(z) = int_z^H gamma_dot dz'.
    assert np.abs((q[-1] - q) @ f - (anti(b) - anti(x))).max() <= tol


@SETTINGS
@given(poly_on_interval(), st.integers(1, 70), st.integers(0, 2**32 - 1))
def test_interpolation_exact_on_polynomials(
    case: tuple[int, float, float, Chebyshev], m: int, seed: int
) -> None:
    n, a, b, p = case
    x = cb.cheb_points(n, a, b)
    f = p(x)
    # the Lebesgue constant (< 4 for n <= 64) times the sample and target-point rounding
    tol = 1e-12 * np.abs(f).max() + 16 * sample_noise(p, x)
    pts = np.random.default_rng(seed).uniform(a, b, 25)
    assert np.abs(cb.bary_interp(f, pts, a, b) - p(pts)).max() <= tol
    # second-kind -> first-kind resampling (rectangular collocation)
    y = cb.cheb_points_first_kind(m, a, b)
    assert np.abs(cb.interp_matrix(n, y, a, b) @ f - p(y)).max() <= tol


# ---------------------------------------------------------------------------
# specific properties of the matrices
# ---------------------------------------------------------------------------
def test_n1_matrices_by_hand() -> None:
    # p(x) = f0 (1 - x)/2 + f1 (1 + x)/2 on [-1, 1]: p' = (f1 - f0)/2, p'' = 0.
    np.testing.assert_array_equal(cb.diff_matrix(1), [[-0.5, 0.5], [-0.5, 0.5]])
    np.testing.assert_array_equal(cb.diff_matrices(1, order=2)[1], np.zeros((2, 2)))
    np.testing.assert_array_equal(cb.clenshaw_curtis_weights(1, 0.0, 3.0), [1.5, 1.5])
    np.testing.assert_allclose(cb.integration_matrix(1, 0.0, 2.0), [[0, 0], [1, 1]], atol=1e-15)


@pytest.mark.parametrize("n", [5, 16, 128])
def test_diff_matrix_structure(n: int) -> None:
    d1, d2, d3 = cb.diff_matrices(n, order=3)
    ones = np.ones(n + 1)
    for d in (d1, d2, d3):
        assert np.abs(d @ ones).max() <= 1e-12 * np.abs(d).max()
    # centro-(anti)symmetry D_k[n-i, n-j] = (-1)^k D_k[i, j] of the symmetric grid
    np.testing.assert_allclose(d1[::-1, ::-1], -d1, rtol=1e-13, atol=1e-13 * np.abs(d1).max())
    np.testing.assert_allclose(d2[::-1, ::-1], d2, rtol=1e-13, atol=1e-13 * np.abs(d2).max())
    # classical corner entries (2 n^2 + 1)/6 and the second-derivative relation
    assert d1[-1, -1] == pytest.approx((2 * n * n + 1) / 6, rel=1e-12)
    x = cb.cheb_points(n)
    # D3 amplifies rounding by ~n^6: the honest bound is n^6 eps.
    assert rel_err(d3 @ x**3, 6 * ones) < n**6 * EPS


def test_higher_order_matches_powers_of_d1() -> None:
    d1, d2, d3 = cb.diff_matrices(12, 0.0, 2.0, order=3)
    np.testing.assert_allclose(d2, d1 @ d1, atol=1e-10 * np.abs(d2).max())
    np.testing.assert_allclose(d3, d1 @ d1 @ d1, atol=1e-10 * np.abs(d3).max())


def test_integration_matrix_rows_and_cc_consistency() -> None:
    n = 40
    q = cb.integration_matrix(n, 1.0, 4.0)
    np.testing.assert_array_equal(q[0], np.zeros(n + 1))
    np.testing.assert_allclose(q[-1], cb.clenshaw_curtis_weights(n, 1.0, 4.0), atol=1e-15)
    # D Q f = f for deg f <= n - 1 (not n: the degree n + 1 integral is only
    # sampled, and D differentiates its degree-n interpolant).
    d = cb.diff_matrix(n, 1.0, 4.0)
    t = cb.cheb_points(n)
    basis = np.cos(np.arange(n)[None, :] * np.arccos(t)[:, None])  # T_0..T_{n-1}
    np.testing.assert_allclose(d @ q @ basis, basis, atol=1e-11)
    t_n = np.cos(n * np.arccos(t))
    assert np.abs(d @ q @ t_n - t_n).max() > 1e-3


def test_cc_weights_known_values() -> None:
    # n = 2 on [-1, 1] is Simpson's rule; n = 4: weights 1/15, 8/15, 4/5, 8/15, 1/15.
    np.testing.assert_allclose(cb.clenshaw_curtis_weights(2), [1 / 3, 4 / 3, 1 / 3], atol=1e-15)
    np.testing.assert_allclose(
        cb.clenshaw_curtis_weights(4), [1 / 15, 8 / 15, 4 / 5, 8 / 15, 1 / 15], atol=1e-15
    )


# ---------------------------------------------------------------------------
# accuracy at high resolution
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("n", [128, 256, 512])
def test_d1_d2_accuracy_high_n(n: int) -> None:
    d1, d2 = cb.diff_matrices(n)
    x = cb.cheb_points(n)
    # sin: D1 error must stay at the conditioning level n^2 eps ~ 6e-11 (n = 512);
    # stated tolerance 1e-10.  D2 amplifies the O(eps) data error by ~n^4/3,
    # so the honest bound is n^4 eps (1.5e-5 at n = 512).
    assert rel_err(d1 @ np.sin(x), np.cos(x), 1.0) <= 1e-10
    assert rel_err(d2 @ np.sin(x), -np.sin(x), 1.0) <= n**4 * EPS
    # a random degree n - 12 polynomial (degree 500 at n = 512): relative to
    # max|p'|, max|p''|; stated tolerance 1e-10 for both.
    rng = np.random.default_rng(n)
    c = rng.standard_normal(n - 11) * np.exp(-np.arange(n - 11) / (n / 5))
    p, dp, d2p = (npcheb.chebval(x, npcheb.chebder(c, k)) for k in (0, 1, 2))
    assert rel_err(d1 @ p, dp) <= 1e-10
    assert rel_err(d2 @ p, d2p) <= 1e-10


def test_d1_n512_beats_naive_construction() -> None:
    """The sine-difference / negative-sum matrix is far more accurate than the
    textbook formula with naive differences and closed-form diagonal."""
    n = 512
    x = cb.cheb_points(n)
    w = cb.barycentric_weights(n)
    dx = x[:, None] - x[None, :]
    np.fill_diagonal(dx, 1.0)
    naive = (w[None, :] / w[:, None]) / dx
    t = x[1:-1]
    diag = np.concatenate([[-(2 * n * n + 1) / 6], -t / (2 * (1 - t**2)), [(2 * n * n + 1) / 6]])
    np.fill_diagonal(naive, diag)
    err_naive = rel_err(naive @ np.sin(x), np.cos(x), 1.0)
    err_stable = rel_err(cb.diff_matrix(n) @ np.sin(x), np.cos(x), 1.0)
    assert err_stable < err_naive / 100


# ---------------------------------------------------------------------------
# spectral convergence
# ---------------------------------------------------------------------------
RHO_RUNGE4 = 0.5 + math.sqrt(1.25)  # poles of 1/(1 + 4 t^2) at t = +-i/2


def _runge4(t: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + 4.0 * t**2)


def test_interpolation_convergence_rate_matches_bernstein_ellipse() -> None:
    # on a mapped interval [0, 3]: the rate depends only on the reference variable
    a, b = 0.0, 3.0
    xf = np.linspace(a, b, 1001)
    g = lambda x: _runge4((2 * x - a - b) / (b - a))  # noqa: E731
    ns = np.arange(4, 81, 2)  # even n: the function is even
    errs = np.array(
        [np.abs(cb.bary_interp(g(cb.cheb_points(n, a, b)), xf, a, b) - g(xf)).max() for n in ns]
    )
    slope = fitted_slope(ns, errs, 1e-13)
    expected = -math.log(RHO_RUNGE4)
    assert 0.75 * abs(expected) <= -slope <= 1.25 * abs(expected), (slope, expected)


def test_derivative_convergence_rate() -> None:
    ns = np.arange(6, 81, 2)
    errs = []
    for n in ns:
        x = cb.cheb_points(n)
        exact = -8 * x / (1 + 4 * x**2) ** 2
        errs.append(np.abs(cb.diff_matrix(n) @ _runge4(x) - exact).max())
    slope = fitted_slope(ns, np.array(errs), 1e-11)
    # the algebraic prefactor (~n) of the derivative error slows the fitted rate
    # slightly; same 25% window as for interpolation.
    expected = -math.log(RHO_RUNGE4)
    assert 0.75 * abs(expected) <= -slope <= 1.25 * abs(expected), (slope, expected)


def test_clenshaw_curtis_convergence() -> None:
    ns = np.arange(4, 81, 2)
    exact = math.atan(2.0)  # int_{-1}^{1} dt/(1 + 4 t^2)
    errs = np.array(
        [abs(cb.clenshaw_curtis_weights(n) @ _runge4(cb.cheb_points(n)) - exact) for n in ns]
    )
    slope = fitted_slope(ns, errs, 1e-13)
    # CC converges at least like rho^-n (faster, up to rho^-2n, before the "kink").
    assert slope <= -0.75 * math.log(RHO_RUNGE4), slope


def test_entire_function_converges_superexponentially() -> None:
    # exp(sin 3x) is entire: the error decays faster than any rho^-n; over the
    # pre-roundoff range the fitted slope is far steeper than for the Runge case.
    xf = np.linspace(-1, 1, 1001)
    ns = np.arange(4, 61, 2)
    f = lambda x: np.exp(np.sin(3 * x))  # noqa: E731
    errs = np.array([np.abs(cb.bary_interp(f(cb.cheb_points(n)), xf) - f(xf)).max() for n in ns])
    assert fitted_slope(ns, errs, 1e-13) < -0.6


# ---------------------------------------------------------------------------
# transforms, evaluation
# ---------------------------------------------------------------------------
@SETTINGS
@given(st.integers(1, 100), st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_vals_coeffs_roundtrip(n: int, m: int, seed: int) -> None:
    v = np.random.default_rng(seed).standard_normal((n + 1, m))
    np.testing.assert_allclose(cb.coeffs2vals(cb.vals2coeffs(v)), v, rtol=0, atol=2e-14)
    np.testing.assert_allclose(cb.vals2coeffs(cb.coeffs2vals(v)), v, rtol=0, atol=2e-14)
    # columns are independent transforms
    np.testing.assert_allclose(cb.vals2coeffs(v)[:, 0], cb.vals2coeffs(v[:, 0]), atol=1e-15)


@pytest.mark.parametrize("n", [1, 4, 31, 64])
def test_vals2coeffs_matches_chebfit(n: int) -> None:
    x = cb.cheb_points(n)
    f = np.column_stack([np.exp(x), np.cos(7 * x)])
    np.testing.assert_allclose(cb.vals2coeffs(f), npcheb.chebfit(x, f, n), atol=1e-13)


def test_coeffs2vals_matches_chebval_and_unit_series() -> None:
    rng = np.random.default_rng(7)
    c = rng.standard_normal(41)
    x = cb.cheb_points(40)
    np.testing.assert_allclose(cb.coeffs2vals(c), npcheb.chebval(x, c), atol=1e-13)
    # values of T_k are mapped to the unit vector e_k
    k = 13
    np.testing.assert_allclose(cb.vals2coeffs(np.cos(k * np.arccos(x))), np.eye(41)[k], atol=1e-14)


def test_cheb_eval_against_numpy() -> None:
    rng = np.random.default_rng(3)
    c = rng.standard_normal((20, 2))
    x = rng.uniform(2.0, 5.0, (4, 3))
    out = cb.cheb_eval(c, x, 2.0, 5.0)
    assert out.shape == (4, 3, 2)
    t = (2 * x - 7.0) / 3.0
    for j in range(2):
        np.testing.assert_allclose(out[..., j], npcheb.chebval(t, c[:, j]), atol=1e-13)
    assert cb.cheb_eval([1.0, 2.0, 3.0], 0.5) == pytest.approx(npcheb.chebval(0.5, [1, 2, 3]))
    # consistency with the grid transform
    v = cb.coeffs2vals(c)
    np.testing.assert_allclose(cb.cheb_eval(c, cb.cheb_points(19)), v, atol=1e-13)


def test_interpolation_at_nodes_is_exact() -> None:
    n = 30
    x = cb.cheb_points(n, -2.0, 1.0)
    p = cb.interp_matrix(n, x[[0, 7, 30]], -2.0, 1.0)
    np.testing.assert_array_equal(p, np.eye(n + 1)[[0, 7, 30]])
    f = np.column_stack([np.sin(x), np.cos(x)])
    out = cb.bary_interp(f, np.array([x[3], 0.123456]), -2.0, 1.0)
    np.testing.assert_array_equal(out[0], f[3])
    np.testing.assert_allclose(out[1], [np.sin(0.123456), np.cos(0.123456)], atol=1e-14)
    # within denormal distance of the middle node 0: no overflow, unit row
    np.testing.assert_array_equal(cb.interp_matrix(4, [5e-324]), [[0, 0, 1, 0, 0]])
    # rows of any interpolation matrix sum to 1 (constants are reproduced)
    q = cb.interp_matrix(n, np.linspace(-2, 1, 17), -2.0, 1.0)
    np.testing.assert_allclose(q.sum(axis=1), 1.0, atol=1e-14)


# ---------------------------------------------------------------------------
# tails and chopping
# ---------------------------------------------------------------------------
def test_chebyshev_tail() -> None:
    c = 10.0 ** -np.arange(16.0)  # tail = last 3 (16 // 8 = 2 < 3) -> max is 1e-13
    assert cb.chebyshev_tail(c) == pytest.approx(1e-13)
    assert cb.chebyshev_tail(np.zeros(10)) == 0.0
    c2 = np.column_stack([c, np.ones(16)])  # second column is unresolved
    assert cb.chebyshev_tail(c2) == 1.0
    assert cb.chebyshev_tail(-2.0 * c) == pytest.approx(1e-13)


def test_standard_chop_geometric_series_by_hand() -> None:
    r"""c_k = 10^-k, k = 1..50 (1-based j = k):  envelope e_j = 10^-(j-1).

    Step 2: e_{j2}/e_j >= 0 exceeds r_j = 3 (1 - log e_j / log eps) once
    r_j < e_{j2}/e_j ~ 10^-(j2 - j) (tiny), i.e. essentially once e_j < eps,
    10^-(j-1) < 2.2e-16  ->  j = 17, j2 = round(26.25) = 26.
    Step 3: tol^(7/6) = 10^-18.26; e_j >= that for j <= 19, so j3 = 19 < 26 and
    the search runs over j = 1..20 with e_20 := 10^-18.26.  The biased log
    envelope -(j-1) + 5.218 (j-1)/19 decreases to -13.06 at j = 19 and is
    -18.26 + 5.218 = -13.04 at j = 20, so the minimiser is d = 19 and
    cutoff = d - 1 = 18.
    """
    assert cb.standard_chop(10.0 ** -np.arange(1.0, 51.0)) == 18


def test_standard_chop_documented_chebfun_examples() -> None:
    # The examples in the header of Chebfun's standardChop.m (an independent
    # implementation); cos(k^2) is a deterministic "random" perturbation.
    c = 10.0 ** -np.arange(1.0, 51.0)
    noise = np.cos(np.arange(1.0, 51.0) ** 2)
    assert cb.standard_chop(c + 1e-16 * noise) == 15
    assert cb.standard_chop(c + 1e-13 * noise) == 13
    assert cb.standard_chop(c + 1e-10 * noise) == 50  # noise above tol^(2/3): unhappy
    assert cb.standard_chop(c + 1e-10 * noise, 1e-10) == 10


def test_standard_chop_exp() -> None:
    """exp(t) = I_0(1) + 2 sum I_k(1) T_k(t), and 2 I_k(1) ~ 2^(1-k)/k!:
    k = 14 -> 1.4e-15, k = 15 -> 4.7e-17 < eps * max|c| (max|c| = I_0(1) = 1.27),
    so the plateau starts at k ~ 15 and about 15 coefficients (k = 0..14) are kept."""
    c = cb.vals2coeffs(np.exp(cb.cheb_points(128)))
    cutoff = cb.standard_chop(c)
    assert 14 <= cutoff <= 17
    happy, cut2, tail = cb.is_happy(c)
    assert happy and cut2 == cutoff and tail < 1e-15


def test_standard_chop_resolved_and_unresolved() -> None:
    c = cb.vals2coeffs(np.exp(np.sin(3 * cb.cheb_points(128))))
    happy, cutoff, tail = cb.is_happy(c)
    assert happy and cutoff < 64 and tail < 1e-14
    # sin(200x) needs ~200 coefficients: 33 is hopelessly under-resolved
    under = cb.vals2coeffs(np.sin(200 * cb.cheb_points(32)))
    happy, cutoff, tail = cb.is_happy(under)
    assert not happy and cutoff == 33 and tail > 0.1


@pytest.mark.parametrize(
    "f",
    [
        np.exp,
        lambda x: np.exp(np.sin(3 * x)),
        lambda x: 1 / (1 + 4 * x**2),
        lambda x: np.cos(20 * x),
    ],
)
def test_looser_tolerance_never_keeps_more(f) -> None:
    c = cb.vals2coeffs(f(cb.cheb_points(128)))
    cuts = [cb.standard_chop(c, tol) for tol in (1e-14, 1e-10, 1e-6)]
    assert cuts[0] < 129 and cuts[0] >= cuts[1] >= cuts[2]


@pytest.mark.parametrize("tol", [1e-14, 1e-10, 1e-6])
def test_chopped_series_meets_tail_estimate(tol: float) -> None:
    # a-posteriori check: the truncated series approximates f to ~ the tail size
    x = cb.cheb_points(128)
    f = lambda t: np.exp(np.sin(3 * t)) / (1 + t**2)  # noqa: E731
    c = cb.vals2coeffs(f(x))
    happy, cutoff, tail = cb.is_happy(c, tol)
    assert happy
    xf = np.linspace(-1, 1, 501)
    err = np.abs(cb.cheb_eval(c[:cutoff], xf) - f(xf)).max() / np.abs(c).max()
    assert err <= 20 * max(tail, EPS)
    assert tail <= tol ** (1 / 3)  # standardChop never chops above tol^(1/3)


def test_short_series_and_zero_series() -> None:
    # fewer than 17 coefficients: never happy, even if the tail is tiny
    short = cb.vals2coeffs(np.exp(cb.cheb_points(15)))
    assert cb.standard_chop(short) == 16
    assert cb.is_happy(short)[0] is False
    assert cb.standard_chop(np.zeros(20)) == 1
    assert cb.is_happy(np.zeros(20)) == (True, 1, 0.0)


def test_is_happy_columns() -> None:
    x = cb.cheb_points(128)
    good = cb.vals2coeffs(np.column_stack([np.exp(x), np.cos(10 * x)]))
    happy, cutoff, tail = cb.is_happy(good)
    cut_exp = cb.standard_chop(good[:, 0])
    cut_cos = cb.standard_chop(good[:, 1])
    assert happy and cutoff == max(cut_exp, cut_cos) == cut_cos
    bad = cb.vals2coeffs(np.column_stack([np.exp(x), np.sin(200 * x)]))
    assert cb.is_happy(bad)[:2] == (False, 129)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "8", None])
@pytest.mark.parametrize(
    "func",
    [cb.cheb_points, cb.barycentric_weights, cb.diff_matrix, cb.diff_matrices,
     cb.clenshaw_curtis_weights, cb.integration_matrix],
)
def test_bad_n_raises(func, bad) -> None:
    with pytest.raises(ValueError, match=r"\bn\b"):
        func(bad)


def test_bad_m_and_order_raise() -> None:
    with pytest.raises(ValueError, match=r"\bm\b"):
        cb.cheb_points_first_kind(0)
    with pytest.raises(ValueError, match="order"):
        cb.diff_matrices(8, order=0)
    with pytest.raises(ValueError, match=r"\bn\b"):
        cb.interp_matrix(0, [0.0])


@pytest.mark.parametrize(
    ("a", "b", "name"),
    [
        (1.0, 1.0, "a"),
        (2.0, -1.0, "b"),
        (math.inf, 1.0, "a"),
        (0.0, math.nan, "b"),
        ("x", 1.0, "a"),
    ],
)
@pytest.mark.parametrize(
    "func",
    [
        lambda a, b: cb.cheb_points(4, a, b),
        lambda a, b: cb.cheb_points_first_kind(4, a, b),
        lambda a, b: cb.diff_matrix(4, a, b),
        lambda a, b: cb.diff_matrices(4, a, b),
        lambda a, b: cb.clenshaw_curtis_weights(4, a, b),
        lambda a, b: cb.integration_matrix(4, a, b),
        lambda a, b: cb.interp_matrix(4, [0.0], a, b),
        lambda a, b: cb.bary_interp(np.ones(5), [0.0], a, b),
        lambda a, b: cb.cheb_eval(np.ones(5), [0.0], a, b),
    ],
)
def test_bad_interval_raises(func, a, b, name) -> None:
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        func(a, b)


@pytest.mark.parametrize("tol", [0.0, 1e-17, 0.5, 1.0, -1e-3, math.nan])
def test_bad_tol_raises(tol: float) -> None:
    c = np.ones(20)
    with pytest.raises(ValueError, match="tol"):
        cb.standard_chop(c, tol)
    with pytest.raises(ValueError, match="tol"):
        cb.is_happy(c, tol)


def test_bad_arrays_raise() -> None:
    with pytest.raises(ValueError, match="values"):
        cb.vals2coeffs(np.ones((2, 2, 2)))
    with pytest.raises(ValueError, match="coeffs"):
        cb.coeffs2vals(np.ones((0,)))
    with pytest.raises(ValueError, match="coeffs"):
        cb.standard_chop(np.ones((20, 2)))
    with pytest.raises(ValueError, match="values"):
        cb.bary_interp(np.ones(1), [0.0])
    with pytest.raises(ValueError, match="x_eval"):
        cb.interp_matrix(4, [0.0, math.nan])


def test_public_api() -> None:
    expected = {
        "cheb_points", "cheb_points_first_kind", "barycentric_weights", "diff_matrix",
        "diff_matrices", "clenshaw_curtis_weights", "integration_matrix", "vals2coeffs",
        "coeffs2vals", "bary_interp", "interp_matrix", "cheb_eval", "chebyshev_tail",
        "standard_chop", "is_happy",
    }
    assert expected <= set(cb.__all__)
    for name in cb.__all__:
        assert hasattr(cb, name)


# ---------------------------------------------------------------------------
# barycentric_matrix: interp_matrix's arithmetic on nodes the caller has (issue 23)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("n", [4, 17, 33])
def test_barycentric_matrix_is_interp_matrix_and_lagrange(n: int) -> None:
    """Bit for bit the matrix of :func:`interp_matrix` (nodes included: exact unit rows), and
    each row the Lagrange basis at the point, checked against mpmath at 30 digits (the
    barycentric formula is forward stable: rows to ~1e-15 times the Lebesgue constant)."""
    import mpmath as mp

    a, b = 0.125, 0.75
    nodes = cb.cheb_points(n, a, b)
    rng = np.random.default_rng(n)
    x = np.concatenate([rng.uniform(a, b, 9), nodes[[0, 1, n // 2, n]], [a, b]])
    M = cb.barycentric_matrix(nodes, cb.barycentric_weights(n), x)
    assert np.array_equal(M, cb.interp_matrix(n, x, a, b))
    mp.mp.dps = 30
    xs = [mp.mpf(float(v)) for v in nodes]  # the double nodes, exactly
    for i, xi in enumerate(x):
        X = mp.mpf(float(xi))
        exact = []
        for j in range(n + 1):
            lj = mp.mpf(1)
            for k in range(n + 1):
                if k != j:
                    lj *= (X - xs[k]) / (xs[j] - xs[k])
            exact.append(float(lj))
        assert np.max(np.abs(M[i] - np.array(exact))) <= 1e-14 * (1.0 + math.log(n + 1))
