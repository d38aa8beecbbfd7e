"""Materials and rheologies: validation paths and closed forms checked against
independent formulas (the paper's printed Eq. 11, Eq. 14, Eq. 16)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral import (
    GLASS_BEADS,
    ConsistentRheology,
    JopRheology,
    LinearRheology,
    Material,
    hstop_empirical,
    make_rheology,
)

PAPER_ANGLES = (22.5, 24.0, 25.5, 27.0, 28.5, 30.0)


def eq11(theta_deg: float, m: Material = GLASS_BEADS) -> float:
    """Paper Eq. 11 as printed, in units of d."""
    t = math.tan(math.radians(theta_deg))
    return math.pi * m.A / 2 * math.sqrt((m.mu2 - t) / ((m.mu2 - m.mu_s) * (t - m.mu_s)))


@pytest.mark.parametrize("theta", PAPER_ANGLES)
def test_jop_hstop_is_eq11(theta: float) -> None:
    assert JopRheology(GLASS_BEADS).hstop(theta) == pytest.approx(eq11(theta), rel=1e-14)


@pytest.mark.parametrize("theta", PAPER_ANGLES)
def test_consistent_hstop_equals_jop(theta: float) -> None:
    # Eq. 17 changes only the g^2 term, so the stability argument is unchanged.
    for r in (ConsistentRheology(GLASS_BEADS), ConsistentRheology(GLASS_BEADS, B=2.17)):
        assert r.hstop(theta) == pytest.approx(eq11(theta), rel=1e-13)


def test_hstop_is_half_pi_xi() -> None:
    for r in (JopRheology(GLASS_BEADS), LinearRheology(GLASS_BEADS)):
        for theta in PAPER_ANGLES:
            mu = math.tan(math.radians(theta))
            assert r.hstop(theta) == pytest.approx(math.pi / 2 * r.xi(mu), rel=1e-14)


def test_xi_eq8_and_eq5() -> None:
    m = GLASS_BEADS
    mu = 0.5
    assert JopRheology(m).xi(mu) == pytest.approx(
        m.A * math.sqrt((m.mu2 - mu) / (m.delta_mu * abs(mu - m.mu_s))), rel=1e-14)
    assert LinearRheology(m).xi(mu) == pytest.approx(m.A / math.sqrt(abs(mu - m.mu_s)), rel=1e-14)
    # below mu_s too (|mu - mu_s|)
    assert JopRheology(m).xi(0.3) == pytest.approx(
        m.A * math.sqrt((m.mu2 - 0.3) / (m.delta_mu * abs(0.3 - m.mu_s))), rel=1e-14)


def test_consistent_rheology_eq16() -> None:
    m = GLASS_BEADS
    for B in (None, 2.17):
        r = ConsistentRheology(m, B=B)
        for mu in (0.4, 0.5, 0.6):
            Bv = r.B(mu)
            expected = 2 * math.sqrt(m.delta_mu) / (math.pi * m.A * Bv) * math.sqrt(
                (mu - m.mu_s) / (m.mu2 - mu))
            assert r.I_loc(mu) == pytest.approx(expected, rel=1e-13)
            # k I_loc = (pi A / 2 H_stop)^2, Eq. 17's linear term
            hs = m.A * math.pi / 2 * math.sqrt((m.mu2 - mu) / (m.delta_mu * (mu - m.mu_s)))
            assert r.k(mu) * r.I_loc(mu) == pytest.approx((math.pi * m.A / (2 * hs)) ** 2, rel=1e-13)


def test_exact_B_matches_jop_constant_for_glass_beads() -> None:
    # 2 sqrt(phi cos theta)/(5 beta) over the flowing range brackets B = 2.17.
    r = ConsistentRheology(GLASS_BEADS)
    Bs = [r.B(math.tan(math.radians(t))) for t in np.linspace(21.0, 32.7, 20)]
    assert min(Bs) < 2.17 < max(Bs)
    assert max(Bs) / min(Bs) < 1.06


def test_jop_unified_form_matches_eq7() -> None:
    m = GLASS_BEADS
    r = JopRheology(m)
    mu = 0.45
    # Eq. 7: coefficient of g is -Delta mu (mu_s - mu)/(mu2 - mu); of g^2 is b mu sqrt(...)
    assert r.source(mu) == pytest.approx(-m.delta_mu * (m.mu_s - mu) / (m.mu2 - mu), rel=1e-14)
    assert r.k(mu) == m.b


def test_hstop_limits_are_answers() -> None:
    jop = JopRheology(GLASS_BEADS)
    assert jop.hstop(GLASS_BEADS.theta1_deg) == math.inf
    assert jop.hstop(GLASS_BEADS.theta2_deg) == 0.0
    assert jop.hstop(15.0) == math.inf
    assert jop.hstop(GLASS_BEADS.theta2_deg + 1e-9) == 0.0
    assert jop.hstop(45.0) == 0.0
    lin = LinearRheology(GLASS_BEADS)
    assert math.isfinite(lin.hstop(45.0)) and lin.hstop(45.0) > 0
    assert np.all(np.isfinite(jop.hstop(np.array(PAPER_ANGLES))))


def test_empirical_eq14() -> None:
    m = GLASS_BEADS
    for t in PAPER_ANGLES:
        mu = math.tan(math.radians(t))
        assert hstop_empirical(t) == pytest.approx(1.65 * ((m.mu2 - m.mu_s) / (mu - m.mu_s) - 1), rel=1e-14)
    assert hstop_empirical(20.0) == math.inf
    assert hstop_empirical(40.0) == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mu_s": -0.1}, "mu_s"),
        ({"mu_s": float("nan")}, "mu_s"),
        ({"mu2": 0.3}, "mu2"),
        ({"b": 0.0}, "b"),
        ({"A": -1.0}, "A"),
        ({"A": float("inf")}, "A"),
        ({"phi": 1.5}, "phi"),
        ({"phi": 0.0}, "phi"),
        ({"rho_s": -5.0}, "rho_s"),
        ({"d": 0.0}, "d"),
        ({"mu_s": "0.3"}, "mu_s"),
    ],
)
def test_material_validation(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        GLASS_BEADS.replace(**kwargs)


@pytest.mark.parametrize("theta", [0.0, -3.0, 90.0, 120.0, float("nan"), float("inf")])
def test_angle_validation(theta: float) -> None:
    with pytest.raises(ValueError, match="theta_deg"):
        JopRheology(GLASS_BEADS).hstop(theta)


def test_mu_validation_and_factory() -> None:
    with pytest.raises(ValueError, match="mu"):
        JopRheology(GLASS_BEADS).I_loc(0.7)
    with pytest.raises(ValueError, match="rheology"):
        make_rheology("bingham", GLASS_BEADS)
    with pytest.raises(ValueError, match="beta"):
        ConsistentRheology(GLASS_BEADS, beta=-1.0)
    with pytest.raises(ValueError, match="not both"):
        ConsistentRheology(GLASS_BEADS, beta=0.1, B=2.0)
    assert make_rheology("consistent", GLASS_BEADS, B=2.17).B(0.5) == 2.17


def test_material_is_frozen() -> None:
    with pytest.raises(AttributeError):
        GLASS_BEADS.A = 1.0  # type: ignore[misc]


# -- the source's inverse and derivatives (calibration) ------------------------------------
def _builtins() -> list:
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    m = GLASS_BEADS
    return [LinearRheology(m), JopRheology(m), ConsistentRheology(m), ConsistentRheology(m, B=2.17),
            VelocityWeakeningRheology(m, delta_mu=0.05)]


@pytest.mark.parametrize("rh", _builtins(), ids=lambda r: r.name)
def test_source_inverse_closed_forms_against_bisection(rh) -> None:
    """The closed forms of the built-in rheologies against the base class's bisection
    (an independent route through their own source), and source(inverse(s)) = s."""
    from ngf_spectral.model.rheology import Rheology

    s = np.array([0.0, 1e-9, 1e-3, 0.05, 0.7, 12.0, 3e4])
    mu = np.asarray(rh.source_inverse(s))
    np.testing.assert_allclose(mu, Rheology.source_inverse(rh, s), rtol=4e-16, atol=0)
    # away from the ends of the range (where an ulp of mu is a large part of mu - mu_s or mu2 - mu)
    inside = (s >= 1e-3) & (s <= 12.0)
    np.testing.assert_allclose(np.asarray(rh.source(mu[inside])), s[inside], rtol=1e-13)
    assert mu[0] == rh.mu_min and np.all(np.diff(mu) > 0) and np.all(mu < rh.mu_max)
    with pytest.raises(ValueError, match="valid range"):
        rh.source_inverse(-1.0)


@pytest.mark.parametrize("rh", _builtins(), ids=lambda r: r.name)
def test_source_gradients_closed_forms_against_differences(rh) -> None:
    """d source/d p and (d mu/d s, d mu/d p) in closed form against the base class's
    differences (central, of the rheology rebuilt with each parameter moved)."""
    from ngf_spectral.model.rheology import Rheology

    names = ["A", "mu_s", "mu2", "b", *rh.parameters()]
    mu = np.array([0.40, 0.45, 0.55, 0.60])
    # (the differences' truncation error grows as mu nears mu2: 2e-8 at mu = 0.6)
    np.testing.assert_allclose(rh.source_gradient(mu, names), Rheology.source_gradient(rh, mu, names),
                               rtol=1e-7, atol=1e-9)
    s = np.array([0.01, 0.2, 3.0])
    d_s, d_p = rh.source_inverse_gradient(s, names)
    ref_s, ref_p = Rheology.source_inverse_gradient(rh, s, names)
    np.testing.assert_allclose(d_s, ref_s, rtol=1e-7)
    np.testing.assert_allclose(d_p, ref_p, rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError, match="not a parameter"):
        rh.source_gradient(mu, ["nope"])


def test_generic_inverse_of_a_power_law() -> None:
    """A user-style rheology (source c ((mu - mu_s)/c)^(1/n), no upper limit): the default
    inverse and derivatives against the closed forms worked out by hand."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from user_rheology import PowerLawRheology

    c, n = 0.7, 0.6
    rh = PowerLawRheology(GLASS_BEADS, c=c, n=n)
    s = np.array([1e-6, 0.03, 0.5, 40.0])
    x = (s / c) ** n  # (mu - mu_s)/c
    mu_ref = GLASS_BEADS.mu_s + c * x
    np.testing.assert_allclose(rh.source_inverse(s), mu_ref, rtol=1e-15)
    # the differences below step mu_s by 4e-6: keep mu - mu_s well above that
    s, x, mu_ref = s[1:], x[1:], mu_ref[1:]
    # source = c X^(1/n), X = (mu - mu_s)/c: d/dc = (1 - 1/n) X^(1/n), d/dn = -c X^(1/n) ln X / n^2
    mu = mu_ref
    X = (mu - GLASS_BEADS.mu_s) / c
    ref = np.stack([(1 - 1 / n) * X ** (1 / n), -c * X ** (1 / n) * np.log(X) / n**2, -(X ** (1 / n - 1)) / n], axis=1)
    np.testing.assert_allclose(rh.source_gradient(mu, ["c", "n", "mu_s"]), ref, rtol=1e-7, atol=1e-12)
    d_s, d_p = rh.source_inverse_gradient(s, ["mu_s"])
    np.testing.assert_allclose(d_s, n * c * x / s, rtol=1e-6)  # mu - mu_s = c (s/c)^n: d mu/ds = n (mu - mu_s)/s
    np.testing.assert_allclose(d_p[:, 0], 1.0, rtol=1e-6)


def test_a_subclass_with_its_own_source_gets_the_generic_inverse() -> None:
    """Overriding ``source`` of a built-in switches its inverse and derivatives to the defaults
    (the closed forms would invert the wrong function)."""

    class Doubled(JopRheology):
        def source(self, mu):  # type: ignore[no-untyped-def]
            return 2.0 * np.asarray(super().source(mu))

    rh = Doubled(GLASS_BEADS)
    s = np.array([0.1, 1.0])
    np.testing.assert_allclose(rh.source_inverse(s), JopRheology(GLASS_BEADS).source_inverse(s / 2), rtol=1e-15)
    np.testing.assert_allclose(rh.source_gradient(np.array([0.5]), ["mu2"]),
                               2 * JopRheology(GLASS_BEADS).source_gradient(np.array([0.5]), ["mu2"]), rtol=1e-8)
