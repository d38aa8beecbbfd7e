"""The long-wave threshold scans from the incline's own H_stop, whatever its fluidity BCs.

It used Eq. 11 (the paper's BCs) for every incline: with a Dirichlet surface, whose H_stop is
twice Eq. 11's (lambda_1 = (pi/H)^2 instead of (pi/2H)^2), the scan started on layers at rest
and failed.  The reference here is that closed form, and the sign change of c2 across each
neutral thickness found (the long-wave expansion solved on either side).
"""

from __future__ import annotations

import math

import pytest

from ngf_spectral import GLASS_BEADS, Incline, make_rheology
from ngf_spectral.analysis import surface_waves as aw


def test_threshold_with_a_dirichlet_surface_starts_at_its_hstop() -> None:
    rh = make_rheology("jop", GLASS_BEADS)
    inc = Incline(rh, surface="dirichlet")
    theta = 25.0
    mu = math.tan(math.radians(theta))
    eq11 = 0.5 * math.pi * GLASS_BEADS.A * math.sqrt(
        (GLASS_BEADS.mu2 - mu) / ((GLASS_BEADS.mu2 - GLASS_BEADS.mu_s) * (mu - GLASS_BEADS.mu_s)))
    res = aw.wave_threshold(inc, theta, H_max=30.0, scan_points=6)
    assert res.hstop_over_d[0] == pytest.approx(2.0 * eq11, rel=1e-13)
    neutral = res.neutral_H_over_d[0]
    assert neutral.size >= 1 and neutral[0] > res.hstop_over_d[0]
    for H in neutral:
        below = aw.long_wave(inc, theta, H * (1 - 1e-5)).c2
        above = aw.long_wave(inc, theta, H * (1 + 1e-5)).c2
        assert below * above < 0
    # the paper's BCs: Eq. 11 itself, bit for bit as before
    assert aw.wave_threshold(rh, theta, H_max=30.0, scan_points=6).hstop_over_d[0] == rh.hstop(theta)
