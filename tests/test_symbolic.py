"""The SymPy derivations (ngf_spectral.symbolic.equations) and the NumPy formulas of rheology.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from ngf_spectral import (
    BETA_GLASS_BEADS,
    GLASS_BEADS,
    ConsistentRheology,
    JopRheology,
    LinearRheology,
    Material,
    hstop_empirical,
)
from ngf_spectral.symbolic import equations as S

RTOL = 1e-12
SETTINGS = settings(max_examples=30, deadline=None)


# --- every symbolic comparison ---------------------------------------------
@pytest.mark.parametrize("name", list(S.CHECKS))
def test_check(name: str) -> None:
    assert S.run_check(name) is True


def test_check_all_covers_every_check() -> None:
    results = S.check_all()
    assert set(results) == set(S.CHECKS)
    assert all(isinstance(v, bool) for v in results.values())


@pytest.mark.parametrize(
    ("check", "key", "wrong"),
    [
        ("eq11_hstop_jop", "eq11", lambda e: e * sp.sqrt(2)),
        ("eq16_consistent_rheology", "eq16", lambda e: e.subs(S.mu2, 2 * S.mu2)),
        ("eq18_scaled_problem", "eq18", lambda e: e.subs(S.beta, 2 * S.beta)),
        ("eq7_full_dynamics_jop", "eq7", lambda e: e.subs(S.b, 2 * S.b)),
        ("eq8_xi_jop", "eq8", lambda e: e.subs(S.A, 2 * S.A)),
        ("eq10_exponent", "eq10_exponent", lambda e: e + 1),
        ("eq15_inertial_number", "eq15", lambda e: e * 2),
    ],
)
def test_checks_detect_a_wrong_printed_form(monkeypatch, check, key, wrong) -> None:
    """Negative control: a corrupted reference makes the comparison fail."""
    forms = dict(S.paper_forms())
    forms[key] = wrong(forms[key])
    monkeypatch.setattr(S, "paper_forms", lambda: forms)
    assert S.CHECKS[check]() is False


def test_derived_forms() -> None:
    # a few closed forms, stated once more in the simplest terms
    assert sp.simplify(S.linear_mode_growth_rate("linear")
                       - (S.mu - S.mu_s - sp.pi**2 * S.A**2 * S.d**2 / (4 * S.H**2))) == 0
    assert S.vertical_eigenproblem().lam == -sp.pi**2 / (4 * S.H**2)
    assert S.velocity_and_froude().tall_froude == S.beta * S.R
    assert sp.simplify(S.B_exact(False) - 2 * sp.sqrt(S.phi * sp.cos(S.theta)) / (5 * S.beta)) == 0


def test_unknown_names() -> None:
    with pytest.raises(ValueError, match="rheology"):
        S.hstop_expression("bingham")
    with pytest.raises(ValueError, match="quantity"):
        S.lambdified("viscosity", "jop")


# --- the NumPy formulas of rheology.py against the lambdified SymPy ones ------
@st.composite
def materials(draw: st.DrawFn) -> Material:
    mu_s = draw(st.floats(0.2, 0.6))
    return Material(
        mu_s=mu_s,
        mu2=mu_s + draw(st.floats(0.05, 0.6)),
        b=draw(st.floats(0.3, 2.0)),
        A=draw(st.floats(0.2, 1.5)),
        phi=draw(st.floats(0.5, 0.65)),
    )


#: position strictly inside (theta_1, theta_2)
fractions = st.floats(1e-3, 1 - 1e-3)


def _theta_inside(mat: Material, u: float) -> float:
    return mat.theta1_deg + u * (mat.theta2_deg - mat.theta1_deg)


def _rheologies(mat: Material, beta: float, B_const: float):
    yield "linear", LinearRheology(mat)
    yield "jop", JopRheology(mat)
    yield "consistent", ConsistentRheology(mat, beta=beta)
    yield "consistent", ConsistentRheology(mat, B=B_const)


def _args(rh, mat: Material, mu: float) -> tuple[float, ...]:
    Bv = float(rh.B(mu)) if isinstance(rh, ConsistentRheology) else 1.0
    return (mu, mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, Bv)


def _close(actual: float, expected: float) -> None:
    assert math.isfinite(actual) and math.isfinite(expected)
    assert actual == pytest.approx(expected, rel=RTOL, abs=0.0)


@SETTINGS
@given(mat=materials(), u=fractions, beta=st.floats(0.05, 0.5), B_const=st.floats(1.0, 3.0))
def test_rheology_matches_symbolic(mat: Material, u: float, beta: float, B_const: float) -> None:
    theta = _theta_inside(mat, u)
    mu = math.tan(math.radians(theta))
    for name, rh in _rheologies(mat, beta, B_const):
        args = _args(rh, mat, mu)
        _close(float(rh.hstop(theta)), S.hstop_function(name)(*args))
        _close(float(rh.xi(mu)), S.xi_function(name)(*args))
        _close(float(rh.source(mu)), S.lambdified("source", name)(*args))
        _close(float(rh.I_loc(mu)), S.lambdified("I_loc", name)(*args))
        _close(float(rh.k(mu)), S.lambdified("k", name)(*args))
        a, bc = rh.steady_coefficients(theta)
        _close(a, S.lambdified("steady_a", name)(*args))
        _close(bc, S.lambdified("steady_b", name)(*args))
        # the stopping height is (pi/2) xi and the source k I_loc
        _close(float(rh.hstop(theta)), 0.5 * math.pi * float(rh.xi(mu)))
        _close(float(rh.source(mu)), float(rh.k(mu)) * float(rh.I_loc(mu)))


@SETTINGS
@given(mat=materials(), u=st.floats(1e-3, 1.0), beta=st.floats(0.05, 0.5))
def test_B_exact_matches_symbolic(mat: Material, u: float, beta: float) -> None:
    mu = u * mat.mu2 * 0.999  # any angle, B exact is defined everywhere
    rh = ConsistentRheology(mat, beta=beta)
    _close(float(rh.B(mu)), float(S.B_exact_function()(mu, mat.phi, beta)))


@SETTINGS
@given(mat=materials(), u=st.floats(0.02, 0.98))
def test_xi_and_source_below_mu_s(mat: Material, u: float) -> None:
    """Static side mu < mu_s: xi = A d/sqrt(|k I_loc|) (Eqs. 5, 8) and the source is negative."""
    mu = u * mat.mu_s
    for name, rh in (("linear", LinearRheology(mat)), ("jop", JopRheology(mat))):
        args = (mu, mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, 1.0)
        src = float(rh.source(mu))
        assert src < 0
        _close(src, S.lambdified("source", name)(*args))
        _close(float(rh.xi(mu)), S.xi_function(name)(*args))


@SETTINGS
@given(mat=materials(), u=fractions, L0=st.floats(0.5, 5.0))
def test_hstop_empirical_matches_eq14(mat: Material, u: float, L0: float) -> None:
    theta = _theta_inside(mat, u)
    expected = float(S.hstop_empirical_function()(math.radians(theta), mat.mu_s, mat.mu2, L0))
    _close(float(hstop_empirical(theta, mat, L0)), expected)


def test_vectorised_lambdified() -> None:
    mat = GLASS_BEADS
    theta = np.array([22.5, 24.0, 25.5, 27.0, 28.5, 30.0])
    mu = np.tan(np.radians(theta))
    rh = JopRheology(mat)
    got = S.hstop_function("jop")(mu, mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, 1.0)
    np.testing.assert_allclose(rh.hstop(theta), got, rtol=RTOL, atol=0)
    k = S.lambdified("k", "jop")(mu, mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, 1.0)
    assert k.shape == mu.shape and np.all(k == mat.b)


# --- the no-flow answers ------------------------------------------------------
@SETTINGS
@given(mat=materials(), below=st.floats(0.0, 5.0), above=st.floats(0.0, 5.0))
def test_no_flow_answers(mat: Material, below: float, above: float) -> None:
    t1, t2 = mat.theta1_deg, mat.theta2_deg
    for rh in (JopRheology(mat), ConsistentRheology(mat, beta=BETA_GLASS_BEADS),
               ConsistentRheology(mat, B=2.17), LinearRheology(mat)):
        assert rh.hstop(t1) == math.inf
        assert rh.hstop(t1 - below * (t1 - 0.1) / 5.0) == math.inf
        if not isinstance(rh, LinearRheology):
            assert rh.hstop(t2) == 0.0
            assert rh.hstop(min(t2 + above, 89.0)) == 0.0
        else:  # linear: every angle above theta_1 has a finite H_stop
            assert 0.0 < rh.hstop(min(t2 + above, 89.0)) < math.inf
    assert hstop_empirical(t1, mat) == math.inf
    assert hstop_empirical(t2, mat) == pytest.approx(0.0, abs=1e-12)
    assert hstop_empirical(min(t2 + above + 1e-6, 89.0), mat) == 0.0


def test_hstop_empirical_exactly_zero_at_theta2() -> None:
    mat = Material(mu_s=0.5, mu2=1.0, b=1.0, A=1.0)
    assert hstop_empirical(mat.theta2_deg, mat) == 0.0
