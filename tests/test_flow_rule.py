"""The closed-form flow rule (issue 15) against independent references.

References: the Chebyshev continuation of Eq. 18 (``froude_curve`` at tol
1e-12, on a grid none of whose points were used in the fit), the onset and
tall-layer expansions (mpmath closed forms and their own solvers), the
dimensional steady solver at z_top = 0 (a second method for the
dimensional map), and SymPy.  The tolerance of every bound check is the
rule's stated bound, REL_ERROR_BOUND = 1e-5.
"""

from __future__ import annotations

import json
import time

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

import ngf_spectral
from ngf_spectral import GLASS_BEADS, ConsistentRheology, JopRheology, LinearRheology, solve_incline
from ngf_spectral.analysis import flow_rule as fr
from ngf_spectral.analysis.asymptotics import onset_expansion, tall_layer_expansion
from ngf_spectral.cli.main import main

BOUND = fr.REL_ERROR_BOUND


@pytest.fixture(scope="module")
def comparison() -> fr.FlowRuleComparison:
    """300 points: log-spaced in R - 1 and uniform in u, shifted off the fit grid (~3 s)."""
    R = fr.comparison_grid(300)
    R = np.where(R < 2.0, 1.0 + (R - 1.0) * 1.0123, R * 1.0071)
    return fr.flow_rule_comparison(R, beta=1.0)


# -- constants ---------------------------------------------------------------------
def test_constants_match_the_asymptotics() -> None:
    k = fr.flow_rule_constants()
    on = onset_expansion(1.0, digits=40)
    tall = tall_layer_expansion(1.0)
    assert k.sigma1 == pytest.approx(on.slope, rel=1e-15)
    assert k.sigma2 == pytest.approx(on.second, rel=1e-14)
    assert k.gamma0 == pytest.approx(tall.c0, rel=1e-15)
    assert k.gamma1 == pytest.approx(tall.c1, rel=1e-15)
    assert k.gamma3_2 == pytest.approx(tall.c3_2, abs=2 * tall.error_estimates["c3_2"] + 1e-15)
    assert len(k.numerator) - 1 == 7 and k.N == len(k.denominator) - 1 == 10
    assert k.error_estimate == k.rel_error_bound == BOUND


def test_onset_conditions_are_exact() -> None:
    k = fr.flow_rule_constants()
    P, S = np.array(k.numerator), np.array(k.denominator)
    assert fr.flow_rule(1.0) == 0.0
    assert P.sum() / S.sum() == pytest.approx(k.sigma1, rel=1e-13)
    i, j = np.arange(P.size), np.arange(S.size)
    dQ = ((i * P).sum() * S.sum() - P.sum() * (j * S).sum()) / S.sum() ** 2
    assert dQ == pytest.approx(-2.0 * k.sigma2, rel=1e-12)
    # against the two-term onset expansion: relative difference O(eps^2) (the unmatched
    # s3 eps^3 term; a wrong s2 would show as O(eps), a wrong slope as O(1))
    for e in (1e-3, 1e-5, 1e-7):
        eps = (1.0 + e) - 1.0  # the R - 1 that R = 1 + e really holds
        rule = fr.flow_rule(1.0 + e, 1.0)
        two_term = k.sigma1 * eps + k.sigma2 * eps**2
        assert abs(rule / two_term - 1.0) < eps**2 + 1e-13


def test_tall_layer_conditions_are_exact() -> None:
    k = fr.flow_rule_constants()
    tall = tall_layer_expansion(1.0)
    R = np.geomspace(1e4, 1e9, 40)
    four = R - k.gamma0 + k.gamma1 / R + k.gamma3_2 * R**-1.5
    # O(R^-2) after the four matched terms (not O(R^-1) or O(R^-3/2))
    assert np.all(np.abs(fr.flow_rule(R, 1.0) - four) * R**2 < 5.0 + 1e-13 * R**3)
    # beyond the compared range the rule is the nine-term expansion to round-off
    assert np.max(np.abs(fr.flow_rule(R, 1.0) / tall.fr(R) - 1.0)) < 1e-13


# -- the bound -----------------------------------------------------------------------
def test_bound_holds_against_the_continuation(comparison: fr.FlowRuleComparison) -> None:
    c = comparison
    assert c.converged, c.message
    # the reference is far more accurate than the rule
    assert c.error_estimate < 1e-8
    assert np.all(c.continuation_error[c.R - 1 >= 1e-3] < 1e-11)
    assert np.all(c.rel_error <= BOUND), (c.worst_R, c.worst_error)
    # the documented maximum (6.05e-7; the error equioscillates, peaks ~6e-7 on 1.1 < R < 10)
    # is what this grid sees too
    assert 4e-7 < c.worst_error < BOUND
    assert 1.05 < c.worst_R < 20.0


