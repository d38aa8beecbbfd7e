"""Tests of ngf_spectral.analysis.incline against independent references.

References:

* Fr(R) and g(0) of Eq. 18: the mpmath shooting solver of tests/reference.py
  (20 + 0.7 R digits, no package numerics; live for R <= 10, tabulated from
  the same code for R = 20, 50, 100 -- ``NGF_SLOW_REFERENCE=1`` recomputes);
* the dimensional problems: the same solver with (a, b) recomputed here from
  the paper's formulas (Eqs. 7, 9 for Jop; Eq. 2/6 for linear);
* the static growth rate: kappa (a - (pi/2H)^2), closed form (Eq. 10);
* the consistent rheology with exact B: the paper's exact collapse onto
  Eq. 18 (z_top = 0), Fr(theta, H) = Fr_18(H/H_stop(theta)), with H_stop from
  Eq. 11 written out here;
* velocity and Fr: numpy trapezoids on fine grids.

Measured accuracies are given in comments next to the tolerances.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import (
    RECOMPUTE_TABLE,
    TABLE_FR,
    eq18,
    fr_eq18,
    reference_fr,
    self_check,
    solve_reference,
)

from ngf_spectral import GLASS_BEADS, NoSteadyStateError
from ngf_spectral.analysis.froude import froude_curve
from ngf_spectral.analysis.incline import solve_incline

BRIEF_R = [1.01, 1.1, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0]
LIVE_R = [R for R in BRIEF_R if R <= 10.0]
M = GLASS_BEADS
MU_S, MU2 = M.mu_s, M.mu2
THETA1 = math.degrees(math.atan(MU_S))
THETA2 = math.degrees(math.atan(MU2))


def mu_of(theta: float) -> float:
    return math.tan(math.radians(theta))


def jop_ab(theta: float) -> tuple[float, float]:
    """a = Delta mu (mu - mu_s)/((mu2 - mu) A^2), b = b_mat mu/(A^2 sqrt(phi cos theta))."""
    mu = mu_of(theta)
    a = (MU2 - MU_S) * (mu - MU_S) / ((MU2 - mu) * M.A**2)
    return a, M.b * mu / (M.A**2 * math.sqrt(M.phi * math.cos(math.radians(theta))))


def linear_ab(theta: float) -> tuple[float, float]:
    """I_loc = (mu - mu_s)/b_mat, k = b_mat: a = (mu - mu_s)/A^2, b = b_mat mu/(A^2 sqrt(phi cos))."""
    mu = mu_of(theta)
    return (mu - MU_S) / M.A**2, M.b * mu / (M.A**2 * math.sqrt(M.phi * math.cos(math.radians(theta))))


def hstop_eq11(theta: float) -> float:
    """H_stop/d = (pi A/2) sqrt((mu2 - mu)/(Delta mu (mu - mu_s))) (Eq. 11 with the Jop source)."""
    mu = mu_of(theta)
    return 0.5 * math.pi * M.A * math.sqrt((MU2 - mu) / ((MU2 - MU_S) * (mu - MU_S)))


def reference_Fr_dimensional(a: float, b: float, H: float, z_top: float, mu: float) -> float:
    return mu * float(solve_reference(a, b, H, z_top).moment) / H**1.5


# ---------------------------------------------------------------------------
# the reference itself
# ---------------------------------------------------------------------------
def test_reference_self_check() -> None:
    """The mpmath reference agrees with itself at +10 digits to 1e-18 relative (R = 2, 1.01)."""
    for R in (2.0, 1.01):
        assert self_check(R) <= 1e-18 * fr_eq18(R)


def test_reference_table_reproduced_live() -> None:
    """The tabulated R = 20 value is what the live code gives (to 1e-20), with the base
    condition met to 1e-16; R = 50 and 100 take ~20 s and ~90 s and are recomputed only
    with NGF_SLOW_REFERENCE=1."""
    live = solve_reference(*eq18(20.0), 0.0)
    with mp.workdps(live.dps):
        assert abs(20 * live.moment - mp.mpf(TABLE_FR[20.0])) < mp.mpf(10) ** -20
        assert abs(live.gs[-1]) < mp.mpf(10) ** -16 and all(g > 0 for g in live.gs[:-1])


@pytest.mark.skipif(not RECOMPUTE_TABLE, reason="slow (~2 min): set NGF_SLOW_REFERENCE=1")
@pytest.mark.parametrize("R", [50.0, 100.0])
def test_reference_table_slow(R: float) -> None:
    """Live recomputation of the table, and the +10 digits self-check (1e-18 relative)."""
    live = solve_reference(*eq18(R), 0.0)
    with mp.workdps(live.dps):
        assert abs(R * live.moment - mp.mpf(TABLE_FR[R])) < mp.mpf(10) ** -20
        assert abs(live.gs[-1]) < mp.mpf(10) ** -16
    assert self_check(R) <= 1e-18 * R * float(live.moment)


# ---------------------------------------------------------------------------
# froude_curve (Eq. 18)
# ---------------------------------------------------------------------------
DENSE = np.geomspace(1.0005, 99.0, 24)


@pytest.fixture(scope="module")
def curve():
    """One call: the brief's R, R = 1, and a dense grid, shuffled (the output must be aligned)."""
    R = np.concatenate([BRIEF_R, [1.0], DENSE])
    perm = np.random.default_rng(7).permutation(R.size)
    return froude_curve(R[perm], tol=1e-10)


