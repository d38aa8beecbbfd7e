"""The static layer's closed-form spectrum and the one H_stop policy, against independent references.

References:

* SymPy: the phase form ``g = cos(kz - phi_s)``, ``cot phi = ell k``, solves
  ``g'' + k^2 g = 0`` with both Robin conditions exactly when ``kH = phi_s +
  phi_b``, and then annihilates the determinant
  ``(1 - ell_s ell_b k^2) sin kH + k (ell_s + ell_b) cos kH``; the derivative
  ``d ln H_stop / d ln a`` of the closed form;
* mpmath at 50 digits: the first root in ``t = kH`` of the determinant written
  with ``alpha = 1/(1 + ell)``, ``beta = ell/(1 + ell)`` (so Neumann is
  ``alpha = 0``), bracketed on ``(0, pi]`` -- no phase, no arctan;
* the Chebyshev eigen solver (a second method): ``hstop_chebyshev`` and the
  leading growth rate at ``H = H_stop``, where it is accurate (``ell`` not
  >> ``H_stop``);
* the mpmath onset expansion ``asymptotics.onset_slope`` (its own H_stop).
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from ngf_spectral.analysis import asymptotics
from ngf_spectral.analysis.hstop import METHOD_EQ11, METHOD_ROBIN, problem_hstop, stopping_height
from ngf_spectral.analysis.incline import incline_hstop, incline_problem
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.model.rheology import GLASS_BEADS, ConsistentRheology, JopRheology, LinearRheology
from ngf_spectral.plotting.figures import hstop_curves
from ngf_spectral.solvers.eigen import hstop_chebyshev, hstop_general, spectrum
from ngf_spectral.solvers.static_layer import (
    HSTOP_RTOL,
    boundary_phase,
    static_eigenvalues,
    static_hstop,
    static_hstop_values,
)

INF = math.inf
EPS = float(np.finfo(float).eps)
DPS = 50
ELLS = [0.0, INF, 1e-12, 1e-3, 0.3, 1.0, 7.0, 1e3, 1e6, 1e12]


# -- references -------------------------------------------------------------------------
def _ab(ell: float) -> tuple[mp.mpf, mp.mpf]:
    if math.isinf(ell):
        return mp.mpf(0), mp.mpf(1)
    e = mp.mpf(ell)
    return 1 / (1 + e), e / (1 + e)


def _det(t, k, ell_s: float, ell_b: float):
    """``(alpha_s alpha_b - beta_s beta_b k^2) sin t + k (alpha_s beta_b + beta_s alpha_b) cos t``."""
    a_s, b_s = _ab(ell_s)
    a_b, b_b = _ab(ell_b)
    return (a_s * a_b - b_s * b_b * k * k) * mp.sin(t) + k * (a_s * b_b + b_s * a_b) * mp.cos(t)


def _first_root(f, hi) -> mp.mpf:
    """The first root of f on (0, hi] (f(0+) and f(hi) of opposite signs): log-bisection, then Anderson."""
    lo = mp.mpf(0)
    flo = f(mp.mpf(10) ** (-DPS))
    fhi = f(hi)
    if fhi == 0:
        return hi
    assert flo * fhi < 0
    # bisect in a log-scale on the small side first (roots as small as 1e-13 for ell = 1e12)
    while not (lo > 0 and hi / lo < 4):
        mid = mp.sqrt(lo * hi) if lo > 0 else hi / 1024
        fm = f(mid)
        if fm * flo > 0:
            lo, flo = mid, fm
        else:
            hi = mid
    # then a bracketing solver (Anderson--Bjoerck) on a bracket of ratio < 4
    root = mp.findroot(f, (lo, hi), solver="anderson")
    assert lo <= root <= hi
    return root


def ref_hstop(a: float, ell_s: float, ell_b: float) -> mp.mpf:
    """H_stop = t/k, t the first root of the determinant at k = sqrt(a) (50 digits)."""
    with mp.workdps(DPS):
        k = mp.sqrt(mp.mpf(a))
        if ell_s == 0 and ell_b == 0:
            return mp.pi / k
        t = _first_root(lambda x: _det(x, k, ell_s, ell_b), mp.pi)
        return t / k


def ref_lambda(H: float, ell_s: float, ell_b: float, n: int) -> mp.mpf:
    """n-th eigenvalue of -d^2/dz^2 on [0, H]: k_n in ((n-1) pi/H, n pi/H] from the determinant in k."""
    with mp.workdps(DPS):
        Hm = mp.mpf(H)
        if ell_s == 0 and ell_b == 0:
            return (n * mp.pi / Hm) ** 2
        if math.isinf(ell_s) and math.isinf(ell_b):
            return ((n - 1) * mp.pi / Hm) ** 2
        # divide by k: removes the trivial root k = 0, keeps the sign pattern (-1)^j c at k = j pi/H
        g = lambda k: _det(k * Hm, k, ell_s, ell_b) / k  # noqa: E731
        lo, hi = (n - 1) * mp.pi / Hm, n * mp.pi / Hm
        if n == 1:
            k = _first_root(g, hi)
        else:
            k = mp.findroot(g, (lo, hi), solver="anderson")
            assert lo <= k <= hi
        return k * k


# -- the derivation (SymPy) ---------------------------------------------------------------
def test_phase_form_solves_the_robin_problem_sympy() -> None:
    z, H, k, ls, lb = sp.symbols("z H k ell_s ell_b", positive=True)
    phs, phb = sp.acot(ls * k), sp.acot(lb * k)  # cot phi = ell k, phi in (0, pi/2)
    g = sp.cos(k * z - phs)
    assert sp.simplify(sp.diff(g, z, 2) + k**2 * g) == 0
    # surface: g + ell dg/dn = 0 with n = -z
    assert sp.simplify(sp.expand_trig((g - ls * sp.diff(g, z)).subs(z, 0))) == 0
    # base at kH = phi_s + phi_b: g + ell dg/dz = 0
    base = (g + lb * sp.diff(g, z)).subs(z, (phs + phb) / k)
    assert sp.simplify(sp.expand_trig(base)) == 0
    # and the determinant vanishes there (the equation tests/test_eigen.py derives by hand)
    t = phs + phb
    det = (1 - ls * lb * k**2) * sp.sin(t) + k * (ls + lb) * sp.cos(t)
    assert sp.simplify(sp.expand_trig(det)) == 0
    # the limits: Neumann (ell -> oo) phase 0, Dirichlet (ell -> 0) phase pi/2
    assert sp.limit(sp.acot(ls * k), ls, sp.oo) == 0
    assert sp.limit(sp.acot(ls * k), ls, 0) == sp.pi / 2


def test_log_derivative_of_hstop_sympy() -> None:
    a, ls, lb = sp.symbols("a ell_s ell_b", positive=True)
    k = sp.sqrt(a)
    Hs = (sp.atan(1 / (ls * k)) + sp.atan(1 / (lb * k))) / k
    dln = sp.diff(sp.log(Hs), a) * a
    f = sp.lambdify((a, ls, lb), dln, "mpmath")
    for av, s_, b_ in [(0.7, 0.3, 2.0), (5.0, 1e-3, 40.0), (1e-4, 1e3, 1.0)]:
        _, got = static_hstop_values(av, RobinBC(s_), RobinBC(b_))
        with mp.workdps(30):
            assert float(got) == pytest.approx(float(f(mp.mpf(av), mp.mpf(s_), mp.mpf(b_))), rel=1e-13)
    # Dirichlet/Neumann ends: H ~ a^(-1/2)
    _, got = static_hstop_values(2.0, NEUMANN, DIRICHLET)
    assert float(got) == -0.5


# -- H_stop against mpmath -----------------------------------------------------------------
@pytest.mark.parametrize("ell_s", ELLS)
@pytest.mark.parametrize("ell_b", ELLS)
def test_static_hstop_against_mpmath_roots(ell_s: float, ell_b: float) -> None:
    """Every Robin pair, a over 30 decades: relative error <= its bound 4 eps (measured max ~1 eps)."""
    for a in (1e-12, 3e-3, 0.8, 2.0, 55.0, 1e9, 1e15):
        res = static_hstop(FluidityProblem(a=a, b=0.0, H=1.0, surface=RobinBC(ell_s), base=RobinBC(ell_b)))
        if math.isinf(ell_s) and math.isinf(ell_b):
            assert res.hstop == 0.0 and res.error_estimate == 0.0
            continue
        ref = ref_hstop(a, ell_s, ell_b)
        err = float(abs(mp.mpf(res.hstop) - ref) / ref)  # relative, the meaning of every error_estimate
        assert err <= res.error_estimate, (a, ell_s, ell_b, err)
        assert res.error_estimate == HSTOP_RTOL < 1e-15
        assert 0 <= res.omega <= math.pi


def test_issue_reproducer_large_robin_length() -> None:
    """robin:1e12 at 24 deg: arctan(1/(ell k))/k = 2.76e-12 (the Chebyshev route gave 7.8e-8)."""
    p = incline_problem(JopRheology(GLASS_BEADS), 24.0, 5.0, base="robin:1e12")
    with mp.workdps(DPS):
        k = mp.sqrt(mp.mpf(p.a))
        exact = mp.atan(1 / (mp.mpf(1e12) * k)) / k
    got = hstop_general(p)
    assert float(exact) == pytest.approx(2.76e-12, rel=1e-3)
    assert abs(got - exact) / exact < 1e-14
    assert incline_hstop(p) == got
    # the onset expansion (mpmath, its own formula) prints the same H_stop for the same layer
    on = asymptotics.onset_slope(p, mu=math.tan(math.radians(24.0)))
    assert on.hstop_over_d == pytest.approx(got, rel=1e-14)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(ell_s=st.floats(1e-6, 1e6), ell_b=st.floats(1e-6, 1e6), a=st.floats(1e-3, 1e3))
def test_static_hstop_hypothesis(ell_s: float, ell_b: float, a: float) -> None:
    p = FluidityProblem(a=a, b=0.0, H=1.0, surface=RobinBC(ell_s), base=RobinBC(ell_b))
    res = static_hstop(p)
    ref = ref_hstop(a, ell_s, ell_b)
    assert float(abs(mp.mpf(res.hstop) - ref) / ref) <= res.error_estimate
    assert hstop_general(p) == res.hstop


# -- the second method: the Chebyshev eigen solver ------------------------------------------
@pytest.mark.parametrize(("ell_s", "ell_b"), [(INF, 1.0), (INF, 0.3), (0.5, 0.2), (2.0, INF), (0.0, 4.0),
                                              (INF, 0.0), (0.0, 0.0)])
def test_agrees_with_chebyshev_route(ell_s: float, ell_b: float) -> None:
    """hstop_chebyshev (Brent on the eigen solver) to 1e-12, and sigma_max(H_stop) = 0 within its estimate."""
    for a in (0.05, 2.0, 40.0):
        p = FluidityProblem(a=a, b=1.0, H=1.0, surface=RobinBC(ell_s), base=RobinBC(ell_b))
        hs = hstop_general(p)
        # rtol: the accuracy asserted (the default 1e-14 is beyond its round-off bound at a = 40, ell = 1)
        assert hs == pytest.approx(hstop_chebyshev(p, rtol=1e-12), rel=1e-12)
        sp_ = spectrum(p.with_H(hs), modes=2)
        # the scale of sigma is kappa/H^2; the crossing is the *leading* mode (the right root)
        assert abs(sp_.growth_rates[0]) <= 1e-11 / hs**2 + 10 * sp_.growth_rate_errors[0]
        assert sp_.growth_rates[1] < -1.0 / hs**2
        assert np.all(sp_.eigenfunctions[:, 0] >= -1e-10)  # the positive mode


def test_chebyshev_route_loses_large_robin_lengths() -> None:
    """Why the scalar equation replaced it: at ell = 1e12 the eigen route is wrong by orders of magnitude
    (7.8e-8 for 2.8e-12) -- and says so: its round-off bound n^2 eps/omega^2 refuses the value."""
    p = incline_problem(JopRheology(GLASS_BEADS), 24.0, 5.0, base="robin:1e12")
    with pytest.raises(ConvergenceError, match="cannot resolve H_stop") as exc:
        hstop_chebyshev(p, rtol=1e-2)
    assert abs(exc.value.diagnostics["best"] / hstop_general(p) - 1) > 1.0


# -- the eigenvalues lambda_n(H) -----------------------------------------------------------
@pytest.mark.parametrize("ell_s", [INF, 0.0, 1e-9, 0.4, 3.0, 1e9])
@pytest.mark.parametrize("ell_b", [INF, 0.0, 0.25, 1e12])
def test_static_eigenvalues_against_mpmath(ell_s: float, ell_b: float) -> None:
    H = np.array([1e-3, 0.2, 1.0, 9.0, 1e4])
    for n in (1, 2, 3):
        lam, err = static_eigenvalues(H, RobinBC(ell_s), RobinBC(ell_b), n)
        for h, lv, ev in zip(H, lam, err, strict=True):
            ref = ref_lambda(float(h), ell_s, ell_b, n)
            true = float(abs(mp.mpf(lv) - ref))
            assert true <= ev, (h, n, true, ev)
            assert ev <= 1e-14 * max(float(ref), 1e-300) or ref == 0


def test_static_eigenvalues_match_the_spectrum() -> None:
    a, H, kappa = 1.7, 2.3, 0.6
    p = FluidityProblem(a=a, b=1.0, H=H, surface=RobinBC(0.7), base=RobinBC(0.2), kappa=kappa)
    s = spectrum(p, modes=3)
    lam = np.array([static_eigenvalues(H, p.surface, p.base, n)[0] for n in (1, 2, 3)])
    np.testing.assert_allclose(s.growth_rates, kappa * (a - lam), rtol=0, atol=1e-11 * kappa / H**2)


def test_underflow_is_an_error_not_a_zero() -> None:
    """Both ends Robin with ell sqrt(a) ~ 1e300: H_stop ~ 1e-400 is not representable -> ValueError
    (a returned 0 would claim 'every layer flows'); one huge end with the other Dirichlet is fine."""
    p = FluidityProblem(a=1e100, b=0.0, H=1.0, surface=RobinBC(1e300), base=RobinBC(1e300))
    with pytest.raises(ValueError, match="underflows"):
        hstop_general(p)
    q = FluidityProblem(a=1e100, b=0.0, H=1.0, surface=RobinBC(1e300), base=DIRICHLET)
    assert hstop_general(q) == pytest.approx(0.5 * math.pi / 1e50, rel=4 * EPS)


def test_static_eigenvalues_validation() -> None:
    with pytest.raises(ValueError, match="H = 0.0 is outside"):
        static_eigenvalues([1.0, 0.0], NEUMANN, DIRICHLET)
    with pytest.raises(ValueError, match="mode"):
        static_eigenvalues(1.0, NEUMANN, DIRICHLET, 0)
    assert boundary_phase(INF, 0.0) == 0.0 and boundary_phase(0.0, 3.0) == 0.5 * math.pi


# -- the policy ----------------------------------------------------------------------------
RHEOLOGIES = [JopRheology(GLASS_BEADS), ConsistentRheology(GLASS_BEADS, beta=0.136), LinearRheology(GLASS_BEADS)]


@pytest.mark.parametrize("rh", RHEOLOGIES, ids=lambda r: r.name)
def test_angle_limits_one_rule(rh) -> None:
    t1, t2 = rh.theta_range_deg
    above_t1 = math.nextafter(t1, 90.0)  # a few ulps above arctan(mu_s) *is* theta_1
    for base in ("dirichlet", "robin:1"):
        for th in (t1 - 1.0, t1, above_t1):
            h = stopping_height(rh, th, base=base)
            assert h.hstop_over_d == INF and h.error_estimate == 0.0
            assert incline_problem(rh, th, 1.0, base=base).a <= 0
            assert incline_hstop(incline_problem(rh, th, 1.0, base=base)) == INF
        if t2 < 90.0:  # the linear rheology has no theta_2
            for th in (t2, t2 + 1.0, math.nextafter(t2, 0.0)):
                assert stopping_height(rh, th, base=base).hstop_over_d == 0.0
        assert float(rh.hstop(above_t1)) == INF


@pytest.mark.parametrize("rh", RHEOLOGIES, ids=lambda r: r.name)
def test_one_answer_per_layer(rh) -> None:
    """Policy, Rheology.hstop (Eq. 11), incline_hstop and hstop_general agree for the same layer."""
    for th in (21.5, 24.0, 29.0):
        h = stopping_height(rh, th)
        assert h.method == METHOD_EQ11 and h.hstop_over_d == float(rh.hstop(th))
        p = incline_problem(rh, th, 3.0, z_top=0.0)
        assert incline_hstop(p) == pytest.approx(h.hstop_over_d, rel=4 * EPS)
        assert problem_hstop(p).hstop_over_d == hstop_general(p)
        for base in ("robin:0.5", "robin:1e9"):
            r = stopping_height(rh, th, base=base)
            p = incline_problem(rh, th, 3.0, z_top=0.0, base=base)
            assert r.method == METHOD_ROBIN
            assert r.hstop_over_d == incline_hstop(p) == hstop_general(p)


T1, T2 = JopRheology(GLASS_BEADS).theta_range_deg
EDGE_ANGLES = [T1 * (1 + 1e-9), T1 * (1 + 1e-13), T2 * (1 - 1e-9), T2 * (1 - 1e-13), T2 - 1e-6]


@pytest.mark.parametrize("theta", EDGE_ANGLES)
@pytest.mark.parametrize("ell", [0.0, 1.0, 1e12])
def test_error_estimate_at_the_edges(theta: float, ell: float) -> None:
    """Near theta_1 and theta_2 (H_stop -> inf, 0; ell = 1 near theta_2 was a reported failure)."""
    test_error_estimate_covers_the_angle_to_a_rounding.hypothesis.inner_test(theta, ell)  # type: ignore[attr-defined]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(theta=st.floats(20.95, 32.7), ell=st.sampled_from([0.0, 0.3, 1.0, 1e3, 1e12]))
def test_error_estimate_covers_the_angle_to_a_rounding(theta: float, ell: float) -> None:
    """|H - H_exact(theta)|/H_exact <= error_estimate, H_exact with a = k I_loc/A^2 from theta at 50 digits (Jop)."""
    rh = JopRheology(GLASS_BEADS)
    m = GLASS_BEADS
    h = stopping_height(rh, theta, base=RobinBC(ell))
    with mp.workdps(DPS):
        mu = mp.tan(mp.radians(mp.mpf(theta)))
        src = (mp.mpf(m.mu2) - mp.mpf(m.mu_s)) * (mu - mp.mpf(m.mu_s)) / (mp.mpf(m.mu2) - mu)
        if src <= 0 or mu >= m.mu2:
            return
        a = src / mp.mpf(m.A) ** 2
        k = mp.sqrt(a)
        exact = (mp.atan(1 / (mp.mpf(ell) * k)) if ell > 0 else mp.pi / 2) / k  # Neumann surface: phi_s = 0
    assert float(abs(mp.mpf(h.hstop_over_d) - exact) / exact) <= h.error_estimate, (theta, ell)
    # the bound is the formula's 4 eps plus the conditioning of a(theta) near the ends
    rel_cond = float(mu / (mu - m.mu_s) + mu / (m.mu2 - mu))
    assert h.error_estimate <= 20 * EPS * (1 + rel_cond)


def test_figure_curves_report_a_measured_bound() -> None:
    c = hstop_curves(theta_deg=[22.0, 25.0, 30.0], robin_ells=(0.5, 2.0))
    assert c.N == 0
    assert 0 < c.error_estimate < 1e-13
    for ell, h in c.robin.items():
        for t, v in zip(c.theta_deg, h, strict=True):
            assert v == stopping_height(JopRheology(GLASS_BEADS), float(t), base=RobinBC(ell)).hstop_over_d
