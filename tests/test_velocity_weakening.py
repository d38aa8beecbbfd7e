"""The velocity-weakening rheology and its SymPy derivation (issue 13, step 2)."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from ngf_spectral.analysis.incline import incline_problem, solve_incline
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.symbolic import velocity_weakening as svw


def test_delta_mu_zero_is_the_jop_law_exactly() -> None:
    vw, jop = VelocityWeakeningRheology(GLASS_BEADS, 0.0), JopRheology(GLASS_BEADS)
    assert vw.alpha == 0.0 and vw.local_term(24.0) is None
    I = np.logspace(-6, 2, 50)
    m = GLASS_BEADS
    np.testing.assert_array_equal(vw.mu_loc(I), m.mu_s + m.delta_mu * I / (m.I0 + I))
    for th in (22.0, 24.0, 28.0):
        assert incline_problem(vw, th, 20.0) == incline_problem(jop, th, 20.0)
        assert vw.hstop(th) == jop.hstop(th)
    # every existing Fr number: the same code path, bit for bit
    assert solve_incline(vw, 24.0, 20.0).Fr == solve_incline(GLASS_BEADS, 24.0, 20.0).Fr


@settings(max_examples=25, deadline=None)
@given(st.floats(1e-3, 0.1), st.floats(0.3, 5.0))
def test_minimum_is_mu_s_minus_delta_mu(delta_mu: float, width: float) -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, delta_mu, width)
    assert 0.0 < rh.I_m < rh.I_w
    assert abs(float(rh.mu_loc(rh.I_m)) - rh.mu_m) <= 1e-14
    assert abs(float(rh.mu_loc(rh.I_m, 1))) <= 1e-10
    I = np.concatenate([np.linspace(0, 5 * rh.I_w, 4001), np.logspace(-1, 6, 200)])
    mu = rh.mu_loc(I)
    assert float(np.min(mu)) >= rh.mu_m - 1e-15  # the global minimum
    assert float(rh.mu_loc(0.0)) == GLASS_BEADS.mu_s
    assert abs(float(rh.mu_loc(1e9)) - GLASS_BEADS.mu2) < 1e-8
    # perturbation of the Jop law is O(delta_mu) uniformly (continuity at delta_mu = 0)
    jop = GLASS_BEADS.mu_s + GLASS_BEADS.delta_mu * I / (GLASS_BEADS.I0 + I)
    assert float(np.max(np.abs(mu - jop))) <= rh.alpha / 4 + 1e-15
    assert rh.alpha <= 4 * (GLASS_BEADS.delta_mu + delta_mu)


def test_derivatives_against_mpmath() -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    m = GLASS_BEADS
    mp.mp.dps = 30

    def mu_loc(i: mp.mpf) -> mp.mpf:
        x = i / rh.I_w
        return m.mu_s + m.delta_mu * i / (m.I0 + i) - rh.alpha * x / (1 + x) ** 2

    for i in (1e-4, 0.01, 0.05, 0.7):
        for k in (0, 1, 2):
            ref = float(mp.diff(mu_loc, mp.mpf(i), k))
            assert abs(float(rh.mu_loc(i, k)) - ref) <= 1e-13 * max(1.0, abs(ref))


def test_local_term_derivatives_against_mpmath() -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.03, 2.0)
    lt = rh.local_term(23.0)
    assert lt is not None
    mp.mp.dps = 30
    for g, s in ((0.01, 0.7), (0.2, 1.5), (0.9, 4.0)):
        def f(gg: mp.mpf, s: float = s) -> mp.mpf:
            I = lt.c_I * gg / s
            x = I / lt.Iw
            mul = lt.mu_s + lt.dmu * I / (lt.I0 + I) - lt.alpha * x / (1 + x) ** 2
            return lt.K * gg * (lt.I0 + I) * (lt.mu - mul)
        for k, meth in ((0, lt.value), (1, lt.dg), (2, lt.dgg)):
            ref = float(mp.diff(f, mp.mpf(g), k))
            got = float(meth(np.array(g), np.array(s)))
            assert abs(got - ref) <= 1e-12 * max(1.0, abs(ref))


def test_homogeneous_branches_and_their_stability() -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    mu = 0.5 * (rh.mu_m + GLASS_BEADS.mu_s)
    lo, hi = rh.I_branches(mu)
    assert 0 < lo < rh.I_m < hi
    for i in (lo, hi):
        assert abs(float(rh.mu_loc(i)) - mu) <= 1e-15
    assert float(rh.mu_loc(lo, 1)) < 0 < float(rh.mu_loc(hi, 1))  # lower unstable, upper stable
    assert math.isnan(rh.I_branches(0.45)[0])  # above mu_s rest is unstable: no lower branch
    assert abs(rh.I_loc(0.45) - rh.I_branches(0.45)[1]) == 0
    with pytest.raises(ValueError, match="delta_mu"):
        VelocityWeakeningRheology(GLASS_BEADS, -0.01)
    with pytest.raises(ValueError, match="width"):
        VelocityWeakeningRheology(GLASS_BEADS, 0.01, width=0.0)


def test_with_parameters_round_trip() -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    assert rh.parameters() == {"delta_mu": 0.02, "width": 1.0}
    r2 = rh.with_parameters(delta_mu=0.03)
    assert isinstance(r2, VelocityWeakeningRheology) and r2.delta_mu == 0.03 and r2.mu_m == GLASS_BEADS.mu_s - 0.03


def test_sympy_derivation_reduces_to_eq7() -> None:
    checks = svw.check_all()
    assert checks and all(checks.values()), checks
    # the comparison can fail: a wrong prefactor does not reduce to Eq. 7
    D = svw.derivation()
    wrong = D["rhs"].subs(svw.alpha, 0) * 2
    from ngf_spectral.symbolic.equations import paper_forms
    assert sp.simplify(wrong - paper_forms()["eq7"]) != 0


def test_sympy_f2_matches_the_numerical_local_term() -> None:
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    th = 24.0
    lt = rh.local_term(th)
    assert lt is not None
    s = 1.3
    f2_num = 0.5 * float(lt.dgg(np.array(0.0), np.array(s)))
    m = GLASS_BEADS
    muv = math.tan(math.radians(th))
    closed = lt.K * lt.c_I * (muv - m.mu2 + rh.alpha * m.I0 / rh.I_w) / s
    assert abs(f2_num - closed) <= 1e-13 * abs(closed)
