"""Exchange of stability at H_stop (transcritical bifurcation).

Reference: at a transcritical bifurcation the eigenvalue of the bifurcating branch is
minus that of the trivial state to leading order, sigma_flow = -sigma_static
(1 + O(R - 1)); the static rate is the closed form of Eq. 10's exponent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.analysis.stability import stability_exchange

THETA = 24.0


@pytest.fixture(scope="module")
def table():
    hs = JopRheology(GLASS_BEADS).hstop(THETA)
    R = np.array([0.5, 0.9, 0.99, 1.001, 1.01, 1.05, 1.2, 2.0, 5.0])
    return stability_exchange(GLASS_BEADS, THETA, R * hs), R


def test_static_rate_is_eq10(table) -> None:
    t, _ = table
    jop = JopRheology(GLASS_BEADS)
    src = jop.source(math.tan(math.radians(THETA)))
    exact = src - GLASS_BEADS.A**2 * math.pi**2 / (4 * t.H_over_d**2)
    assert np.allclose(t.static_growth_rate, exact, rtol=1e-10, atol=1e-13)


def test_exchange_of_stability(table) -> None:
    t, R = table
    below = R < 1
    assert np.all(t.static_growth_rate[below] < 0) and not np.any(t.flowing_exists[below])
    assert np.all(np.isnan(t.flowing_growth_rate[below]))
    above = R > 1
    assert np.all(t.static_growth_rate[above] > 0) and np.all(t.flowing_exists[above])
    assert np.all(t.flowing_growth_rate[above] < 0)


def test_transcritical_eigenvalue_mirror(table) -> None:
    t, R = table
    near = (R > 1) & (R < 1.06)
    ratio = -t.flowing_growth_rate[near] / t.static_growth_rate[near]
    # 1 + O(R - 1): the deviation must shrink with R - 1 (at most ~ 3 (R - 1) here)
    assert np.all(np.abs(ratio - 1) < 3 * (R[near] - 1) + 1e-6)
    assert abs(ratio[0] - 1) < abs(ratio[-1] - 1)


def test_table_carries_resolution_and_errors(table) -> None:
    t, _ = table
    assert np.all(t.N > 0) and np.all(t.error_estimate < 1e-9)
    assert t.hstop_over_d == pytest.approx(JopRheology(GLASS_BEADS).hstop(THETA), rel=1e-14)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="H_over_d"):
        stability_exchange(GLASS_BEADS, THETA, [-1.0])
    with pytest.raises(ValueError, match="theta_deg"):
        stability_exchange(GLASS_BEADS, 95.0, [1.0])
