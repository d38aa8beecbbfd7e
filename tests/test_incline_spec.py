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


def test_figure_data_take_an_incline_or_the_loose_arguments() -> None:
    """profile_sets, hstop_curves, phase_map: an Incline and the equivalent loose arguments give
    identical results; an Incline's BCs are used (H_stop against the Chebyshev eigen solver)."""
    from ngf_spectral.analysis.hstop_curves import hstop_curves
    from ngf_spectral.analysis.phase_map import phase_map
    from ngf_spectral.analysis.profiles import profile_sets
    from ngf_spectral.results import values_equal

    lin = Incline.build(M, "linear")
    assert values_equal(hstop_curves(lin, theta_deg=[22.0, 25.0], robin_ells=(1.0,)),
                        hstop_curves(M, theta_deg=[22.0, 25.0], robin_ells=(1.0,), rheology="linear"))
    loose = profile_sets(25.0, R=(1.5,), z_tops=(0.0,), samples=5, material=M, rheology="linear")[0]
    assert values_equal(profile_sets(25.0, R=(1.5,), z_tops=(0.0,), samples=5, material=lin)[0], loose)
    robin = Incline.build(M, z_top=0.0, base="robin:1")
    a = phase_map([24.0, 27.0], 3, material=robin)
    assert values_equal(a, phase_map([24.0, 27.0], 3, z_top=0.0, base="robin:1"))
    for t, hs in zip((24.0, 27.0), a.hstop, strict=True):
        assert hs == pytest.approx(hstop_chebyshev(robin.problem(t, 1.0), rtol=1e-12), rel=1e-10)
    # the grid's flows are the incline's (continuation there, a direct solve here; phase_map's tol 1e-8)
    assert a.Fr[-1, 0] == pytest.approx(solve_incline(robin, 24.0, float(a.H[-1, 0])).Fr, rel=1e-8)
    assert profile_sets(24.0, R=(2.0,), z_tops=(0.0,), samples=5, material=robin)[0].hstop_over_d == a.hstop[0]
    with pytest.raises(ValueError, match="z_top = 1.0 conflicts with the Incline"):
        phase_map([24.0], 3, material=robin, z_top=1.0)


def test_bad_incline_inputs_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="z_top"):
        Incline(JopRheology(M), z_top=-1.0)
    with pytest.raises(ValueError, match="rheology must be a Rheology"):
        Incline(M)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="H_over_d"):
        Incline(JopRheology(M)).theta_stop([10.0, -1.0])


# -- the steady coefficients kept per (rheology, angle) (issue 23) ---------------------
def _jop_coefficients(material, theta: float) -> tuple[float, float]:
    """Eq. 7 with Eq. 9 written out for Jop's law: ``a = b I0 (mu - mu_s)/((mu2 - mu) A^2)``,
    ``b_g = b mu/(A^2 sqrt(phi cos theta))`` (``I0 = (mu2 - mu_s)/b``, ``k = b``)."""
    mu = math.tan(math.radians(theta))
    I0 = (material.mu2 - material.mu_s) / material.b
    a = material.b * I0 * (mu - material.mu_s) / ((material.mu2 - mu) * material.A ** 2)
    return a, material.b * mu / (material.A ** 2 * math.sqrt(material.phi * math.cos(math.radians(theta))))


def test_kept_coefficients_follow_the_rheology_and_the_angle() -> None:
    """Interleaved materials, laws and angles: each problem has its own closed-form a and b
    (a value kept for another rheology or angle would fail here), and the incline's z_top."""
    other = M.replace(mu_s=M.mu_s * 1.01, A=M.A * 1.3)
    for _ in range(2):  # the second round reads what the first kept
        for mat in (M, other, M):
            for theta in (24.0, 25.0, 24.0):
                for z_top in (0.5, 0.0):
                    p = Incline(JopRheology(mat), z_top).problem(theta, 7.0)
                    a, b = _jop_coefficients(mat, theta)
                    assert p.a == pytest.approx(a, rel=1e-13) and p.b == pytest.approx(b, rel=1e-13)
                    assert p.z_top == z_top and p.kappa == mat.A ** 2
    # another law of the same material: Eq. 6, a = (mu - mu_s)/A^2 (k = b, I_loc = (mu - mu_s)/b)
    from ngf_spectral.model.rheology import LinearRheology

    for rh in (JopRheology(M), LinearRheology(M), JopRheology(M)):
        p = Incline(rh).problem(24.0, 7.0)
        mu = math.tan(math.radians(24.0))
        want = (mu - M.mu_s) / M.A ** 2 if isinstance(rh, LinearRheology) else _jop_coefficients(M, 24.0)[0]
        assert p.a == pytest.approx(want, rel=1e-13)


