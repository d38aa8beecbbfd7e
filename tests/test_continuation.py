"""Tests of ngf_spectral.solvers.continuation against independent references.

References: the mpmath shooting solver (tests/reference.py) for points on the
branch; the weakly nonlinear amplitude c = lambda_1 int phi^2 / (b int
phi^3/sqrt z), phi = cos(pi z/2), by mpmath quadrature; the static growth
rate kappa (a - (pi/2H)^2) in closed form; for a Robin base, the onset
condition cot(sqrt(a) H) = ell sqrt(a) solved with mpmath.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from reference import eq18, fr_eq18, onset_amplitude, reference_fr, solve_reference

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.analysis.incline import incline_problem, solve_incline
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.solvers.continuation import follow_branch, onset_state
from ngf_spectral.solvers.eigen import hstop_general, spectrum

M = GLASS_BEADS
THETA = 24.0


def scaled(R: float) -> FluidityProblem:
    a, b, H = eq18(R)
    return FluidityProblem(a=a, b=b, H=H)


def _interior_min(state) -> float:
    return float(np.min(state.g[:-1]))  # the base node is g = 0 (Dirichlet)


# ---------------------------------------------------------------------------
# the branch of Eq. 18 from onset
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def branch_and_calls():
    calls: list = []

    def cb(pt):
        calls.append(pt)
        return None  # None: go on

    br = follow_branch(scaled, 1.0, 20.0, tol=1e-10, callback=cb)
    return br, calls


def test_branch_never_lands_on_zero(branch_and_calls) -> None:
    """Every accepted point is flowing: g > 0 inside the layer and at the surface, Fr > 0,
    Fr strictly increasing along the branch (no collapse towards g = 0), and Fr above half
    the weakly nonlinear estimate near onset."""
    br, _ = branch_and_calls
    assert len(br.points) >= 5
    Fr = []
    for pt in br.points:
        st = pt.state
        assert _interior_min(st) > 0, pt.parameter
        assert st.g_surface > 0
        Fr.append(pt.parameter * st.first_moment())
        if pt.parameter < 1.05:
            assert st.g_surface > 0.5 * onset_amplitude(pt.parameter)
    assert np.all(np.array(Fr) > 0) and np.all(np.diff(Fr) > 0)
    assert br.folds == ()


def test_branch_parameters(branch_and_calls) -> None:
    """Parameters strictly increase from just above onset; the last point's problem is
    exactly family(p_end) and its recorded parameter p_end to 1e-15 (exact equality of the
    recorded parameter, which must be p_end exactly)."""
    br, _ = branch_and_calls
    ps = br.parameters
    assert np.all(np.diff(ps) > 0)
    assert 1.0 < ps[0] < 1.01
    assert br.points[-1].state.problem == scaled(20.0)
    assert ps[-1] == pytest.approx(20.0, rel=1e-15)
    assert br.onset == 1.0


def test_branch_last_parameter_exact(branch_and_calls) -> None:
    br, _ = branch_and_calls
    assert br.points[-1].parameter == 20.0


def test_callback_called_for_each_point(branch_and_calls) -> None:
    br, calls = branch_and_calls
    assert [pt.parameter for pt in calls] == br.parameters.tolist()
    assert calls[-1] is br.points[-1]


def test_callback_can_stop() -> None:
    seen: list = []

    def stop_after_three(pt) -> bool:
        seen.append(pt.parameter)
        return len(seen) < 3

    br = follow_branch(scaled, 1.0, 20.0, callback=stop_after_three)
    assert len(br.points) == 3 and len(seen) == 3
    assert br.parameters[-1] < 20.0


@pytest.mark.parametrize("R", [1.1, 2.0, 5.0, 10.0, 20.0])
def test_branch_points_match_reference(branch_and_calls, R: float) -> None:
    """Branch.solve_at(R) vs mpmath: Fr to 1e-10 relative (measured ~1e-13); R = 20 is the
    branch's own last point (vs the tabulated reference)."""
    br, _ = branch_and_calls
    st = br.points[-1].state if R == 20.0 else br.solve_at(R, tol=1e-10)
    assert st.problem.H == 1.0
    assert R * st.first_moment() == pytest.approx(reference_fr(R), rel=1e-10)


def test_follow_branch_bad_range() -> None:
    with pytest.raises(ValueError, match="p_onset"):
        follow_branch(scaled, 2.0, 1.5)


# ---------------------------------------------------------------------------
# the onset amplitude
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def onset_states():
    return {eps: onset_state(scaled, 1.0, eps=eps, tol=1e-12) for eps in (1e-3, 1e-4)}