def test_bound_near_onset_and_tall_limits(comparison: fr.FlowRuleComparison) -> None:
    c = comparison
    near = c.R - 1 < 1e-3
    assert np.all(c.rel_error[near] < 1e-8)
    tall = c.R > 1e3
    assert np.all(c.rel_error[tall] < 1e-7)


def test_derivative_against_finite_differences() -> None:
    R = np.array([1.0, 1.2, 2.0, 5.0, 50.0, 1e4])
    h = 1e-6 * R
    fd = (fr.flow_rule(R + h) - fr.flow_rule(np.maximum(R - h, 1.0))) / (R + h - np.maximum(R - h, 1.0))
    np.testing.assert_allclose(fr.flow_rule_derivative(R), fd, rtol=1e-5)
    assert np.all(fr.flow_rule_derivative(np.geomspace(1, 1e8, 2000), 1.0) > 0.45)


def test_error_bound_function() -> None:
    R = np.array([1.0, 1.5, 3.0, 10.0, 1e6])
    eb = fr.flow_rule_error_bound(R, 0.2)
    np.testing.assert_allclose(eb, BOUND / (1 - BOUND) * fr.flow_rule(R, 0.2), rtol=1e-15)
    assert eb[0] == 0.0


# -- properties -------------------------------------------------------------------------
R_values = st.one_of(
    st.floats(1.0, 2.0, allow_nan=False),
    st.floats(2.0, 1e8, allow_nan=False),
)


@given(R_values, R_values)
def test_monotone(r1: float, r2: float) -> None:
    lo, hi = sorted((r1, r2))
    if hi > lo * (1 + 1e-12) and hi - lo > 1e-12:
        assert fr.flow_rule(lo) < fr.flow_rule(hi)


@given(R_values, st.floats(1e-3, 10.0))
def test_inverse_of_rule_is_identity(R: float, beta: float) -> None:
    inv = fr.flow_rule_inverse(fr.flow_rule(R, beta), beta)
    assert inv.converged
    # round-off: ~1e-13 relative in F, i.e. ~1e-13 F/F' in R, plus ulps of R
    F = fr.flow_rule(R, 1.0)
    dF = fr.flow_rule_derivative(R, 1.0)
    assert abs(inv.R - R) <= 1e-12 * F / dF + 8 * np.finfo(float).eps * R


@given(R_values, st.floats(1e-3, 10.0))
def test_beta_scaling_is_exact(R: float, beta: float) -> None:
    assert fr.flow_rule(R, beta) == pytest.approx(beta * fr.flow_rule(R, 1.0), rel=4e-16, abs=0.0)


def test_inverse_arrays_and_bound() -> None:
    R = np.array([1.0, 1.0 + 1e-9, 1.3, 2.0, 7.0, 123.0, 1e7])
    inv = fr.flow_rule_inverse(fr.flow_rule(R))
    np.testing.assert_allclose(inv.R, R, rtol=1e-12)
    assert inv.R[0] == 1.0 and inv.error_bound[0] == 0.0
    # error propagation: dR = eps F/F'; at large R F' -> 1 so dR -> eps R
    assert inv.error_bound[-1] == pytest.approx(BOUND * R[-1], rel=1e-3)
    # the bound is honest: the exact Eq. 18 value of R inverted by the rule lands within it
    cmp = fr.flow_rule_comparison(np.array([1.3, 2.2, 7.0]))
    back = fr.flow_rule_inverse(cmp.Fr_continuation)
    assert np.all(np.abs(back.R - cmp.R) <= back.error_bound)


# -- dimensional rule -----------------------------------------------------------------
def test_dimensional_rule_against_the_solver() -> None:
    rh = JopRheology(GLASS_BEADS)
    for theta, H in ((22.5, 12.0), (26.0, 30.0), (30.0, 80.0)):
        d = fr.flow_rule_dimensional(rh, theta, H)
        exact = solve_incline(GLASS_BEADS, theta, H, rheology=rh, z_top=0.0, tol=1e-11)
        assert abs(d.Fr / exact.Fr - 1) <= BOUND
        half = solve_incline(GLASS_BEADS, theta, H, rheology=rh, z_top=0.5, tol=1e-11)
        corr = half.Fr / d.Fr - 1
        assert 0 < corr <= fr.Z_TOP_HALF_CORRECTION
    assert fr.flow_rule_dimensional(rh, 24.0, 1.0).Fr == 0.0  # H < H_stop: at rest


