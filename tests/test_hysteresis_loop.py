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
    # and Brent on H_stop(theta) - H, an independent root
    ref = brentq(lambda t: hy.hstop_fold(RH, t).hstop_over_d - 3.0, 22.4, 22.8, xtol=1e-12)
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
    # every ramp ends at rest and starts from the seed floor
    for lp in conv.loops:
        assert lp.amp_down[-1] < 1e-2 < float(np.max(lp.amp_down))
        assert math.isclose(float(np.min(lp.amp_up)), 1e-6, rel_tol=0.5)
