"""Asymptotics of the incline problem against independent references.

References: closed forms evaluated here with mpmath (Fresnel integrals,
quadrature, elementary constants), the Chebyshev continuation of Eq. 18 and of
the dimensional problem (a second method), and SymPy series.  Every tolerance
is the error law the asymptotics predict, or the stated accuracy of the
reference.
"""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")
import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from ngf_spectral import GLASS_BEADS, ConsistentRheology, JopRheology, LinearRheology
from ngf_spectral.analysis import asymptotics as asy
from ngf_spectral.analysis.asymptotics import tall_layer
from ngf_spectral.analysis.incline import incline_problem, scaled_branch
from ngf_spectral.cli.main import main
from ngf_spectral.model.problem import FluidityProblem, parse_bc
from ngf_spectral.plotting.asymptotics_figure import asymptotics_figure
from ngf_spectral.solvers.continuation import follow_branch
from ngf_spectral.solvers.eigen import hstop_general

BETA = 0.136


@pytest.fixture(scope="module")
def branch():
    """Eq. 18 from R = 1 to 1e3, computed once (shared through the module cache)."""
    return asy.eq18_branch(1e3, BETA)


def fr18(branch, R: float) -> float:
    return R * branch.solve_at(float(R), 1e-12).first_moment()


# -- onset ------------------------------------------------------------------------
def test_onset_J3_and_slope_closed_form() -> None:
    """J3 = (3/2) C(1) + C(sqrt 3)/(2 sqrt 3) against plain quadrature; slope = (5 beta/2) M1/J3."""
    on = asy.onset_expansion(BETA)
    with mp.workdps(30):
        J3_quad = mp.quad(lambda t: 2 * mp.cos(mp.pi / 2 * t * t) ** 3, [0, 1])  # z = t^2
        M1 = mp.quad(lambda z: z * mp.cos(mp.pi * z / 2), [0, 1])
        slope = 2.5 * BETA * M1 / J3_quad
    assert on.J3 == pytest.approx(float(J3_quad), rel=1e-15)
    assert on.slope == pytest.approx(float(slope), rel=1e-14)
    assert on.amplitude == pytest.approx(2.5 * BETA / float(J3_quad), rel=1e-14)
    assert on.digits >= 20 and on.error_estimate < 1e-14


def test_stored_onset_constants_are_the_mpmath_values() -> None:
    """The stored onset constants (ONSET_UNIVERSAL, evaluated once at 40 digits) against a fresh
    mpmath evaluation at 30 digits: equal to 2 ulps (the 30- and 40-digit values agree to
    ~1e-30, so only the double rounding can differ)."""
    from ngf_spectral.analysis.asymptotics.onset import ONSET_UNIVERSAL, onset_universal_constants

    fresh = onset_universal_constants(30)
    assert set(fresh) == set(ONSET_UNIVERSAL)
    for key, value in fresh.items():
        assert ONSET_UNIVERSAL[key] == pytest.approx(value, rel=4.5e-16, abs=0.0), key
    # onset_expansion uses them for every digits <= 40, and recomputes above
    on = asy.onset_expansion(BETA)
    assert on.slope == 2.5 * BETA * ONSET_UNIVERSAL["s1"] and on.digits == 40


def test_onset_against_continuation(branch) -> None:
    """Fr/(R-1) = s1 + s2 (R-1) + O((R-1)^2), g(0)/(R-1) = A1 + A2 (R-1) + O((R-1)^2)."""
    on = asy.onset_expansion(BETA)
    for e in (1e-3, 3e-3, 1e-2):
        st = branch.solve_at(1 + e, 1e-13)
        fr = (1 + e) * st.first_moment()
        # the O(eps^2) remainder coefficient is ~0.033 (measured); bound it by 0.1
        assert abs(fr / e - on.slope - on.second * e) < 0.1 * e**2
        assert abs(st.g_surface / e - on.amplitude - on.amplitude_second * e) < 2.0 * e**2
    assert on.fr(1.0) == 0.0 and asy.fr_onset(1.01) == pytest.approx(on.fr(1.01))