def _at(curve, R: float) -> int:
    (idx,) = np.nonzero(curve.R == R)
    assert idx.size == 1
    return int(idx[0])


@pytest.mark.parametrize("R", BRIEF_R)
def test_froude_matches_mpmath(curve, R: float) -> None:
    """|Fr - Fr_ref| <= 1e-10 Fr_ref at every R of the brief (measured <= 2.0e-13 relative,
    worst at R = 5 and 2; R >= 20 against the tabulated values of the same mpmath code)."""
    i = _at(curve, R)
    ref = reference_fr(R)
    assert abs(curve.Fr[i] - ref) <= 1e-10 * ref, (curve.Fr[i], ref)


@pytest.mark.parametrize("R", LIVE_R)
def test_g_surface_matches_mpmath(curve, R: float) -> None:
    """g~(0) > 0 and equal to the reference g0 to 1e-10 relative (measured <= 3e-14)."""
    i = _at(curve, R)
    ref = float(solve_reference(*eq18(R), 0.0).g0)
    assert curve.g_surface[i] > 0
    assert curve.g_surface[i] == pytest.approx(ref, rel=1e-10)


def test_froude_onset_exactly_zero(curve) -> None:
    i = _at(curve, 1.0)
    assert curve.Fr[i] == 0.0 and curve.g_surface[i] == 0.0 and curve.N[i] == 0
    assert curve.error_estimate[i] == 0.0
    one = froude_curve(1.0)
    assert one.Fr.tolist() == [0.0]


def test_stored_onset_fit_is_remeasured() -> None:
    """The stored third and fourth onset coefficients (used below R - 1 = 1e-3) against a fresh
    measurement by the continuation: s3 to 1e-6 (its Fr inputs carry ~1e-13/e^3 = 1e-7), |s4|
    to 1e-3 (it only sizes the truncation estimate); and the series through s3 against the
    mpmath reference at R = 1.002 within that estimate."""
    from ngf_spectral.analysis.asymptotics import onset_expansion
    from ngf_spectral.analysis.froude import ONSET_FIT_S3_S4, onset_fit_coefficients

    s3, s4 = onset_fit_coefficients()
    assert ONSET_FIT_S3_S4[0] == pytest.approx(s3, rel=1e-6)
    assert ONSET_FIT_S3_S4[1] == pytest.approx(s4, rel=1e-3)
    ex, e = onset_expansion(0.136), 2e-3
    series = ex.slope * e + ex.second * e**2 + ONSET_FIT_S3_S4[0] * e**3
    assert abs(series / fr_eq18(1.0 + e) - 1.0) <= 2.0 * ONSET_FIT_S3_S4[1] * e**4 / (ex.slope * e) + 1e-14


