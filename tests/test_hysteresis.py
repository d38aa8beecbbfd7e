"""H_start, H_stop (the fold), stability along the branch, normal form, thick layers (issue 13)."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from ngf_spectral.analysis import hysteresis as hy
from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.solvers.continuation import march
from ngf_spectral.solvers.eigen import spectrum
from ngf_spectral.solvers.fold import leading_eigenvalue

RH = VelocityWeakeningRheology(GLASS_BEADS, 0.02)


@pytest.fixture(scope="module")
def point24() -> hy.HysteresisPoint:
    return hy.hstop_fold(RH, 24.0, full_branch=True)


def _shooting_hstop(rh: VelocityWeakeningRheology, theta: float, z_top: float,
                    ell_base: float = 0.0) -> tuple[float, float]:
    """Independent reference (Neumann surface): shoot from the surface, g(0) = g0, g'(0) = 0, to the
    first depth where the base condition g + ell g' = 0 holds; H_stop = min over g0 of that depth
    (scipy DOP853 + bounded Brent)."""
    lt = rh.local_term(theta)
    assert lt is not None

    def depth(g0: float) -> float:
        def rhs(z: float, y: np.ndarray) -> list[float]:
            return [y[1], -float(lt.value(np.array(y[0]), np.array(math.sqrt(z + z_top))))]

        def hit(z: float, y: np.ndarray) -> float:
            return y[0] + ell_base * y[1]
        hit.terminal = True  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (0.0, 500.0), [g0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15, events=hit)
        return float(sol.t_events[0][0])

    res = minimize_scalar(depth, bounds=(1e-3, 0.3), method="bounded", options={"xatol": 1e-9})
    return float(res.fun), float(res.x)


def test_delta_mu_zero_gives_eq11_for_both() -> None:
    jop = JopRheology(GLASS_BEADS)
    rh0 = VelocityWeakeningRheology(GLASS_BEADS, 0.0)
    for th in (22.0, 24.0, 27.0):
        for bcs in (("neumann", "dirichlet"), ("robin:0.7", "robin:0.3")):
            p = hy.hstop_fold(rh0, th, surface=bcs[0], base=bcs[1])
            ref = stopping_height(jop, th, surface=bcs[0], base=bcs[1]).hstop_over_d
            assert p.hstart_over_d == p.hstop_over_d == ref
    assert hy.hstop_fold(rh0, 24.0).hstop_over_d == jop.hstop(24.0)
    assert hy.hstop_fold(rh0, 20.0).hstop_over_d == math.inf


def test_hstart_is_eq11_for_every_delta_mu() -> None:
    for dm in (0.0, 0.01, 0.05):
        rh = VelocityWeakeningRheology(GLASS_BEADS, dm)
        assert hy.hstart(rh, 25.0)[0] == JopRheology(GLASS_BEADS).hstop(25.0)
        assert hy.hstart(rh, 20.5)[0] == math.inf


def test_fold_agrees_with_independent_shooting(point24: hy.HysteresisPoint) -> None:
    assert point24.method == hy.METHOD_FOLD and point24.converged
    ref, g0 = _shooting_hstop(RH, 24.0, 0.5)
    assert abs(point24.hstop_over_d - ref) <= 1e-8 * ref
    assert point24.hstop_error <= 1e-9 * ref
    assert point24.fold is not None
    assert abs(float(point24.fold.g[0]) - g0) <= 1e-3 * g0  # same state (g0 is flat at the minimum)
    assert point24.hstop_over_d < point24.hstart_over_d


def test_fold_with_a_robin_base_agrees_with_shooting() -> None:
    p = hy.hstop_fold(RH, 24.0, base="robin:0.5")
    ref, _ = _shooting_hstop(RH, 24.0, 0.5, ell_base=0.5)
    assert p.converged and abs(p.hstop_over_d - ref) <= 1e-8 * ref
    assert p.hstop_over_d < p.hstart_over_d == stopping_height(JopRheology(GLASS_BEADS), 24.0,
                                                               base="robin:0.5").hstop_over_d
    z0 = hy.hstop_fold(RH, 24.0, z_top=0.0)  # the exact problem (z^-1/2 coefficient): converges too
    assert z0.converged and z0.hstop_error <= 1e-9 * z0.hstop_over_d < z0.hstop_over_d < z0.hstart_over_d


def test_fold_agrees_with_the_turning_point_of_the_continuation(point24: hy.HysteresisPoint) -> None:
    tr = point24.trace
    assert tr is not None and len(tr.turning_points) == 1
    F = point24.hstop_over_d
    assert np.all(tr.H >= F * (1 - 1e-12))  # no point of the branch below the fold
    # pseudo-arclength turning points converge to the fold as the step shrinks (like ds^2: 6.25x
    # for a 2.5x shorter step; measured 9x and 16x).  Steps 0.02 and 0.008 (0.01 and 0.004 before,
    # twice the points: 1.9 s of trace, now 1.0 s): the coarse one's vertex bound, 2e-4 F at 0.01,
    # is 5e-4 F at 0.02 (a ds^2 error would be 8e-4 F)
    errs = []
    for ds_max in (0.02, 0.008):
        t = hy.flowing_branch(RH, 24.0, full=False, ds_max=ds_max)
        i = t.turning_points[0]
        H = t.H
        g0 = np.array([p.g[0] for p in t.points[i - 1 : i + 2]])
        c = np.polyfit(g0, H[i - 1 : i + 2], 2)  # parabola H(g(0)) through the turn: vertex
        errs.append((float(H.min()) - F, abs(c[2] - c[1] ** 2 / (4 * c[0]) - F)))
    assert 0 <= errs[0][0] <= 1e-3 * F and errs[0][1] <= 5e-4 * F
    assert 0 <= errs[1][0] <= errs[0][0] / 4 and errs[1][1] <= errs[0][1] / 4


def test_stability_along_both_parts_of_the_branch(point24: hy.HysteresisPoint) -> None:
    tr, fold = point24.trace, point24.fold
    assert tr is not None and fold is not None
    i = tr.turning_points[0]
    sig = tr.sigma
    assert np.all(sig[: i] < 0)          # upper branch: stable
    assert np.all(sig[i + 1 :] > 0)      # lower branch: unstable
    # the leading eigenvalue crosses zero at the fold
    lam = leading_eigenvalue(fold.mesh, fold.u)
    assert abs(lam) <= 1e-9 * abs(fold.mesh.problem.a)
    # resolved (two-mesh) spectra agree with the monitored ones
    for j in (1, len(tr.points) - 2):
        p = tr.points[j]
        sp = spectrum(p.mesh.problem, lambda z, p=p: p.mesh.evaluate(p.g, z), modes=1)
        assert abs(sp.leading - p.sigma) <= 1e-8 * abs(p.sigma)
    # the lower branch ends at rest at H_start
    assert tr.stop_reason.startswith("left the flowing branch")
    assert abs(tr.points[-1].H - point24.hstart_over_d) <= 5e-2 * point24.hstart_over_d


def test_normal_form_against_mpmath_and_the_branch(point24: hy.HysteresisPoint) -> None:
    nf = hy.normal_form(RH, 24.0)
    assert nf.subcritical and nf.c2_sign_closed_form == 1.0
    # closed-form integrand: c2 = K2 int cos^3(pi z/2H)/sqrt(z + z_top) dz / (H/2)
    lt = RH.local_term(24.0)
    assert lt is not None
    m = GLASS_BEADS
    mu = math.tan(math.radians(24.0))
    K2 = lt.K * lt.c_I * (mu - m.mu2 + RH.alpha * m.I0 / RH.I_w)
    Hs = nf.hstart
    mp.mp.dps = 30
    ref = K2 * mp.quad(lambda z: mp.cos(mp.pi * z / (2 * Hs)) ** 3 / mp.sqrt(z + 0.5), [0, Hs]) / (Hs / 2)
    assert abs(nf.c2 - float(ref)) <= 1e-11 * abs(float(ref))
    assert abs(nf.lambda1_H - math.pi**2 / (2 * Hs**3)) <= 1e-8 * nf.lambda1_H  # lambda_1 = a - (pi/2H)^2
    # the lower branch near H_start has the normal form's amplitude (phi = cos, max at the surface)
    tr = point24.trace
    assert tr is not None
    near = [p for p in tr.points[tr.turning_points[0] + 1 :] if p.H > 0.97 * Hs]
    assert near
    for p in near:
        ratio = float(p.g[0]) / nf.amplitude(p.H)
        assert abs(ratio - 1) <= 8 * (Hs - p.H) / Hs
    # Jop (delta_mu = 0): supercritical, and the amplitude matches the continuation's onset state
    nf0 = hy.normal_form(VelocityWeakeningRheology(GLASS_BEADS, 0.0), 24.0)
    assert not nf0.subcritical and nf0.c2 < 0 and nf0.c2_sign_closed_form == -1.0
    p0 = incline_problem(JopRheology(GLASS_BEADS), 24.0, Hs)
    H1 = Hs * (1 + 1e-3)
    st0 = march(p0.with_H, Hs, [H1])[0]
    assert abs(st0.g_surface / nf0.amplitude(H1) - 1) <= 5e-3


@settings(max_examples=6, deadline=None)
@given(st.floats(0.005, 0.05), st.floats(21.5, 28.0))
def test_hstop_below_hstart_and_subcritical(delta_mu: float, theta: float) -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, delta_mu)
    p = hy.hstop_fold(rh, theta)
    assert p.converged and p.method == hy.METHOD_FOLD
    assert 0 < p.hstop_over_d < p.hstart_over_d < math.inf
    nf = hy.normal_form(rh, theta)
    assert nf.subcritical and nf.c2_sign_closed_form == 1.0


def test_curves_continue_the_fold_to_the_traced_values(point24: hy.HysteresisPoint) -> None:
    """hysteresis_curves traces the first angle and continues the fold from it: each angle's
    H_stop equals hstop_fold's (a full branch trace, then the fold Newton) to 1e-13 relative
    (measured 2e-15), the continued points carry no trace; b and phi other than glass beads'
    go through the canonical scale (thresholds independent of them, module notes)."""
    th = [23.0, 24.0, 26.0]
    c = hy.hysteresis_curves(RH, th)
    assert c.converged and c.points[0].trace is not None
    assert all(p.trace is None and p.fold is not None for p in c.points[1:])
    assert c.hstop_over_d[1] == pytest.approx(point24.hstop_over_d, rel=1e-13)
    for p in (c.points[0], c.points[2]):
        assert p.hstop_over_d == pytest.approx(hy.hstop_fold(RH, p.theta_deg).hstop_over_d, rel=1e-13)
    other = VelocityWeakeningRheology(GLASS_BEADS.replace(b=0.5, phi=0.4), 0.02)
    c2 = hy.hysteresis_curves(other, th[:2])
    assert c2.points[1].trace is None
    assert np.allclose(c2.hstop_over_d, c.hstop_over_d[:2], rtol=1e-10, atol=0.0)


def test_gap_closes_as_delta_mu_goes_to_zero() -> None:
    Hs = hy.hstart(RH, 24.0)[0]
    dms = (0.02, 0.01, 0.005, 0.0025)
    gaps = [Hs - hy.hstop_fold(VelocityWeakeningRheology(GLASS_BEADS, dm), 24.0).hstop_over_d for dm in dms]
    assert gaps[0] > gaps[1] > gaps[2] > gaps[3] > 0
    # linearly: the slope gap/delta_mu settles (measured 18.1, 19.7, 20.6, 21.1 d)
    slopes = [g / dm for g, dm in zip(gaps, dms, strict=True)]
    assert abs(slopes[3] / slopes[2] - 1) < abs(slopes[2] / slopes[1] - 1) < 0.1


def test_thick_layers_below_theta1_flow_but_never_start() -> None:
    theta_M, err = hy.maxwell_angle(RH)
    # independent: the Maxwell area by mpmath at 30 digits vanishes at theta_M
    m = GLASS_BEADS
    mu_M = math.tan(math.radians(theta_M))
    Iu = RH.I_branches(mu_M)[1]
    mp.mp.dps = 30

    def integrand(i: mp.mpf) -> mp.mpf:
        x = i / RH.I_w
        mul = m.mu_s + m.delta_mu * i / (m.I0 + i) - RH.alpha * x / (1 + x) ** 2
        return i * (m.I0 + i) * (mu_M - mul)

    area = mp.quad(integrand, [0, RH.I_m, Iu])
    scale = mp.quad(lambda i: i * (m.I0 + i) * abs(mu_M - m.mu_s), [0, Iu])
    assert abs(float(area / scale)) <= 1e-10
    assert RH.theta_stop_inf_deg < theta_M < RH.theta_start_inf_deg
    # between theta_M and theta_1: H_start = inf, H_stop finite, growing towards theta_M
    hs = [hy.hstop_fold(RH, th) for th in (20.6, 20.3)]
    for p in hs:
        assert p.hstart_over_d == math.inf and math.isfinite(p.hstop_over_d) and p.converged
    assert hs[1].hstop_over_d > hs[0].hstop_over_d


def test_no_thick_flowing_layer_between_theta_m_and_the_maxwell_angle() -> None:
    theta_M, _ = hy.maxwell_angle(RH)
    th = 0.5 * (RH.theta_stop_inf_deg + theta_M)
    p = hy.hstop_fold(RH, th)
    assert p.method == hy.METHOD_NO_FLOW and p.hstop_over_d == math.inf and p.hstart_over_d == math.inf
    # just above theta_M thick layers flow, and H_stop grows without bound as theta -> theta_M
    H = [hy.hstop_fold(RH, theta_M + d).hstop_over_d for d in (0.08, 0.03)]
    assert 20 < H[0] < H[1] < math.inf


def test_figures_draw(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ngf_spectral.plotting.hysteresis_figure import (
        plot_hysteresis_branch,
        plot_hysteresis_curves,
    )
    from ngf_spectral.plotting.reproduce import FIGURE_NAMES

    assert {"hysteresis_curves", "hysteresis_branch"} <= set(FIGURE_NAMES)
    data = hy.hysteresis_figure_data((0.02,), 3)
    assert data.converged and np.all(data.curves[0].hstop_over_d < np.where(
        np.isfinite(data.curves[0].hstart_over_d), data.curves[0].hstart_over_d, np.inf))
    b = hy.branch_froude(RH, 24.0)
    assert b.Fr[0] > 0 and np.any(b.sigma > 0) and np.any(b.sigma < 0)
    for name, fig in (("c", plot_hysteresis_curves(data)), ("b", plot_hysteresis_branch(b))):
        fig.savefig(tmp_path / f"{name}.png", dpi=40)
        assert (tmp_path / f"{name}.png").stat().st_size > 1000


def test_thick_layer_asymptote_h_stop_times_distance_to_maxwell() -> None:
    """H_stop (mu - mu_M)/C -> 1 as theta -> theta_M.  The fold is constructed at theta_M + 0.03
    (the branch the test above built) and continued in the angle from there to theta_M + 0.01
    (hysteresis_curves: the same H_stop as a constructed fold to 1e-13, as
    test_curves_continue_the_fold_to_the_traced_values checks; a construction at + 0.01 was 3/4
    of this test's time)."""
    mu_M, C = hy.thick_layer_constant(RH)
    theta_M, _ = hy.maxwell_angle(RH)
    assert math.tan(math.radians(theta_M)) == mu_M  # the same Maxwell angle
    ds = (0.03, 0.02, 0.014, 0.01)
    curves = hy.hysteresis_curves(RH, [theta_M + d for d in ds])
    assert curves.converged
    errs = [float(h) * (math.tan(math.radians(theta_M + d)) - mu_M) / C - 1
            for d, h in zip(ds, curves.hstop_over_d, strict=True)]
    # leading order only: the relative correction shrinks (measured 0.77 -> 0.30; 0.10 at d = 0.003)
    assert 0 < errs[-1] < 0.35 and errs[-1] < 0.5 * errs[0]
    assert all(a > b for a, b in zip(errs[:-1], errs[1:], strict=True))


def test_solve_incline_above_hstart_finds_the_stable_upper_branch() -> None:
    """Above H_start, rest is unstable and the only stable steady state is the upper flowing branch:
    solve_incline (Newton from its tall-layer predictor) must land on it -- the state the fold's
    pseudo-arclength trace reaches, checked by the growth rate and the profile -- never Fr = 0."""
    from ngf_spectral.analysis.hysteresis import flowing_branch
    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.solvers.eigen import spectrum

    f = solve_incline(RH, 24.0, 5.0)
    assert f.flowing and f.Fr > 0
    sigma = spectrum(f.state.problem, f.state, modes=1).leading
    top = flowing_branch(RH, 24.0, H_top=5.0, full=False).points[0]
    assert top.H == 5.0 and sigma < 0
    assert sigma == pytest.approx(top.sigma, rel=1e-9)
    g_trace = top.mesh.evaluate(top.g, f.z)
    assert np.max(np.abs(g_trace - f.g)) <= 1e-8 * np.max(np.abs(f.g))


def test_maxwell_angle_is_kept_per_law() -> None:
    """maxwell_angle is kept per law (issue 23: every hstop_fold asked for it again): the kept value
    is the computed one, for a law with other b and phi too (theta_M does not depend on them), and
    laws that differ in delta_mu or width alone are told apart."""
    from ngf_spectral.analysis.hysteresis import _maxwell_angle_of

    other = VelocityWeakeningRheology(GLASS_BEADS.replace(b=0.5, phi=0.4), 0.02)
    assert hy.maxwell_angle(other) == hy.maxwell_angle(RH) == _maxwell_angle_of.__wrapped__(GLASS_BEADS, 0.02, 1.0)
    wide = hy.maxwell_angle(VelocityWeakeningRheology(GLASS_BEADS, 0.02, 2.0))
    deeper = hy.maxwell_angle(VelocityWeakeningRheology(GLASS_BEADS, 0.03))
    assert len({hy.maxwell_angle(RH)[0], wide[0], deeper[0]}) == 3


def test_hstop_fold_solves_growth_rates_only_up_to_their_sign_change() -> None:
    """Each growth rate on the trace is a dense eigen-solve (issue 23): hstop_fold asks for those
    around the fold in order and stops at the first sign change, and a branch that meets rest does
    not ask for its last point's; the fold is the one the independent shooting gives (the
    neighbouring tests), its start between the two points whose rates change sign."""
    from ngf_spectral.analysis.weakening_branch import weakening_branch

    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.03)
    p = hy.hstop_fold(rh, 24.0)
    br = weakening_branch(rh, 24.0, scaled=True)
    (i,) = br.trace.turning_points
    solved = [k for k, q in enumerate(br.trace.points) if "value" in q.leading_rate.__dict__]
    assert br.reaches_rest and p.converged and p.hstop_over_d < p.hstart_over_d
    assert solved == list(range(i - 2, solved[-1] + 1)) and solved[-1] <= i + 3
    last = [br.trace.points[k].sigma for k in solved[-2:]]
    assert np.sign(last[0]) != np.sign(last[1])  # the first sign change ends the solves
    assert all(np.sign(br.trace.points[k].sigma) == np.sign(br.trace.points[i - 2].sigma) for k in solved[:-1])
