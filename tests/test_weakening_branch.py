"""The velocity-weakening branch by construction (issue 20) against an independent shooting
reference (tests/weakening_reference.py: DOP853 from the free surface, Sturm's test for
stability; nothing of the package's solvers).

The default run checks the issue's points and one fuzzed layer; ``HYPOTHESIS_PROFILE=deep``
fuzzes delta_mu, width, theta, H, z_top and the base condition (a few seconds per input).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from weakening_reference import RTOL, Law, Layer

from ngf_spectral.analysis import hysteresis as hy
from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.analysis.weakening_branch import tall_layer_state, weakening_states
from ngf_spectral.model.rheology import GLASS_BEADS as G
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

#: Measured: the shooting reference's Fr moves by <= 2.2e-11 between DOP853 at rtol 1e-10 and 2.3e-14,
#: Radau and LSODA (delta_mu 0.25, 24 deg, z_top 0, H = 0.97 H_start, the unstable state at Fr 1.4e-4).
#: Over that layer and 40 random ones of the fuzz's ranges, 57 of the reference's 59 states (19 unstable;
#: Fr 9e-5 to 2.1) are on the branch, within 1.1e-11 (the other two are not on it at all: a trace that
#: ended just after the fold, and a state at Fr 5e-6 beyond the trace's last point).  TOL leaves 1e4.
TOL = 1e-7
DEEP = settings().max_examples > 50


def _layer(dm: float, width: float, theta: float, z_top: float = 0.5, ell: float = 0.0) -> Layer:
    return Layer(Law(G.mu_s, G.mu2, G.b, G.A, G.phi, dm, width), theta, z_top, ell)


@pytest.fixture(scope="module")
def issue_layer() -> tuple[Layer, list[tuple[float, float, bool]]]:
    L = _layer(0.1, 1.0, 30.0)
    return L, L.states(0.8, n=60)


def test_bistable_point_has_its_coexisting_flow(issue_layer) -> None:
    """solve_incline(V(GLASS_BEADS, 0.1), 30, 0.8) said rest with coexisting_Fr = None."""
    L, ref = issue_layer
    stable = [fr for _, fr, ok in ref if ok]
    assert len(ref) == 2 and len(stable) == 1  # the reference sees the unstable lower state too
    f = solve_incline(VelocityWeakeningRheology(G, 0.1), 30.0, 0.8)
    assert not f.flowing and f.coexisting_Fr is not None
    assert abs(f.coexisting_Fr - stable[0]) <= TOL * stable[0]
    assert "H_start" in f.message and "bistable" in f.message


def test_above_hstart_the_flow_is_found(issue_layer) -> None:
    """solve_incline(V(GLASS_BEADS, 0.1), 30, 1.0) raised 'no flowing state found'."""
    L, _ = issue_layer
    ref = [fr for _, fr, ok in L.states(1.0, n=60) if ok]
    f = solve_incline(VelocityWeakeningRheology(G, 0.1), 30.0, 1.0)
    assert f.flowing and f.converged and len(ref) == 1
    assert abs(f.Fr - ref[0]) <= TOL * ref[0]


def test_fold_where_the_search_failed(issue_layer) -> None:
    """hstop_fold was NaN at delta_mu = 0.1, 30 deg; the fold against the reference's min depth."""
    L, ref = issue_layer
    (g_lo, _, _), (g_hi, _, _) = sorted(ref)
    H_ref = L.fold_between(g_lo, g_hi, 5.0)
    p = hy.hstop_fold(VelocityWeakeningRheology(G, 0.1), 30.0)
    assert p.converged and p.method == hy.METHOD_FOLD
    assert abs(p.hstop_over_d - H_ref) <= TOL * H_ref
    assert p.hstop_error <= 1e-8 * H_ref