def test_froude_increasing_and_positive(curve) -> None:
    """Fr strictly increasing on the dense grid, g(0) > 0 wherever R > 1, N >= 4 there."""
    order = np.argsort(curve.R)
    Fr = curve.Fr[order]
    assert np.all(np.diff(Fr) > 0)
    flowing = curve.R > 1
    assert np.all(curve.g_surface[flowing] > 0) and np.all(curve.N[flowing] >= 4)
    assert np.all(curve.Fr[flowing] > 0)


def test_froude_alignment_and_order_independence(curve) -> None:
    """Another call with a different order and subset returns, at each R, the value of the
    shuffled big call (to 1e-11 relative: the march visits different points)."""
    sub = [5.0, 1.0, 1.1, 3.0, 2.0, 1.01]
    small = froude_curve(sub)
    assert small.R.tolist() == sub
    for k, R in enumerate(sub):
        i = _at(curve, R)
        assert small.Fr[k] == pytest.approx(curve.Fr[i], rel=1e-11, abs=0.0)
        assert small.g_surface[k] == pytest.approx(curve.g_surface[i], rel=1e-11, abs=0.0)
    recs = small.as_records()
    assert [r["R"] for r in recs] == sub and recs[0]["Fr"] == small.Fr[0]


@pytest.mark.parametrize("R", BRIEF_R)
def test_froude_error_estimate_honest(curve, R: float) -> None:
    """error_estimate (absolute) < 1e-9 Fr, and |Fr - Fr_ref| <= 100 error_estimate + 1e-13 Fr.

    The 1e-13 Fr allowance is round-off: near onset the problem's conditioning ~1/(R - 1)
    makes the true error ~1e-14 relative while the estimate floors at one ulp (measured
    err/est = 115 at R = 1.01 here, 35-580 at R = 1.001-1.01 in other calls; at R >= 1.1
    err/est <= 1.9)."""
    i = _at(curve, R)
    est = curve.error_estimate[i]
    assert 0 < est < 1e-9 * curve.Fr[i]
    assert abs(curve.Fr[i] - reference_fr(R)) <= 100 * est + 1e-13 * curve.Fr[i]


@pytest.mark.parametrize("tol", [1e-4, 1e-7])
def test_froude_loose_tolerance(tol: float) -> None:
    """At loose tol the answer is still within tol (relative) of the reference, and the error
    estimate covers the true error (factor 100) -- measured err/est <= 0.07."""
    Rs = [1.5, 3.0, 5.0, 10.0]
    c = froude_curve(Rs, tol=tol)
    for k, R in enumerate(Rs):
        ref = reference_fr(R)
        err = abs(c.Fr[k] - ref)
        assert err <= tol * ref
        assert err <= 100 * c.error_estimate[k] + 1e-13 * ref


@pytest.mark.parametrize("bad", [0.5, 0.999999, -2.0, math.nan, math.inf, [2.0, 0.9]])
def test_froude_bad_R(bad) -> None:
    with pytest.raises(ValueError, match="R"):
        froude_curve(bad)


@pytest.mark.parametrize("kw", [{"tol": 1e-15}, {"tol": 0.1}, {"beta": 0.0}, {"beta": -0.1}])
def test_froude_bad_options(kw) -> None:
    with pytest.raises(ValueError, match=next(iter(kw))):
        froude_curve([2.0], **kw)


# ---------------------------------------------------------------------------
# solve_incline, Jop rheology at 24 degrees
# ---------------------------------------------------------------------------
THETA = 24.0


@pytest.mark.parametrize("factor", [0.3, 0.9, 0.999])
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_jop_below_hstop_static(factor: float, z_top: float) -> None:
    """Below H_stop (Eq. 11, 2.61 d at 24 deg): flowing False, Fr = 0, g = v = 0, and the
    deciding static growth rate equals A^2 (a - (pi/2H)^2) < 0 (to 1e-9 relative)."""
    hs = hstop_eq11(THETA)
    H = factor * hs
    f = solve_incline(M, THETA, H, z_top=z_top)
    a, _ = jop_ab(THETA)
    sigma = M.A**2 * (a - (0.5 * math.pi / H) ** 2)
    assert not f.flowing and f.Fr == 0.0 and f.surface_velocity == 0.0
    assert np.all(f.g == 0) and np.all(f.velocity == 0) and f.state is None
    assert f.hstop_over_d == pytest.approx(hs, rel=1e-12)
    assert f.static_growth_rate < 0
    assert f.static_growth_rate == pytest.approx(sigma, rel=1e-9)