def test_onset_scales_with_beta() -> None:
    a, b = asy.onset_expansion(0.1), asy.onset_expansion(0.3)
    assert b.slope / a.slope == pytest.approx(3.0, rel=1e-14)
    assert b.second / a.second == pytest.approx(3.0, rel=1e-14)


@pytest.mark.parametrize(
    "theta, z_top, surface, base",
    [(25.0, 0.0, "neumann", "dirichlet"), (25.0, 0.5, "neumann", "dirichlet"),
     (27.0, 0.5, "robin:2", "robin:0.7"), (23.0, 0.0, "dirichlet", "robin:1.5")],
)
def test_onset_slope_dimensional_robin(theta: float, z_top: float, surface: str, base: str) -> None:
    """H_stop in closed form = the eigen-solver's; slope = continuation's Fr/(R-1) extrapolated to R = 1."""
    rh = JopRheology(GLASS_BEADS)
    o = asy.onset_slope_jop(GLASS_BEADS, theta, z_top, surface=surface, base=base)
    pr = incline_problem(rh, theta, 10.0, z_top=z_top, surface=surface, base=base)
    hs = hstop_general(pr)
    assert o.hstop_over_d == pytest.approx(hs, rel=1e-12)
    br = follow_branch(pr.with_H, hs, 1.003 * hs, tol=1e-12)
    mu = math.tan(math.radians(theta))
    q = [mu * br.solve_at(hs * (1 + e), 1e-12).first_moment() / (hs * (1 + e)) ** 1.5 / e for e in (1e-3, 2e-3)]
    # linear extrapolation in eps removes the O(eps) term; O(eps^2) ~ 1e-6 relative remains
    assert 2 * q[0] - q[1] == pytest.approx(o.slope_R, rel=1e-5)
    assert o.slope_H == pytest.approx(o.slope_R / o.hstop_over_d, rel=1e-15)


def test_onset_slope_maps_onto_eq18() -> None:
    """Paper BCs, z_top = 0: slope = (beta_eff/beta) s1 for Jop and linear; = s1 for consistent (exact B)."""
    s1 = asy.onset_expansion(BETA).slope
    for rh in (JopRheology(GLASS_BEADS), LinearRheology(GLASS_BEADS)):
        o = asy.onset_slope_jop(GLASS_BEADS, 26.0, rheology=rh)
        assert o.beta_eff == pytest.approx(asy.beta_eff(rh, 26.0), rel=1e-15)
        assert o.slope_R == pytest.approx(o.beta_eff / BETA * s1, rel=1e-13)
    o = asy.onset_slope_jop(GLASS_BEADS, 26.0, rheology=ConsistentRheology(GLASS_BEADS, beta=BETA))
    assert o.slope_R == pytest.approx(s1, rel=1e-13)
    assert o.second_R == pytest.approx(asy.onset_expansion(BETA).second, rel=1e-13)
    assert asy.onset_slope_jop(GLASS_BEADS, 26.0, 0.5).second_R is None


