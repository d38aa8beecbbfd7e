"""A velocity-weakening layer (delta_mu > 0) is bistable between its fold H_stop and H_start:
solve_incline must neither return the unstable branch's tiny weakly nonlinear state just above
H_start (its onset is subcritical) nor report rest there without a word of the stable flow
beside it.  References: the branch traced through its fold by pseudo-arclength continuation
(analysis.hysteresis.flowing_branch), and the natural-parameter route (solve_direct) far above
the fold, both independent of the upper-branch Newton solve_incline now uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral import GLASS_BEADS, incline_curve, solve_incline
from ngf_spectral.analysis.hysteresis import flowing_branch, hstop_fold
from ngf_spectral.analysis.incline import incline_problem, unit_scaled
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.solvers.bvp import rescaled_state
from ngf_spectral.solvers.continuation import solve_direct

THETA = 24.0
RH = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
MU = math.tan(math.radians(THETA))


@pytest.fixture(scope="module")
def upper_branch() -> tuple[np.ndarray, np.ndarray, float, float]:
    """(H, Fr) of the stable (upper) branch from the arclength trace, H_stop (fold), H_start."""
    pt = hstop_fold(RH, THETA)
    tr = flowing_branch(RH, THETA, full=False)
    H = tr.H
    Fr = np.array([_fr(p) for p in tr.points])
    stable = tr.sigma < 0
    return H[stable], Fr[stable], pt.hstop_over_d, pt.hstart_over_d


def _fr(point: object) -> float:
    from ngf_spectral.solvers.bvp import froude_number

    return float(froude_number(point.mesh, point.g, MU))  # type: ignore[attr-defined]


def test_just_above_hstart_the_flow_is_the_upper_branch(upper_branch: tuple) -> None:
    H, Fr, hstop, hstart = upper_branch
    assert hstop < hstart
    f = solve_incline(RH, THETA, hstart * (1 + 1e-9))
    assert f.flowing and f.converged
    # a finite jump (subcritical onset), on the traced branch: not a 1e-11 weakly nonlinear state
    ref = float(np.interp(f.H_over_d, H[np.argsort(H)], Fr[np.argsort(H)]))
    assert f.Fr > 0.005 and abs(f.Fr - ref) / ref < 1e-2  # linear interpolation between traced points


def test_traced_points_recomputed(upper_branch: tuple) -> None:
    H, Fr, _, hstart = upper_branch
    above = np.flatnonzero(H > 1.05 * hstart)[:3]
    flows = incline_curve(RH, THETA, H[above])
    for f, fr in zip(flows, Fr[above], strict=True):
        assert f.flowing and abs(f.Fr - fr) / fr < 1e-8


def test_far_above_the_natural_parameter_route_agrees() -> None:
    p = incline_problem(RH, THETA, 10 * float(RH.hstop(THETA)))
    st = rescaled_state(solve_direct(unit_scaled(p).with_H, float(RH.hstop(THETA)), p.H), p)
    f = solve_incline(RH, THETA, p.H)
    assert abs(f.Fr - st.froude_number(MU)) / f.Fr < 1e-9


def test_bistable_band_reports_the_coexisting_flow(upper_branch: tuple) -> None:
    H, Fr, hstop, hstart = upper_branch
    band = np.flatnonzero((H > hstop) & (H < hstart))
    assert band.size >= 2
    i = band[band.size // 2]  # a traced stable point strictly inside the band
    rest = solve_incline(RH, THETA, float(H[i]))
    assert not rest.flowing and rest.Fr == 0.0
    assert rest.coexisting_Fr is not None and abs(rest.coexisting_Fr - Fr[i]) / Fr[i] < 1e-8
    assert "bistable" in rest.message and "H_start" in rest.message
    below = solve_incline(RH, THETA, 0.9 * hstop)
    assert not below.flowing and below.coexisting_Fr is None
    # the Jop law (delta_mu = 0) has no bistable band
    assert solve_incline(GLASS_BEADS, THETA, 0.95 * hstart).coexisting_Fr is None