def test_onset_amplitude_limit(onset_states) -> None:
    """g(0)/(R - 1) tends to a limit 1/(k I3), k = 2/(5 beta), I3 = int phi^3/sqrt z
    (mpmath): at R = 1.001 and 1.0001 the ratio is within 2 (R - 1) of it, relative
    (measured -1.51 (R - 1) at both: the approach is linear in R - 1), and the two ratios
    differ by < 2e-3 (measured 1.35e-3)."""
    k = 2 / (5 * 0.136)
    with mp.workdps(30):
        i3 = float(mp.quad(lambda s: 2 * mp.cos(mp.pi * s**2 / 2) ** 3, [0, 1]))
    limit = 1 / (k * i3)
    for eps, st in onset_states.items():
        R = 1 + eps
        assert st.problem.a == pytest.approx(scaled(R).a, rel=1e-14)
        ratio = st.g_surface / (R - 1)
        assert abs(ratio / limit - 1) < 2 * (R - 1), (eps, ratio, limit)
    r3 = onset_states[1e-3].g_surface / 1e-3
    r4 = onset_states[1e-4].g_surface / 1e-4
    assert abs(r3 / r4 - 1) < 2e-3


def test_onset_weakly_nonlinear_amplitude(onset_states) -> None:
    """g(0) = c + O((R - 1)^2) with c = lambda_1 int phi^2/(b int phi^3/sqrt z) (mpmath):
    |g(0) - c| <= 0.01 (R - 1)^2 (measured 0.002 (R - 1)^2), and the O((R-1)^2) coefficient
    is the same at both R (within 20 %): the correction really is quadratic.  g(0) also equals
    the mpmath shooting value to 1e-9 relative."""
    coeff = []
    for eps, st in onset_states.items():
        R = 1 + eps
        c = onset_amplitude(R)
        assert abs(st.g_surface - c) <= 0.01 * eps**2, (eps, st.g_surface, c)
        coeff.append((st.g_surface - c) / eps**2)
        g0 = float(solve_reference(*eq18(R), 0.0).g0)
        assert st.g_surface == pytest.approx(g0, rel=1e-9)
        assert st.first_moment() * R == pytest.approx(fr_eq18(R), rel=1e-9)
    assert abs(coeff[0] / coeff[1] - 1) < 0.2, coeff


# ---------------------------------------------------------------------------
# exchange of stability at R = 1
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("R", [0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 5.0, 20.0])
def test_static_growth_rate_changes_sign(R: float) -> None:
    """Static state: sigma = a - pi^2/4 = (pi^2/4)(R^2 - 1) (kappa = 1) to 1e-9 relative,
    negative below R = 1 and positive above."""
    s = spectrum(scaled(R), modes=1).leading
    exact = 0.25 * math.pi**2 * (R * R - 1)
    assert s == pytest.approx(exact, rel=1e-9)
    assert (s > 0) == (R > 1)


@pytest.mark.parametrize("R", [1.01, 1.1, 2.0, 5.0, 20.0])
def test_flowing_state_stable(branch_and_calls, R: float) -> None:
    """The flowing state's leading growth rate is negative; near onset it mirrors the static
    one (transcritical exchange): sigma_flow/sigma_static -> -1, within 1 % at R = 1.01
    (measured -0.998) and within 5 % at 1.1 (measured -0.979)."""
    br, _ = branch_and_calls
    st = br.points[-1].state if R == 20.0 else br.solve_at(R)
    p = st.problem
    s_flow = spectrum(p, st, modes=1).leading
    s_static = 0.25 * math.pi**2 * (R * R - 1)
    assert s_flow < 0
    if R == 1.01:
        assert abs(s_flow / s_static + 1) < 0.01
    if R == 1.1:
        assert abs(s_flow / s_static + 1) < 0.05


@pytest.mark.parametrize("z_top", [0.0, 0.5])
def test_exchange_of_stability_jop(z_top: float) -> None:
    """Jop at 24 deg: static sigma = A^2 (a - (pi/2H)^2) (closed form, 1e-9) changes sign at
    H_stop; the flowing state (solve_incline) has sigma < 0 at 1.01, 1.1, 2 H_stop and
    sigma_flow/sigma_static within 2 % of -1 at 1.01 H_stop."""
    rh = JopRheology(M)
    base = incline_problem(rh, THETA, 10.0, z_top=z_top)
    a, kappa = base.a, base.kappa
    hs = base.hstop_default
    assert kappa == pytest.approx(M.A**2, rel=1e-15)
    for f in (0.9, 0.99, 1.01, 1.1, 2.0):
        H = f * hs
        s = spectrum(base.with_H(H), modes=1).leading
        exact = kappa * (a - (0.5 * math.pi / H) ** 2)
        assert s == pytest.approx(exact, rel=1e-9)
        assert (s > 0) == (f > 1)
        if f > 1:
            flow = solve_incline(M, THETA, H, z_top=z_top)
            assert flow.flowing and flow.state is not None
            s_flow = spectrum(flow.state.problem, flow.state, modes=1).leading
            assert s_flow < 0
            if f == 1.01:
                assert abs(s_flow / exact + 1) < 0.02