_K_FACTOR = [1.0]


class _GlobalRateJop(JopRheology):
    """Jop's law with ``k`` scaled by a module global: a user's class whose coefficients depend
    on more than its attributes (so they must be computed on every call)."""

    name = "global_rate_jop"

    def k(self, mu):  # type: ignore[no-untyped-def]
        return _K_FACTOR[0] * np.asarray(super().k(mu))


def test_a_users_class_is_not_kept() -> None:
    try:
        first = Incline(_GlobalRateJop(M)).problem(24.0, 7.0)
        _K_FACTOR[0] = 2.0
        second = Incline(_GlobalRateJop(M)).problem(24.0, 7.0)
    finally:
        _K_FACTOR[0] = 1.0
    # Jop's source k I_loc is its own closed form (a unchanged); b = k mu/(A^2 sqrt(phi cos)) doubles
    a, b = _jop_coefficients(M, 24.0)
    assert first.a == pytest.approx(a, rel=1e-13) and second.a == pytest.approx(a, rel=1e-13)
    assert first.b == pytest.approx(b, rel=1e-13) and second.b == pytest.approx(2.0 * b, rel=1e-13)


def test_a_small_angle_warns_once() -> None:
    """incline_problem checks theta once (it warned twice: its own check and Incline.problem's)."""
    from ngf_spectral.errors import AngleUnitWarning

    with pytest.warns(AngleUnitWarning) as record:
        p = incline_problem(JopRheology(M), 0.42, 10.0)
    assert len([w for w in record if issubclass(w.category, AngleUnitWarning)]) == 1
    assert p.a < 0 and p.b == 0.0  # below theta_1: rest, a = source/A^2 < 0


def test_kept_inclines_follow_their_arguments() -> None:
    """Incline.build keeps what it built by its arguments (issue 23): each build below equals the
    incline constructed field by field from the same arguments, in any order of calls, and an
    argument refused once (a bool z_top, beta with Jop) is refused every time."""
    from ngf_spectral.model.problem import NEUMANN, parse_bc
    from ngf_spectral.model.rheology import ConsistentRheology, LinearRheology

    other = M.replace(A=M.A * 1.2)
    cases = [(M, None, None, 0.5, "neumann", "dirichlet"), (other, None, None, 0.5, "neumann", "dirichlet"),
             (M, "linear", None, 0.5, "neumann", "dirichlet"), (M, "consistent", 0.2, 0.5, "neumann", "dirichlet"),
             (M, "consistent", 0.3, 0.5, "neumann", "dirichlet"), (M, None, None, 0.0, "neumann", "dirichlet"),
             (M, None, None, -0.0, "neumann", "dirichlet"), (M, None, None, 1, "robin:2", "dirichlet"),
             (M, None, None, 0.5, NEUMANN, "robin:0.5")]
    laws = {None: JopRheology, "linear": LinearRheology}
    for _ in range(2):
        for mat, law, beta, z_top, surface, base in cases:
            built = Incline.build(mat, law, beta=beta, z_top=z_top, surface=surface, base=base)
            rh = ConsistentRheology(mat, beta=beta) if law == "consistent" else laws[law](mat)
            assert built == Incline(rh, z_top, parse_bc(surface), parse_bc(base))
            assert math.copysign(1.0, built.z_top) == math.copysign(1.0, z_top)
    Incline.build(M, z_top=1), Incline.build(M, z_top=1.0)  # (True == 1 == 1.0 as keys)
    with pytest.raises(ValueError, match="z_top"):
        Incline.build(M, z_top=True)
    for _ in range(2):
        with pytest.raises(ValueError, match="beta"):
            Incline.build(M, "jop", beta=0.2)