@pytest.mark.parametrize("H", [2.7, 10.0, 20.0])
@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_jop_above_hstop_flow(H: float, z_top: float) -> None:
    """Above H_stop: flowing, static growth rate > 0 (closed form), and

    * Fr = mu int z g dz / H^1.5 against the mpmath reference with (a, b) from Eqs. 7, 9
      (1e-10 relative; measured ~1e-14);
    * v(H) = 0 (no slip), v decreasing in z, surface_velocity = v[0], shear rate = mu g;
    * Fr = (1/H^1.5) int v dz and = mu int z g dz/H^1.5 by trapezoids on 40001 points of the
      spectral interpolant (1e-6);
    * the base condition g(H) = 0 and the surface condition g'(0) = 0 (1e-12 max g).
    """
    hs = hstop_eq11(THETA)
    a, b = jop_ab(THETA)
    mu = mu_of(THETA)
    f = solve_incline(M, THETA, H, z_top=z_top)
    assert f.flowing and f.H_over_d == H and f.rheology == "jop" and f.z_top == z_top
    assert f.hstop_over_d == pytest.approx(hs, rel=1e-12)
    assert f.static_growth_rate == pytest.approx(M.A**2 * (a - (0.5 * math.pi / H) ** 2), rel=1e-9)
    ref = reference_Fr_dimensional(a, b, H, z_top, mu)
    assert f.Fr == pytest.approx(ref, rel=1e-10)
    assert f.error_estimate < 1e-9
    v, g, z = f.velocity, f.g, f.z
    vmax = float(v[0])
    assert f.surface_velocity == vmax > 0
    assert abs(v[-1]) <= 1e-14 * vmax
    assert z[0] == pytest.approx(0.0, abs=1e-12) and z[-1] == pytest.approx(H, rel=1e-14)
    assert np.all(np.diff(v) <= 1e-13 * vmax)
    assert np.all(np.diff(z) > 0)  # each interface node once: np.gradient and splines accept the profile
    assert np.all(np.isfinite(np.gradient(v, z)))
    assert np.allclose(f.shear_rate, mu * g, rtol=1e-15, atol=0)
    assert np.all(g[:-1] > 0)
    st_ = f.state
    assert st_ is not None
    zf = np.linspace(0.0, H, 40001)
    vf = st_.mesh.evaluate(mu * st_.integral_to_base(), zf)  # the piecewise form, on every node
    gf = st_(zf)
    assert np.trapezoid(vf, zf) / H**1.5 == pytest.approx(f.Fr, rel=1e-6)
    assert mu * np.trapezoid(zf * gf, zf) / H**1.5 == pytest.approx(f.Fr, rel=1e-6)
    # v = mu int_z^H g: a cumulative trapezoid from the base
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (gf[1:] + gf[:-1]) * np.diff(zf))])
    v_trap = mu * (cum[-1] - cum)
    assert np.max(np.abs(vf - v_trap)) <= 1e-6 * vmax
    w = st_.w
    assert abs(w[0]) <= 1e-12 * np.max(np.abs(w)) and abs(g[-1]) <= 1e-12 * np.max(g)


def test_jop_just_above_hstop_flows() -> None:
    """H = 1.01 H_stop: small but positive flow, matching the reference (1e-9)."""
    hs = hstop_eq11(THETA)
    a, b = jop_ab(THETA)
    f = solve_incline(M, THETA, 1.01 * hs, z_top=0.5)
    assert f.flowing and 0 < f.Fr < 1e-2
    assert f.Fr == pytest.approx(reference_Fr_dimensional(a, b, 1.01 * hs, 0.5, mu_of(THETA)), rel=1e-9)