def test_monitor_stability_records_negative_rates() -> None:
    """monitor_stability=True: every point carries a negative growth rate and there is no
    branch point on the physical branch of Eq. 18 up to R = 3."""
    br = follow_branch(scaled, 1.0, 3.0, monitor_stability=True)
    rates = [pt.growth_rate for pt in br.points]
    assert all(r is not None and r < 0 for r in rates)
    assert br.branch_points == ()


# ---------------------------------------------------------------------------
# Robin base: onset from hstop_general
# ---------------------------------------------------------------------------
def _robin_hstop_mpmath(a: float, ell: float) -> float:
    """Static mode cos(k z), k = sqrt(a): g + ell g' = 0 at z = H <=> cot(k H) = ell k,
    i.e. H_stop = atan(1/(ell k))/k (first root)."""
    with mp.workdps(30):
        k = mp.sqrt(a)
        return float(mp.atan(1 / (ell * k)) / k)


def test_robin_base_branch() -> None:
    """Base robin:1 at 24 deg (Jop, z_top = 0.5): hstop_general equals the mpmath root (1e-12);
    the branch starts there, every point flows with Fr > 0 increasing, the base condition
    g + dg/dz = 0 holds (1e-10 max g) with g(H) > 0; solve_incline agrees (1e-9)."""
    rh = JopRheology(M)
    prob = incline_problem(rh, THETA, 10.0, z_top=0.5, base="robin:1")
    hs = hstop_general(prob)
    assert hs == pytest.approx(_robin_hstop_mpmath(prob.a, 1.0), rel=1e-12)
    assert hs < prob.hstop_default  # a slipping base lowers H_stop
    H_end = 3.0 * hs
    br = follow_branch(prob.with_H, hs, H_end)
    assert br.onset == hs and br.parameters[-1] == pytest.approx(H_end, rel=1e-15)
    assert br.points[-1].state.problem.H == H_end
    mu = math.tan(math.radians(THETA))
    Fr = []
    for pt in br.points:
        st = pt.state
        H = st.problem.H
        assert np.all(st.g > 0)  # Robin base: g(H) > 0 too
        gmax = float(np.max(st.g))
        assert abs(st.g[-1] + 1.0 * st.w[-1]) <= 1e-10 * gmax
        assert abs(st.w[0]) <= 1e-10 * gmax * max(1.0, 1.0 / H)
        Fr.append(mu * st.first_moment() / H**1.5)
    assert np.all(np.array(Fr) > 0) and np.all(np.diff(Fr) > 0)
    flow = solve_incline(M, THETA, H_end, z_top=0.5, base="robin:1")
    assert flow.flowing and flow.base == "robin:1"
    assert flow.hstop_over_d == pytest.approx(hs, rel=1e-12)
    assert flow.Fr == pytest.approx(Fr[-1], rel=1e-9)
    below = solve_incline(M, THETA, 0.9 * hs, z_top=0.5, base="robin:1")
    assert not below.flowing and below.Fr == 0.0 and below.static_growth_rate < 0


@pytest.mark.parametrize("eps", [1e-12, 1e-9, 1e-7])
def test_weakly_nonlinear_state_near_onset(eps: float) -> None:
    """Within 1e-7 of onset the weakly nonlinear state is returned; its Fr/(R - 1) must
    match the closed-form onset slope (Fresnel integrals, asymptotics.onset_expansion)
    within the error it reports, and the estimate must not be absurdly pessimistic.
    (froude_curve takes Fr from the expansion itself there; this checks the state.)"""
    from ngf_spectral.analysis.asymptotics import onset_expansion
    from ngf_spectral.analysis.incline import scaled_problem

    ex = onset_expansion(0.136)
    e = (1.0 + eps) - 1.0
    st = onset_state(lambda R: scaled_problem(R, 0.136), 1.0, eps=e)
    Fr = st.froude_number(1.0 + e)
    expected = ex.slope * e + ex.second * e**2
    rel_err = abs(Fr - expected) / expected
    assert Fr > 0 and rel_err <= st.error_estimate
    assert st.error_estimate < 3 * e + 2e-14 / e