def test_dimensional_rule_is_the_beta_eff_map() -> None:
    rh = ConsistentRheology(GLASS_BEADS, beta=0.136)
    H = np.array([5.0, 20.0, 60.0])
    d = fr.flow_rule_dimensional(rh, 25.0, H)
    assert d.beta_eff == pytest.approx(0.136, rel=1e-12)
    np.testing.assert_allclose(d.Fr, fr.flow_rule(H / d.hstop_over_d, 0.136), rtol=1e-13)


@pytest.mark.parametrize("make", [JopRheology, LinearRheology, ConsistentRheology])
def test_implied_hstop_and_A(make) -> None:
    rh = make(GLASS_BEADS)
    theta, H = 24.0, 30.0
    d = fr.flow_rule_dimensional(rh, theta, H)
    imp = fr.flow_rule_implied(float(d.Fr) * np.sqrt(H), H, theta, rh)
    assert imp.converged
    assert imp.A == pytest.approx(GLASS_BEADS.A, rel=1e-10)
    assert imp.hstop_over_d == pytest.approx(d.hstop_over_d, rel=1e-10)
    assert imp.R == pytest.approx(d.R, rel=1e-10)
    assert 0 < imp.A_error_bound < 1e-3 * imp.A
    assert imp.hstop_error_bound / imp.hstop_over_d == pytest.approx(imp.R_error_bound / imp.R, rel=1e-6)


def test_implied_bad_input() -> None:
    rh = JopRheology(GLASS_BEADS)
    with pytest.raises(ValueError, match="v_mean"):
        fr.flow_rule_implied(-1.0, 30.0, 24.0, rh)
    with pytest.raises(ValueError, match="theta_deg"):
        fr.flow_rule_implied(1.0, 30.0, 10.0, rh)
    with pytest.raises(ValueError, match="v_mean .* Bagnold"):
        fr.flow_rule_implied(1e3, 30.0, 24.0, rh)


# -- SymPy form ----------------------------------------------------------------------
def test_sympy_form_and_speed() -> None:
    expr = fr.flow_rule_sympy()
    assert {s.name for s in expr.free_symbols} == {"R", "beta"}
    assert r"\sqrt{R}" in sp.latex(expr)
    Rs = next(s for s in expr.free_symbols if s.name == "R")
    b = next(s for s in expr.free_symbols if s.name == "beta")
    assert float(expr.subs({Rs: 3, b: 0.136})) == pytest.approx(fr.flow_rule(3.0), rel=1e-13)
    f = fr.flow_rule_function(0.136)
    R = np.random.default_rng(1).uniform(1.0, 1e4, 10**6)
    f(R[:10])
    t = time.perf_counter()
    y = f(R)
    elapsed = time.perf_counter() - t
    np.testing.assert_allclose(y, fr.flow_rule(R), rtol=1e-12)
    assert elapsed < 1.0  # measured ~0.06 s on the shared 2-core machine


# -- the fit is reproducible ---------------------------------------------------------------
def test_refit_reproduces_the_error_level() -> None:
    R = fr.comparison_grid(120)
    c = fr.flow_rule_comparison(R, beta=1.0)
    tall = tall_layer_expansion(1.0)
    Rt = np.geomspace(1e4, 1e12, 20)[1:]
    S, level = fr.fit_denominator(np.concatenate([c.R, Rt]), np.concatenate([c.Fr_continuation, tall.fr(Rt)]))
    assert S[0] == 1.0
    assert level < BOUND
    # the refit rule is pole-free and close to the published one
    k = fr.flow_rule_constants()
    u = np.linspace(0, 1, 1001)
    def poly(c, x):
        return np.polyval(np.asarray(c)[::-1], x)

    assert np.all(poly(S, u) > 0)
    P = fr.numerator(S, k.sigma1, k.sigma2, k.gamma0, k.gamma1, k.gamma3_2)
    Q_pub = poly(k.numerator, u) / poly(k.denominator, u)
    assert np.max(np.abs(poly(P, u) / poly(S, u) / Q_pub - 1)) < 3 * BOUND


# -- validation, top level, CLI --------------------------------------------------------------
@pytest.mark.parametrize("bad", [0.5, -1.0, float("nan"), float("inf"), "2", [2.0, 0.9]])
def test_rule_rejects_bad_R(bad) -> None:
    with pytest.raises(ValueError, match="R"):
        fr.flow_rule(bad)


def test_rule_rejects_bad_beta_and_Fr() -> None:
    with pytest.raises(ValueError, match="beta"):
        fr.flow_rule(2.0, 0.0)
    with pytest.raises(ValueError, match="Fr = -0.1"):
        fr.flow_rule_inverse(-0.1)


