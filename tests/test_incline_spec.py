"""The Incline spec: H_stop (vectorised, any BCs), theta_stop, the static rate, and the thin conveniences.

References: Eq. 11 written out by hand for Jop's law, ``H_stop = (pi A/2)/sqrt(b I0 (mu - mu_s)/(mu2 - mu))``;
the power law's closed form (tests/user_rheology.py); the Chebyshev eigen solver for Robin
BCs (an independent discretisation); round trips H_stop(theta_stop(H)) = H.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from user_rheology import PowerLawRheology, hstop_closed_form

from ngf_spectral import GLASS_BEADS, Incline, JopRheology, RobinBC, solve_incline
from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.solvers.eigen import hstop_chebyshev, spectrum

M = GLASS_BEADS


def _eq11_jop(theta: float) -> float:
    mu = math.tan(math.radians(theta))
    I0 = (M.mu2 - M.mu_s) / M.b
    return 0.5 * math.pi * M.A / math.sqrt(M.b * I0 * (mu - M.mu_s) / (M.mu2 - mu))


def test_hstop_vectorised_against_eq11_and_limits() -> None:
    """Array in, arrays out, each point Eq. 11 by hand (1e-14); the limits inf and 0 exactly."""
    inc = Incline(JopRheology(M))
    th = np.array([[20.0, 22.5], [26.0, 33.5]])
    h = inc.hstop(th)
    assert h.hstop_over_d.shape == th.shape and h.error_estimate.shape == th.shape
    assert h.hstop_over_d[0, 0] == math.inf and h.hstop_over_d[1, 1] == 0.0
    for t, v in ((22.5, h.hstop_over_d[0, 1]), (26.0, h.hstop_over_d[1, 0])):
        assert v == pytest.approx(_eq11_jop(t), rel=1e-14)
    one = inc.hstop(24.0)
    assert isinstance(one.hstop_over_d, float) and one.hstop_over_d == pytest.approx(_eq11_jop(24.0), rel=1e-14)
    assert one.hstop_over_d == stopping_height(JopRheology(M), 24.0).hstop_over_d  # the convenience is the spec


@pytest.mark.parametrize("base", [RobinBC(0.5), RobinBC(2.0)])
def test_hstop_robin_against_chebyshev(base: RobinBC) -> None:
    """Robin base: the policy's closed-form root against the Chebyshev eigen solver (1e-9)."""
    inc = Incline(JopRheology(M), base=base)
    h = inc.hstop(25.0).hstop_over_d
    ref = hstop_chebyshev(inc.problem(25.0, 1.0), rtol=1e-11)
    assert h == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("base", ["dirichlet", "robin:1"])
def test_theta_stop_inverts_hstop_for_a_user_rheology(base: str) -> None:
    """theta_stop(H) of the power law: H_stop(theta_stop(H)) = H (1e-11), and for the paper's BCs
    the power law's own closed form gives H back (independent of the toolkit's policy)."""
    rh = PowerLawRheology(M, c=2.0, n=0.5)
    inc = Incline(rh, base=base)
    H = np.array([5.0, 20.0, 80.0])
    th = inc.theta_stop(H)
    assert th.shape == H.shape and np.all(np.diff(th) < 0) and np.all(th > M.theta1_deg)
    back = inc.hstop(th).hstop_over_d
    np.testing.assert_allclose(back, H, rtol=1e-11)
    if base == "dirichlet":
        np.testing.assert_allclose([hstop_closed_form(M, 2.0, 0.5, float(t)) for t in th], H, rtol=1e-11)
    assert isinstance(inc.theta_stop(20.0), float)


def test_static_rate_closed_form_matches_the_eigenproblem() -> None:
    """kappa (a - (pi/2H)^2) against the Chebyshev spectrum of rest (1e-10 relative); its sign is H vs H_stop."""
    inc = Incline(JopRheology(M))
    hs = inc.hstop(24.0).hstop_over_d
    for H in (0.5 * hs, 2.0 * hs):
        rate = inc.static_rate(24.0, H)
        ref = spectrum(inc.problem(24.0, H), modes=1).leading
        assert rate == pytest.approx(ref, rel=1e-10)
        assert (rate > 0) == (H > hs)


def test_the_loose_arguments_build_the_same_incline() -> None:
    """solve_incline(incline, ...) is solve_incline(material, ..., rheology=, z_top=, base=)."""
    inc = Incline.build(M, "consistent", beta=0.2, z_top=0.0, base="robin:1")
    assert inc == Incline(inc.rheology, 0.0, base=RobinBC(1.0))
    a = solve_incline(inc, 25.0, 30.0)
    b = solve_incline(M, 25.0, 30.0, rheology="consistent", beta=0.2, z_top=0.0, base="robin:1")
    assert a.Fr == b.Fr and a.incline == inc
    assert incline_problem(inc.rheology, 25.0, 30.0, z_top=0.0, base="robin:1") == inc.problem(25.0, 30.0)
    with pytest.raises(ValueError, match="z_top = 1.0 conflicts with the Incline"):
        solve_incline(inc, 25.0, 30.0, z_top=1.0)


def test_bad_incline_inputs_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="z_top"):
        Incline(JopRheology(M), z_top=-1.0)
    with pytest.raises(ValueError, match="rheology must be a Rheology"):
        Incline(M)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="H_over_d"):
        Incline(JopRheology(M)).theta_stop([10.0, -1.0])