def test_linear_rheology_flows_above_theta2() -> None:
    """The linear rheology has no theta_2: at 35 deg and H = 8 d it flows, with the Fr of the
    reference for a = (mu - mu_s)/A^2, b = b_mat mu/(A^2 sqrt(phi cos theta)) (1e-10)."""
    a, b = linear_ab(35.0)
    f = solve_incline(M, 35.0, 8.0, rheology="linear", z_top=0.5)
    assert f.flowing and f.rheology == "linear"
    assert f.Fr == pytest.approx(reference_Fr_dimensional(a, b, 8.0, 0.5, mu_of(35.0)), rel=1e-10)


# ---------------------------------------------------------------------------
# the consistent rheology collapses exactly onto Eq. 18
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("theta", "R"), [(22.5, 2.0), (25.0, 5.0), (29.0, 1.5)])
def test_consistent_collapse_against_mpmath(theta: float, R: float) -> None:
    """Exact B, z_top = 0: Fr(theta, H = R H_stop) = Fr_18(R) (mpmath) to 1e-10, and the
    fluidity profile collapses: g(z) = sqrt(H)/(mu H_stop) g~(z/H), checked at the surface."""
    H = R * hstop_eq11(theta)
    f = solve_incline(M, theta, H, rheology="consistent", z_top=0.0, beta=0.136)
    assert f.flowing
    assert f.hstop_over_d == pytest.approx(H / R, rel=1e-12)
    assert f.Fr == pytest.approx(fr_eq18(R), rel=1e-10)
    g0_ref = float(solve_reference(*eq18(R), 0.0).g0)
    assert f.g[0] == pytest.approx(math.sqrt(H) / (mu_of(theta) * H / R) * g0_ref, rel=1e-10)


@settings(max_examples=8, deadline=None)
@given(theta=st.floats(21.5, 32.0), R=st.floats(1.05, 8.0))
def test_consistent_collapse_random(theta: float, R: float) -> None:
    """Random theta in [21.5, 32] deg, H/H_stop in [1.05, 8]: solve_incline (consistent, exact B,
    z_top = 0) equals froude_curve(H/H_stop) to 1e-9 relative (measured ~1e-13)."""
    H = R * hstop_eq11(theta)
    f = solve_incline(M, theta, H, rheology="consistent", z_top=0.0, beta=0.136)
    assert f.flowing
    ref = froude_curve([H / f.hstop_over_d]).Fr[0]
    assert f.Fr == pytest.approx(ref, rel=1e-9)


def test_consistent_constant_B_does_not_collapse() -> None:
    """Control: with the constant B = 2.17 the collapse is only approximate (the exact B
    differs from 2.17 away from 25 deg), so at 30 deg the Fr differ by more than 1e-4."""
    theta, R = 30.0, 3.0
    H = R * hstop_eq11(theta)
    f = solve_incline(M, theta, H, rheology="consistent", z_top=0.0, B=2.17)
    assert f.flowing
    assert abs(f.Fr / fr_eq18(R) - 1) > 1e-4


# ---------------------------------------------------------------------------
# no steady state above theta_2, static below theta_1
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("rheology", ["jop", "consistent"])
@pytest.mark.parametrize("theta", [THETA2, THETA2 + 1e-9, 33.0, 45.0, 80.0])
def test_no_steady_state_above_theta2(rheology: str, theta: float) -> None:
    with pytest.raises(NoSteadyStateError, match="theta_2"):
        solve_incline(M, theta, 20.0, rheology=rheology)


@pytest.mark.parametrize("rheology", ["jop", "consistent", "linear"])
@pytest.mark.parametrize("theta", [THETA1 - 0.5, 10.0, 1.0])
@pytest.mark.parametrize("H", [1.0, 50.0, 1e4])
def test_static_below_theta1(rheology: str, theta: float, H: float) -> None:
    """theta < theta_1: H_stop = inf, static at every H, static growth rate < 0."""
    f = solve_incline(M, theta, H, rheology=rheology)
    assert not f.flowing and f.Fr == 0.0 and math.isinf(f.hstop_over_d)
    assert f.static_growth_rate < 0