def test_top_level_exports() -> None:
    assert ngf_spectral.flow_rule is fr.flow_rule
    assert ngf_spectral.flow_rule_inverse is fr.flow_rule_inverse
    assert {"flow_rule", "flow_rule_inverse"} <= set(ngf_spectral.__all__)


def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["flowrule", "--R", "1.5", "3", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["version"] == ngf_spectral.__version__
    cols = out["profiles"]  # the tabular commands' one shape: the table as columns under profiles
    assert cols["R"] == [1.5, 3.0, 10.0]
    np.testing.assert_allclose(cols["Fr_rule"], fr.flow_rule(np.array([1.5, 3.0, 10.0])), rtol=1e-15)
    np.testing.assert_allclose(cols["error_bound"], fr.flow_rule_error_bound(np.array([1.5, 3.0, 10.0])), rtol=1e-15)
    assert main(["flowrule", "--Fr", "0.1", "1", "--json"]) == 0
    inv = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(fr.flow_rule(np.array(inv["profiles"]["R"])), [0.1, 1.0], rtol=1e-13)
    assert main(["flowrule", "--theta", "24", "--H", "12", "80", "--json"]) == 0
    dim = json.loads(capsys.readouterr().out)
    assert dim["parameters"]["z_top"] == 0.0 and len(dim["profiles"]["Fr_rule"]) == 2
    assert main(["flowrule", "--R", "2"]) == 0
    assert "Fr_rule" in capsys.readouterr().out
    v = float(fr.flow_rule_dimensional(JopRheology(GLASS_BEADS), 24.0, 30.0).Fr) * float(np.sqrt(30.0))
    assert main(["flowrule", "--theta", "24", "--H", "30", "--v-mean", repr(v), "--json"]) == 0
    imp = json.loads(capsys.readouterr().out)
    assert imp["A"] == pytest.approx(GLASS_BEADS.A, rel=1e-10) and imp["A_error_bound"] > 0
    assert main(["flowrule", "--theta", "24", "--H", "30", "--v-mean", repr(v)]) == 0
    assert "A = 0.48" in capsys.readouterr().out


@pytest.mark.parametrize("argv, flag", [
    (["--R", "0.5"], "--R"),
    (["--Fr", "-1"], "--Fr"),
    (["--theta", "10", "--H", "5"], "--theta"),
    (["--theta", "24", "--H", "-3"], "--H"),
    (["--theta", "24"], "--H"),
    (["--R", "2", "--beta", "-1"], "--beta"),
    (["--R", "2", "--H", "3"], "--H"),
    (["--theta", "24", "--H", "30", "40", "--v-mean", "1"], "--v-mean"),
    (["--theta", "24", "--H", "30", "--v-mean", "-1"], "--v-mean"),
    (["--theta", "24", "--H", "30", "--v-mean", "1e4"], "v_mean"),
])
def test_cli_bad_input(capsys: pytest.CaptureFixture[str], argv: list[str], flag: str) -> None:
    assert main(["flowrule", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert flag in err and "\n" not in err and "Traceback" not in err


def test_figure(comparison: fr.FlowRuleComparison) -> None:
    from ngf_spectral.plotting.flow_rule_figure import flow_rule_figure

    fig = flow_rule_figure(comparison)
    ax = fig.axes[1]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    texts = [t.get_text() for t in ax.texts]
    assert any("worst" in t and f"{comparison.worst_R:.4g}" in t for t in texts)


def test_inverse_near_onset_is_monotone_and_within_its_bound() -> None:
    """flow_rule_inverse(1e-300) gave R = 1 + 4.4e-16 with a bound of 1.6e-305, and R(1e-16) >
    R(1e-15)'s neighbourhood was not monotone.  Reference: R - 1 = t/sigma1 (1 - sigma2 t/sigma1^2)
    in mpmath (exact to O(t^2) relative), the nearest double to 1 + that."""
    import mpmath as mp

    k = fr.flow_rule_constants()
    t = np.logspace(-300, -6, 3001)
    inv = fr.flow_rule_inverse(t * fr.BETA_GLASS_BEADS)
    assert np.all(np.diff(inv.R) >= 0)
    for ti, Ri, bi in zip(t[::100], inv.R[::100], inv.error_bound[::100], strict=True):
        x = mp.mpf(float(ti)) / k.sigma1
        exact = 1 + x - k.sigma2 / k.sigma1 * x**2
        assert abs(mp.mpf(float(Ri)) - exact) <= bi
