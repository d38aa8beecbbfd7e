"""The hysteresis loop by the method of lines (issue 13, step 7)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ngf_spectral.analysis import hysteresis as hy
from ngf_spectral.analysis import hysteresis_loop as hl
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

RH = VelocityWeakeningRheology(GLASS_BEADS, 0.02)


def test_static_angles_invert_the_two_curves() -> None:
    thr = hl.angle_thresholds(RH, 3.0)
    assert thr.converged
    assert abs(JopRheology(GLASS_BEADS).hstop(thr.theta_start_deg) - 3.0) <= 1e-13 * 3.0
    # the theta-fold at fixed H is a point of the H-fold curve: H_stop(theta_stop(H)) = H
    assert abs(hy.hstop_fold(RH, thr.theta_stop_deg).hstop_over_d - 3.0) <= 1e-9 * 3.0
    # and Brent on H_stop(theta) - H, an independent root: H_stop by the H-fold continued in the
    # angle from 22.6 deg (hysteresis_curves; the same H_stop as a constructed fold to 1e-13,
    # tests/test_hysteresis.py), instead of a branch constructed at each of Brent's 7 angles (4x the time)
    def gap(t: float) -> float:
        curves = hy.hysteresis_curves(RH, [22.6, t])
        assert curves.converged and curves.points[1].trace is None  # continued, not constructed
        return float(curves.hstop_over_d[1]) - 3.0

    ref = brentq(gap, 22.4, 22.8, xtol=1e-12)
    assert abs(thr.theta_stop_deg - ref) <= 1e-9
    assert thr.theta_stop_deg < thr.theta_start_deg


def test_dynamic_angles_bracket_and_converge() -> None:
    conv = hl.loop_convergence(RH, 3.0, (4e-3, 1e-3), dtheta=0.01)
    assert conv.converged
    thr = conv.thresholds
    for lp in conv.loops:
        assert lp.theta_stop_dyn < thr.theta_stop_deg < thr.theta_start_deg < lp.theta_start_dyn
    sd, pd = conv.start_delay, conv.stop_delay
    assert sd[1] < sd[0] and pd[1] < pd[0]
    # the start delay scales like sqrt(rate) (linear instability from a fixed seed): 4x slower, 2x closer
    assert abs(sd[0] / sd[1] - 2.0) <= 0.15
    # the stop delay shrinks at least like rate^(1/2) (saddle-node passage: r^(2/3) asymptotically)
    assert pd[0] / pd[1] >= 2.0 - 0.15
    # every ramp starts from the seed floor and ends where it falls through g_c (an event)
    for lp in conv.loops:
        assert math.isclose(lp.amp_down[-1], 1e-2, rel_tol=1e-6) and float(np.max(lp.amp_down)) > 0.1
        assert math.isclose(lp.amp_up[-1], 1e-2, rel_tol=1e-6)
        assert math.isclose(float(np.min(lp.amp_up)), 1e-6, rel_tol=1e-9)
        assert lp.error_estimate < 1e-8


def test_continuous_ramp_agrees_with_a_staircase_of_evolve_calls() -> None:
    """The event-located start angle against the method of lines run as a staircase (the
    angle held for dtheta/r at each step, :func:`evolve`, the implementation before issue 23):
    they agree to the staircase's own resolution, dtheta (0.04 deg up, 0.1 deg down: the delays
    at this rate are 1.4 and 0.6 deg)."""
    from ngf_spectral.analysis.incline import incline_problem
    from ngf_spectral.solvers.dynamics import evolve
    from ngf_spectral.spectral.collocation import Mesh

    H, rate, dtheta, g_c = 3.0, 4e-3, 0.04, 1e-2
    thr_start = 23.405727024989453  # Eq. 11 inverted (test_static_angles_invert_the_two_curves)
    lp = hl.ramp_loop(RH, H, thr_start - 0.1, thr_start + 3.0, rate, dtheta=0.01)
    p = incline_problem(RH, thr_start, H)
    mesh = Mesh(p, [0.0, 1.0], 20, "sqrt")
    g = 1e-6 * np.cos(0.5 * math.pi * mesh.z / H)
    theta = thr_start  # the first staircase step starts where rest turns unstable
    while float(np.max(g)) <= g_c:
        theta += dtheta
        g = evolve(incline_problem(RH, theta, H), g, dtheta / rate, mesh=mesh).g_final
    assert abs(theta - lp.theta_start_dyn) <= dtheta
    dtheta = 0.1
    while float(np.max(g)) >= g_c:
        theta -= dtheta
        g = evolve(incline_problem(RH, theta, H), g, dtheta / rate, mesh=mesh).g_final
    assert abs(theta - lp.theta_stop_dyn) <= 2 * dtheta