@pytest.mark.parametrize("H", [1.0, 1e4])
def test_static_at_theta1_moderate_H(H: float) -> None:
    f = solve_incline(M, THETA1, H)
    assert not f.flowing and f.Fr == 0.0


def test_hstop_infinite_at_theta1() -> None:
    f = solve_incline(M, THETA1, 10.0)
    assert math.isinf(f.hstop_over_d)


def test_static_at_theta1_any_H() -> None:
    f = solve_incline(M, THETA1, 1e9)
    assert not f.flowing and f.Fr == 0.0


# ---------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("kw", "name"), [
    ({"H_over_d": 0.0}, "H_over_d"),
    ({"H_over_d": -3.0}, "H_over_d"),
    ({"H_over_d": math.nan}, "H_over_d"),
    ({"z_top": -0.1}, "z_top"),
    ({"z_top": math.nan}, "z_top"),
    ({"theta_deg": 0.0}, "theta_deg"),
    ({"theta_deg": 90.0}, "theta_deg"),
    ({"theta_deg": -5.0}, "theta_deg"),
    ({"theta_deg": math.nan}, "theta_deg"),
    ({"tol": 1e-15}, "tol"),
    ({"tol": 0.05}, "tol"),
    ({"tol": math.nan}, "tol"),
    ({"rheology": "bagnold"}, "rheology"),
    ({"base": "robin:-1"}, "robin"),
])
def test_solve_incline_bad_input(kw: dict, name: str) -> None:
    args = {"theta_deg": THETA, "H_over_d": 10.0}
    args.update(kw)
    theta, H = args.pop("theta_deg"), args.pop("H_over_d")
    with pytest.raises(ValueError, match=name):
        solve_incline(M, theta, H, **args)


# ---------------------------------------------------------------------------
# one point, no march (issue 11, target 2)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("R", [20.0, 50.0, 100.0])
def test_single_point_froude_against_reference(R: float) -> None:
    """froude_curve([R]) (Newton from the leading-order predictor, no march) meets
    1e-10 against the mpmath reference and reports an estimate that covers its error."""
    fc = froude_curve([R])
    ref = reference_fr(R)
    err = abs(fc.Fr[0] - ref)
    assert err <= 1e-10 * ref  # measured ~1e-14
    assert err <= max(10 * fc.error_estimate[0], 1e-13 * ref)
    assert fc.N[0] > 0


@pytest.mark.parametrize("z_top", [0.5, 0.0])
@pytest.mark.parametrize("H", [3.0, 20.0, 64.0, 400.0])
def test_solve_incline_single_point_matches_sweep(z_top: float, H: float) -> None:
    """One solve_incline (direct) equals the same H in an incline_curve sweep
    (march from H_stop) to 1e-11 in Fr, and the closed-form static growth rate
    it reports equals the eigen-solve's."""
    from ngf_spectral.analysis.incline import incline_curve, incline_problem
    from ngf_spectral.model.rheology import make_rheology
    from ngf_spectral.solvers.eigen import spectrum

    one = solve_incline(M, 24.0, H, z_top=z_top)
    sweep = incline_curve(M, 24.0, [2.9, H], z_top=z_top)[-1]
    assert one.flowing and sweep.flowing
    assert abs(one.Fr / sweep.Fr - 1.0) <= 1e-11
    assert one.error_estimate <= 1e-10
    p = incline_problem(make_rheology("jop", M), 24.0, H, z_top=z_top)
    assert abs(one.static_growth_rate - spectrum(p, modes=1).leading) <= 1e-10 * abs(one.static_growth_rate)


def test_solve_incline_dimensional_against_reference() -> None:
    """theta = 24 deg, H = 20 d, z_top = 0.5: Fr to 1e-10 against the mpmath shooting reference."""
    a, b = jop_ab(24.0)
    ref = reference_Fr_dimensional(a, b, 20.0, 0.5, mu_of(24.0))
    one = solve_incline(M, 24.0, 20.0)
    assert abs(one.Fr / ref - 1.0) <= 1e-10