def test_onset_validation() -> None:
    with pytest.raises(ValueError, match="neumann"):
        asy.onset_slope(FluidityProblem(1.0, 1.0, 1.0, surface=parse_bc("neumann"), base=parse_bc("neumann")))
    with pytest.raises(ValueError, match="a = "):
        asy.onset_slope(FluidityProblem(-1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="beta"):
        asy.onset_expansion(-0.1)
    with pytest.raises(ValueError, match="digits"):
        asy.onset_expansion(0.1, digits=5)


# -- tall layers ------------------------------------------------------------------
def test_outer_coefficients_against_sympy() -> None:
    zeta = sp.Symbol("zeta", positive=True)
    a = sp.symbols("a1:5")
    h = sp.sqrt(zeta) * (1 + sum(a[i] * zeta ** (-2 * (i + 1)) for i in range(4)))
    res = sp.expand((sp.diff(h, zeta, 2) + h - h**2 / sp.sqrt(zeta)) / sp.sqrt(zeta))
    sol: dict = {}
    for i in range(4):
        sol[a[i]] = sp.solve(res.subs(sol).coeff(zeta, -2 * (i + 1)), a[i])[0]
    assert [float(sol[s]) for s in a] == tall_layer.outer_coefficients(4)[1:]


def test_base_layer_closed_forms() -> None:
    """B0 = -(3 - sqrt 3); B1 = 2/5 + (39/5) ln(3 - sqrt 3) - (3/5) sqrt 3 (adjoint identity, 40-digit quad)."""
    base = asy.base_layer()
    assert base.B[0] == pytest.approx(-(3 - math.sqrt(3)), abs=1e-14)
    with mp.workdps(40):
        c = mp.atanh(1 / mp.sqrt(3))
        Y0 = lambda X: 1 - mp.mpf(3) / 2 * mp.sech(X / 2 + c) ** 2                        # noqa: E731
        Y0p = lambda X: mp.mpf(3) / 2 * mp.sech(X / 2 + c) ** 2 * mp.tanh(X / 2 + c)       # noqa: E731
        psi = lambda X: 1 - X * Y0p(X) - 2 * Y0(X) - Y0p(X) / Y0p(0)                        # noqa: E731
        W1 = mp.quad(lambda X: psi(X) * X / 2 * (1 - Y0(X)) ** 2, [0, 5, 20, 120])
        XW0 = mp.quad(lambda X: X * (1 - Y0(X)), [0, 5, 20, 120])
        closed = mp.mpf(2) / 5 + mp.mpf(39) / 5 * mp.log(3 - mp.sqrt(3)) - mp.mpf(3) / 5 * mp.sqrt(3)
        assert abs(W1 + XW0 - closed) < mp.mpf(10) ** -35
    assert base.B[1] == pytest.approx(float(closed), abs=1e-13)
    assert all(e < 1e-10 for e in base.error_estimate)


def test_surface_layer_against_eq18(branch) -> None:
    """g(0) sqrt(R) = (5 beta/2) sqrt(2/pi) h(0) up to exponentially small terms (second method: Eq. 18)."""
    tall = asy.tall_layer_expansion(BETA)
    for R in (30.0, 300.0):
        gs = branch.solve_at(R, 1e-12).g_surface
        assert gs * math.sqrt(R) == pytest.approx(tall.g_surface_coefficient, rel=1e-11)
    assert tall.surface.error_estimate < 1e-11


def test_tall_layer_closed_forms() -> None:
    t = asy.tall_layer_expansion(BETA)
    assert t.c0 == pytest.approx(5 * BETA * (3 - math.sqrt(3)) / math.pi, rel=1e-15)
    assert t.c1 == pytest.approx(BETA * (78 * math.log(3 - math.sqrt(3)) - 6 * math.sqrt(3) - 1) / math.pi**2,
                                 rel=1e-14)
    assert t.c3_2 == pytest.approx(5 * BETA / math.pi * (2 / math.pi) ** 1.5 * t.surface.D, rel=1e-15)
    assert t.surface_order == -1.5 and t.remainder_order == -7.0
    t2 = asy.tall_layer_expansion(2 * BETA)
    assert np.allclose(np.array(t2.coefficients[1:]), 2 * np.array(t.coefficients[1:]), rtol=1e-14)


def test_tall_layer_remainder_law(branch) -> None:
    """After n terms the remainder is the next term: ratio -> 1 with the predicted correction."""
    t = asy.tall_layer_expansion(BETA)
    c, e = np.array(t.coefficients), np.array(t.exponents)
    for R in (20.0, 100.0):
        fr = fr18(branch, R)
        # all nine terms: O(R^-7), the measured constant is ~ -8 .. -6
        assert abs(fr - t.fr(R)) < 20.0 * R**-7 + 1e-12
        for n in range(1, len(e) - 1):
            rem = fr - t.fr(R, n)
            nxt = c[n] * R ** e[n]
            if abs(nxt) < 1e-9:      # below the resolution of the check
                continue
            bound = 2.5 * abs(c[n + 1] / c[n]) * R ** (e[n + 1] - e[n])
            assert abs(rem / nxt - 1) < bound, (R, n)


def test_tall_layer_at_1e4() -> None:
    """The brief's measured Fr(1e4) = 1359.72556137 (tol 1e-10) from the expansion alone."""
    assert asy.fr_tall(1e4, BETA) == pytest.approx(1359.72556137, abs=2e-8)
    assert asy.fr_tall(100.0, BETA) == pytest.approx(13.3266039878637, abs=1e-12)


# -- universal Froude function --------------------------------------------------------
def test_beta_eff_closed_forms() -> None:
    m = GLASS_BEADS
    th = np.array([22.5, 25.0, 30.0])
    mu = np.tan(np.radians(th))
    pc = np.sqrt(m.phi * np.cos(np.radians(th)))
    jop = np.pi * m.A / 5 * np.sqrt(m.delta_mu) / m.b * pc * np.sqrt((mu - m.mu_s) / (m.mu2 - mu))
    lin = np.pi * m.A / 5 * pc * np.sqrt(mu - m.mu_s) / m.b
    np.testing.assert_allclose(asy.beta_eff(JopRheology(m), th), jop, rtol=1e-13)
    np.testing.assert_allclose(asy.beta_eff(LinearRheology(m), th), lin, rtol=1e-13)
    np.testing.assert_allclose(asy.beta_eff(ConsistentRheology(m, beta=0.2), th), 0.2, rtol=1e-13)
    np.testing.assert_allclose(asy.beta_eff(ConsistentRheology(m, B=2.17), th), 0.4 * pc / 2.17, rtol=1e-13)
    with pytest.raises(ValueError, match="theta_deg"):
        asy.beta_eff(JopRheology(m), 40.0)
    with pytest.raises(ValueError, match="rheology"):
        asy.beta_eff("jop", 25.0)  # type: ignore[arg-type]


def test_froude_proportional_to_beta() -> None:
    """Fr(R; beta)/beta is universal (g = G/k)."""
    a = scaled_branch(6.0, 0.3).solve_at(6.0)
    b = scaled_branch(6.0, 0.1).solve_at(6.0)
    assert a.first_moment() / 0.3 == pytest.approx(b.first_moment() / 0.1, rel=1e-9)


def test_universal_froude_jop(branch) -> None:
    from ngf_spectral.analysis.incline import incline_curve

    rh = JopRheology(GLASS_BEADS)
    H = np.array([3.0, 12.0, 80.0])
    fl = incline_curve(GLASS_BEADS, 24.0, H, rheology=rh, z_top=0.0, tol=1e-11)
    np.testing.assert_allclose([f.Fr for f in fl], asy.universal_froude(rh, 24.0, H, branch=branch), rtol=1e-9)


# -- profiles -------------------------------------------------------------------------
def test_profile_deviations(branch) -> None:
    d = asy.cosine_profile_deviation([1.001, 20.0, 300.0], branch=branch)
    # near onset: the departure from the cosine grows like rate * (R - 1)
    assert d.cosine[0] / 1e-3 == pytest.approx(d.cosine_onset_rate, rel=1e-3)
    # tall: the Bagnold departure follows the composite base-layer prediction to O(log R / R^2)
    np.testing.assert_allclose(d.bagnold[1:], d.bagnold_prediction[1:], rtol=1.0 / 20.0)
    assert d.bagnold[2] * 300 == pytest.approx(3 * (3 - math.sqrt(3)) / math.pi, rel=0.02)
    # sup |sin(pi x/2) - x^1.5| by a dense grid
    x = np.linspace(0, 1, 200001)
    assert d.cosine_tall_limit == pytest.approx(np.max(np.sin(np.pi * x / 2) - x**1.5), abs=1e-9)
    with pytest.raises(ValueError, match="R = "):
        asy.cosine_profile_deviation([0.5])
    with pytest.raises(ValueError, match="reference"):
        asy.profile_deviation(branch.solve_at(2.0), "linear")


def test_curvature_sign_change(branch) -> None:
    cc = asy.curvature_sign_change_R(branch=branch)
    assert 4.0 < cc.R_quadratic < cc.R_chord < 5.0
    for r, k in ((cc.R_chord, 0), (cc.R_quadratic, 1)):
        lo = asy.shape_measures(branch.solve_at(r - 1e-6, 1e-12))[k]
        hi = asy.shape_measures(branch.solve_at(r + 1e-6, 1e-12))[k]
        assert lo < 0 < hi
    # the chord measure's limits: 1/2 - 2/pi (cosine) and 1/10 (Bagnold)
    assert asy.shape_measures(branch.solve_at(1.0001))[0] == pytest.approx(0.5 - 2 / math.pi, abs=2e-5)
    assert asy.shape_measures(branch.solve_at(1000.0))[0] == pytest.approx(0.1, abs=1e-3)


def test_surface_shear_rate_nonzero(branch) -> None:
    """mu g(0) of a tall Jop layer tends to mu a^(3/4) h0 / b > 0 (Bagnold: 0)."""
    from ngf_spectral.analysis.incline import solve_incline

    rh = JopRheology(GLASS_BEADS)
    lim = asy.surface_shear_rate_limit(rh, 25.0)
    flow = solve_incline(GLASS_BEADS, 25.0, 40 * rh.hstop(25.0), rheology=rh, z_top=0.0, tol=1e-11)
    assert lim > 0.05
    assert flow.shear_rate[0] == pytest.approx(lim, rel=1e-9)


# -- CLI and figure --------------------------------------------------------------------
def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_eq18(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["asymptotics", "--beta", "0.2", "--json"])
    assert out["onset_slope"] == pytest.approx(asy.onset_expansion(0.2).slope, rel=1e-15)
    assert out["tall_layer_offset"] == pytest.approx(5 * 0.2 * (3 - math.sqrt(3)) / math.pi, rel=1e-15)
    assert set(out["tall_layer_coefficients"]) == {"c1", "c3_2", "c2", "c3", "c4", "c5", "c6"}
    assert "sqrt(3)" in out["closed_forms"]["tall_layer_offset"] and "J3" in out["closed_forms"]["onset_slope"]


def test_cli_incline(capsys: pytest.CaptureFixture[str]) -> None:
    # --z-top defaults to 0.5 d in every command: the exact mapping onto Eq. 18 needs z_top = 0
    out = run_json(capsys, ["asymptotics", "--rheology", "jop", "--theta", "25", "--z-top", "0", "--json"])
    rh = JopRheology(GLASS_BEADS)
    be = asy.beta_eff(rh, 25.0)
    assert out["beta_eff"] == pytest.approx(be, rel=1e-15) and out["maps_onto_eq18"] is True
    assert out["onset_slope"] == pytest.approx(be / BETA * asy.onset_expansion().slope, rel=1e-13)
    assert out["tall_layer_offset"] == pytest.approx(be / BETA * asy.tall_layer_expansion().c0, rel=1e-14)
    out = run_json(capsys, ["asymptotics", "--theta", "25", "--z-top", "0.5", "--surface", "robin:1", "--json"])
    assert out["tall_layer_offset"] is None and out["beta_eff"] is None and out["onset_slope"] > 0
    assert main(["asymptotics", "--theta", "25"]) == 0
    assert "beta_eff" in capsys.readouterr().out


@pytest.mark.parametrize("argv, fragment", [
    (["asymptotics", "--rheology", "jop"], "--theta"),
    (["asymptotics", "--z-top", "0.5"], "--theta"),
    (["asymptotics", "--beta", "-1"], "beta"),
    (["asymptotics", "--theta", "50"], "theta"),
])
def test_cli_errors(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1


def test_figure(branch) -> None:
    from matplotlib.figure import Figure

    cmp = asy.compare_with_numerics(BETA, R_max=1e3, branch=branch)
    # the remainder after every term is smaller than after the previous one at the largest R
    r = np.abs(cmp.remainders[:, 10])
    assert np.all(np.diff(r[: 6]) < 0)
    fig = asymptotics_figure(cmp)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