def test_ds_max_is_validated_and_does_not_move_the_fold() -> None:
    rh = VelocityWeakeningRheology(G, 0.02)
    with pytest.raises(ValueError, match="ds_max"):
        hy.hstop_fold(rh, 24.0, ds_max=5.0)
    a, b = hy.hstop_fold(rh, 24.0, ds_max=0.04), hy.hstop_fold(rh, 24.0, ds_max=0.01)
    assert abs(a.hstop_over_d - b.hstop_over_d) <= 1e-9 * a.hstop_over_d


def test_an_unknown_angle_is_not_an_answer(monkeypatch) -> None:
    """A branch that cannot be built is 'unknown' (not converged, inf error) in the curves, and the
    curves' error estimate counts it (it was 0.0 with every H_stop NaN)."""
    from ngf_spectral.errors import ConvergenceError

    def fail(*a, **k):
        raise ConvergenceError("forced")

    monkeypatch.setattr(hy, "weakening_branch", fail)
    c = hy.hysteresis_curves(VelocityWeakeningRheology(G, 0.1), [30.0])
    assert not c.converged and c.error_estimate == math.inf
    assert c.points[0].method == hy.METHOD_UNKNOWN and "forced" in c.points[0].message


@settings(max_examples=max(1, settings().max_examples // 4))
@given(dm=st.floats(0.05, 0.25), theta=st.floats(24.0, 32.0), u=st.floats(0.6, 1.4),
       z_top=st.sampled_from([0.5, 0.0, 0.25]), ell=st.sampled_from([0.0, 0.0, 0.5]),
       width=st.sampled_from([1.0, 0.5, 2.0] + ([20.0] if DEEP else [])))
# the unstable state near rest whose g the Chebyshev tail passed at N = 102 with Fr 1.3e-7 off (claimed
# 5e-12); weakening_states now checks each state against a 1.5 times finer solve
@example(dm=0.25, theta=24.0, u=0.97, z_top=0.0, ell=0.0, width=1.0)
def test_states_match_the_shooting_reference(dm, theta, u, z_top, ell, width) -> None:
    """Every state the reference finds at H (stable or not) is on the constructed branch, with its
    stability, and solve_incline reports the stable one (as the flow or as the coexisting flow)."""
    rh = VelocityWeakeningRheology(G, dm, width)
    base = f"robin:{ell:g}" if ell else "dirichlet"
    Hs = hy.hstart(rh, theta, base=base)[0]
    if not math.isfinite(Hs):
        return
    H = u * Hs
    L = _layer(dm, width, theta, z_top, ell)
    ref = L.states(H, n=60)
    mu = math.tan(math.radians(theta))
    got = weakening_states(rh, theta, H, z_top=z_top, base=base)
    stable_fr = [fr for _, fr, ok in ref if ok and fr < 1e-6]  # the stable Fr, trusted (see below)
    for g0, fr, stable in ref:
        if fr < 1e-6:  # this close to rest (< ~1e-4 H_start away) the reference's g0 grid ends
            continue
        # One shot from the surface amplifies DOP853's local errors into the profile by up to
        # L.amplification (1.2e12 for the upper state at delta_mu 0.25, width 20, u = 1: its Fr was
        # 0.2 % off, 33.896 against 33.975 from the package, from solve_bvp with 1.7e5 nodes and from
        # multiple shooting, to 1e-15).  The root g0 stays good (2e-14 there: depth(g0) is as steep),
        # so where Fr cannot be trusted to TOL/10 the state is matched by its surface fluidity instead.
        kappa = L.amplification(g0, H)
        trusted = kappa * RTOL <= 0.1 * TOL
        if trusted:
            value, ref_value = (lambda s: s.state.froude_number(mu)), fr
        else:
            value, ref_value = (lambda s: s.state.g_surface), g0
        match = [s for s in got if abs(value(s) - ref_value) <= TOL * ref_value]
        assert match, f"reference state Fr = {fr!r}, g0 = {g0!r} not on the branch ({[value(s) for s in got]})"
        assert match[0].stable == stable
        # and its own error estimate owns up to the error: within 10x (Fr is an integral of g, whose
        # relative error the estimate is; g0's error is taken relative to max g, like the estimate), above the reference's own spread (2.2e-11,
        # measured), which grows near rest like DOP853's rtol 1e-12 over H_start/|H_start - H|
        # (depth(g0) flattens there): delta_mu 0.0664, 24 deg, u = 0.998, the lower state, 2.8e-10 at
        # rtol 1e-12 but 1.7e-13 at 2.3e-14; and with the amplification (5e-11 at width 1)
        err = abs(value(match[0]) - ref_value) / (ref_value if trusted else match[0].state.max_g)
        spread = max(1e-10, 1e-12 / abs(1.0 - u)) if u != 1.0 else 1e-10
        spread = max(spread, kappa * RTOL if trusted else 0.0)
        assert err <= 10.0 * match[0].state.error_estimate + spread, (err, match[0].state.error_estimate)
        if stable:  # where the reference's Fr is not good to TOL, that of the state matched by its g0
            stable_fr.append(fr if trusted else match[0].state.froude_number(mu))
    stable_ref = sorted(stable_fr)
    f = solve_incline(rh, theta, H, z_top=z_top, base=base)
    shown = f.Fr if f.flowing else f.coexisting_Fr
    if not stable_ref:
        assert shown is None
    else:
        assert shown is not None and any(abs(shown - fr) <= TOL * fr for fr in stable_ref)


# The two states the deep fuzz missed (issue 20's rule: never the wrong branch silently).
# (a) delta_mu 0.09665, 25.845 deg, z_top 0: the trace's step after the fold jumped to a sign-changing
#     solution at H = 2.65 d and the trace, ending at the fold (H = 1.28 d, far from H_start = 1.84 d),
#     was taken for one that met rest: the unstable lower state at 0.8 H_start was missing.
# (b) delta_mu 0.107, 31.79 deg, z_top 0.25, width 2: the lower state at 0.9995 H_start (Fr 5.3e-6)
#     lies between the trace's last point (0.986 H_start) and rest, and before the onset trace's first
#     point (0.99 H_start): on neither trace.
# (c) delta_mu 0.10792, 25.154 deg, z_top 0, width 20: after a second fold the trace came back down to
#     rest from above H_start and its steps collapsed 1e-5 H_start from it (not a jump): the branch was
#     "incomplete" and weakening_states raised.  A width-20 branch costs seconds: deep profile only.
@pytest.mark.parametrize("dm, width, theta, z_top, u", [
    (0.09665, 1.0, 25.845, 0.0, 0.8), (0.107, 2.0, 31.79, 0.25, 0.9995),
    pytest.param(0.10792185726633526, 20.0, 25.1540406668595, 0.0, 0.6942337904626946,
                 marks=pytest.mark.skipif(not DEEP, reason="a width-20 branch: HYPOTHESIS_PROFILE=deep"))])
def test_lower_states_near_the_fold_and_near_rest_are_found(dm, width, theta, z_top, u) -> None:
    rh = VelocityWeakeningRheology(G, dm, width)
    H = u * hy.hstart(rh, theta)[0]
    ref = _layer(dm, width, theta, z_top).states(H, n=30)  # the same two states as n = 60 to 12 digits
    assert len(ref) == 2 and sum(ok for _, _, ok in ref) == 1  # a stable upper and an unstable lower state
    mu = math.tan(math.radians(theta))
    got = weakening_states(rh, theta, H, z_top=z_top)
    assert len(got) == 2
    for _, fr, stable in ref:
        match = [s for s in got if abs(s.state.froude_number(mu) - fr) <= TOL * fr]
        assert match and match[0].stable == stable, (fr, [s.state.froude_number(mu) for s in got])


# The deep fuzz's two width-20 failures (delta_mu 0.25 and 0.132, 24 deg, z_top 0.5, H = H_start) were
# the reference's: its one shot from the surface amplifies local errors by 1.2e12 and 2.3e6 (v = dg/dg0
# grows that much), so its upper-state Fr was 0.2 % and 1.6e-9 off.  A third method settles it: multiple
# shooting of the package's profile (10 DOP853 shots at rtol 1e-13, each short enough to amplify little)
# closes to 1e-13 of max g and gives its Fr to 2e-15; scipy's solve_bvp (1.7e5 nodes, tol 1e-11) to 1e-15.
def test_the_ill_conditioned_upper_state_at_width_20() -> None:
    """The package's upper state (tall_layer_state: weakening_states' upper state at this H to 4e-16,
    measured, at ~6 s for the whole branch) against the reference's root g0 and multiple shooting."""
    dm, theta, z_top = 0.25, 24.0, 0.5
    rh = VelocityWeakeningRheology(G, dm, 20.0)
    H = hy.hstart(rh, theta)[0]
    L = _layer(dm, 20.0, theta, z_top)
    mu = math.tan(math.radians(theta))
    g = tall_layer_state(rh, theta, H, z_top=z_top)
    assert g.converged and g.error_estimate <= 1e-12
    # the reference's root g0 is good (a relative 2e-14), its Fr is not: it says so itself.  (The
    # bracket, 1e-8 about the package's g0, only spares the 30-shot grid of L.states, which finds
    # the same root, 54.2137061079928, the package's 54.2137061079938.)
    z_max = 1.5 * H + 5.0
    g0 = brentq(lambda g: min(L.shoot(g, z_max).depth, z_max) - H, g.g_surface * (1 - 1e-8),
                g.g_surface * (1 + 1e-8), xtol=1e-14 * g.g_surface, rtol=1e-13)
    assert abs(g.g_surface / g0 - 1.0) <= 1e-12
    assert L.amplification(g0, H) * RTOL > 1e-3
    z = np.linspace(0.0, H, 11)
    defect, moment = L.segment_shots(z, g(z), g.mesh.evaluate(g.w, z))
    assert defect <= 1e-11
    assert abs(g.froude_number(mu) / (mu * moment / H**1.5) - 1.0) <= 1e-12


def test_a_branch_that_meets_rest_is_the_onset_branch() -> None:
    """Where the tall layer's trace meets rest, the branch from onset is not traced again (issue 23:
    it was the same curve backwards, the larger half of a branch's cost): the onset state lies on
    the trace.  Checked against the onset branch traced in full as before (white-box: the module's
    own onset start and trace): at every 6th of its points below the trace's top, its state is one
    of weakening_states' there (Fr to 1e-9; both solved to 1e-10 or better)."""
    import dataclasses

    from ngf_spectral.analysis import weakening_branch as wb
    from ngf_spectral.model.problem import parse_bc
    from ngf_spectral.solvers.bvp import solve_from

    dm, theta = 0.02, 24.0
    rh = VelocityWeakeningRheology(G, dm)  # glass beads' b and phi: the scaled units are the user's
    br = wb.weakening_branch(rh, theta)
    assert br.converged and br.reaches_rest and br.onset_trace is None and "is this one" in br.message
    hs = br.hstart_over_d
    first, direction = wb._onset_start(rh, theta, hs, 0.5, parse_bc("neumann"), parse_bc("dirichlet"))
    full = wb._onset_trace(first, direction, hs, br.H_top, 0.04, float(np.max(br.trace.points[0].g)))
    assert full.converged and full.turning_points  # through the fold, up to the tall layer
    mu = math.tan(math.radians(theta))
    checked = 0
    for p in full.points[::6]:
        if p.H >= br.H_top:
            continue
        fr = solve_from(p.mesh, p.u, tol=1e-11, max_n=384).froude_number(mu)
        got = [s.state.froude_number(mu) for s in weakening_states(rh, theta, p.H)]
        assert any(abs(f - fr) <= 1e-9 * fr for f in got), (p.H, fr, got)
        checked += 1
    assert checked >= 8
    # the comparison of the onset state with the trace tells another state from it
    pts = [*br.trace.points, wb._rest_point(br.trace.points[-1], hs)]
    family = br.trace.points[0].mesh.problem.with_H
    assert wb._carries(pts, family, first) is not None
    assert wb._carries(pts, family, dataclasses.replace(first, u=1.001 * first.u)) is None