# ---------------------------------------------------------------------------
# one point without a march (issue 11, target 2)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("R", [20.0, 50.0, 100.0])
def test_solve_direct_matches_reference(R: float) -> None:
    """Newton from the leading-order predictor (no march) gives Fr of Eq. 18 to
    1e-10 against the mpmath shooting reference, and its estimate covers the error."""
    from ngf_spectral.model.problem import scaled_problem
    from ngf_spectral.solvers.continuation import solve_direct

    st = solve_direct(scaled_problem, 1.0, R, tol=1e-10)
    ref = reference_fr(R)
    err = abs(R * st.first_moment() / ref - 1.0)
    assert err <= 1e-10
    assert st.error_estimate <= 1e-10
    assert err <= max(10 * st.error_estimate, 1e-13)


def test_surface_layer_constant_of_the_predictor() -> None:
    """The composite predictor's surface value h0 is the free-surface inner problem's h(0),
    solved again here (tall_layer.surface_layer, its own estimate ~1e-13): to 1e-10 relative."""
    from ngf_spectral.analysis.asymptotics.tall_layer import surface_layer
    from ngf_spectral.solvers.continuation import SURFACE_LAYER_H0

    layer = surface_layer()
    assert layer.error_estimate <= 1e-11
    assert SURFACE_LAYER_H0 == pytest.approx(layer.h0, rel=1e-10)


@pytest.mark.parametrize("R", [1.0001, 1.01, 1.3, 1.6, 3.0, 7.0, 30.0, 300.0, 3e3, 1e4])
def test_leading_order_guess_converges_in_few_iterations(R: float) -> None:
    """From the predictor, damped Newton on the a-priori mesh reaches the flowing
    state within 16 iterations at every R (no fallback to the march), and it is the
    state the march reaches (Fr to 1e-11 relative, near onset to the onset floor)."""
    from ngf_spectral.model.problem import scaled_problem
    from ngf_spectral.solvers.bvp import initial_state, solve_from
    from ngf_spectral.solvers.continuation import leading_order_guess, march
    from ngf_spectral.spectral.collocation import apriori_mesh

    p = scaled_problem(R)
    mesh = apriori_mesh(p, 1e-10)
    st = solve_from(mesh, initial_state(mesh, leading_order_guess(p)), tol=1e-10)
    assert st.newton.iterations <= 16
    marched = march(scaled_problem, 1.0, [R], tol=1e-10)[0]
    fr_d, fr_m = st.first_moment(), marched.first_moment()
    assert abs(fr_d / fr_m - 1.0) <= max(1e-11, 1e-15 / (R - 1.0) * 10)


@pytest.mark.parametrize("z_top", [0.5, 0.0])
@pytest.mark.parametrize("bcs", [("neumann", "dirichlet"), ("neumann", "robin:1"), ("robin:2", "dirichlet")])
@pytest.mark.parametrize("H", [1.2, 4.0, 60.0])
def test_solve_direct_dimensional_any_bcs(z_top: float, bcs: tuple[str, str], H: float) -> None:
    """For the Jop layer (Robin BCs too) the direct solve agrees with the march
    from H_stop to 1e-11 in int z g dz, and its predictor converges unaided."""
    from ngf_spectral.model.rheology import make_rheology
    from ngf_spectral.solvers.bvp import initial_state, solve_from
    from ngf_spectral.solvers.continuation import leading_order_guess, march, solve_direct
    from ngf_spectral.spectral.collocation import apriori_mesh

    problem = incline_problem(make_rheology("jop", M), THETA, 10.0, z_top=z_top, surface=bcs[0], base=bcs[1])
    hs = hstop_general(problem) if not problem.paper_bcs else problem.hstop_default
    Hv = H * hs
    p = problem.with_H(Hv)
    mesh = apriori_mesh(p, 1e-10)
    alone = solve_from(mesh, initial_state(mesh, leading_order_guess(p)), tol=1e-10)
    assert alone.newton.iterations <= 16
    direct = solve_direct(problem.with_H, hs, Hv, tol=1e-10)
    marched = march(problem.with_H, hs, [Hv], tol=1e-10)[0]
    m_d, m_m = direct.first_moment(), marched.first_moment()
    assert abs(m_d / m_m - 1.0) <= 1e-11 + 1e-15 / (H - 1.0)
    assert direct.error_estimate <= 1e-10
