"""Method-of-lines dynamics against closed forms (Eq. 10), the eigen solver and the BVP.

References: the growth rate of the paper's BCs is Eq. 10,
``sigma = kappa (a - pi^2/(4 H^2))``; for a Robin base ``g + ell g_z = 0`` it is
``kappa (a - k^2)`` with ``cos(kH) = ell k sin(kH)`` (derived by hand); the
linear problem (b = 0) started on its eigenfunction is an exact exponential;
``spectrum`` (QZ on the collocation pencil) and the continuation's steady
states are independent solvers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ngf_spectral import GLASS_BEADS, JopRheology, LinearRheology
from ngf_spectral.analysis import transients as tr
from ngf_spectral.analysis.incline import incline_problem, solve_incline
from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.solvers import dynamics as dy
from ngf_spectral.solvers.bvp import solve_steady
from ngf_spectral.solvers.eigen import spectrum

JOP = JopRheology(GLASS_BEADS)
MU24 = math.tan(math.radians(24.0))


def eq10_rate(problem: FluidityProblem) -> float:
    """Growth rate of cos(pi z/2H) (paper Eq. 10 in the problem's units)."""
    return problem.kappa * (problem.a - math.pi**2 / (4.0 * problem.H**2))


@pytest.mark.parametrize("z_top", [0.5, 0.0])
def test_decay_rate_below_hstop_matches_sigma(z_top: float) -> None:
    # H = 2 d < H_stop(24 deg) = 2.61 d: a layer started on the Bagnold profile stops
    p = incline_problem(JOP, 24.0, 2.0, z_top=z_top)
    rc = tr.decay_to_rest(p, mu=MU24, n=24)
    assert rc.evolution.stop_reason == "amplitude"
    assert rc.relative_error < 1e-6                                    # against spectrum(problem).leading
    assert rc.fit.rate == pytest.approx(eq10_rate(p), rel=1e-6)        # against Eq. 10
    assert rc.sigma == pytest.approx(eq10_rate(p), rel=1e-11)
    assert rc.evolution.surface_velocity[-1] < 1e-10 * rc.evolution.surface_velocity[0]


def test_decay_with_robin_base_and_linear_rheology() -> None:
    # any rheology and BCs: linear rheology, Robin base ell = 1 d, z_top = 0.5
    lin = LinearRheology(GLASS_BEADS)
    ell, H = 1.0, 1.0
    p = incline_problem(lin, 24.0, H, z_top=0.5, base=RobinBC(ell))
    k = brentq(lambda k: math.cos(k * H) - ell * k * math.sin(k * H), 1e-9, math.pi / (2 * H))
    sigma = p.kappa * (p.a - k * k)
    assert sigma < 0
    rc = tr.decay_to_rest(p, mu=MU24, n=20)
    assert rc.fit.rate == pytest.approx(sigma, rel=1e-6)
    assert rc.relative_error < 1e-6


def test_tilt_below_theta_stop_stops_at_sigma_of_the_new_angle() -> None:
    flowing = solve_incline(GLASS_BEADS, 24.0, 4.0, z_top=0.5)
    assert flowing.flowing and flowing.state is not None
    p = incline_problem(JOP, 21.5, 4.0, z_top=0.5)                     # H_stop(21.5) = 6.75 d > 4 d
    rc = tr.decay_to_rest(p, flowing.state, mu=math.tan(math.radians(21.5)), n=24)
    assert rc.fit.rate == pytest.approx(eq10_rate(p), rel=1e-6)
    # g is continuous across the tilt; the shear rate mu g (and so v) jumps with mu = tan(theta)
    ratio = math.tan(math.radians(21.5)) / MU24
    assert rc.evolution.surface_velocity[0] == pytest.approx(ratio * flowing.surface_velocity, rel=1e-8)


def test_growth_above_hstop_and_saturation_on_the_branch() -> None:
    p = incline_problem(JOP, 24.0, 4.0, z_top=0.5)
    oc = tr.growth_from_rest(p, mu=MU24, n=24)
    assert oc.growth.fit.rate == pytest.approx(eq10_rate(p), rel=1e-6)
    assert oc.growth.relative_error < 1e-6
    assert oc.g_error < 1e-7                                            # lands on the continuation's state
    assert oc.evolution.surface_velocity[-1] == pytest.approx(oc.surface_velocity_steady, rel=1e-7)


def test_relaxation_from_bagnold_lands_on_continuation() -> None:
    # the paper's route to Fig. 4b: evolve Eq. 7 from the Bagnold profile
    p = incline_problem(JOP, 24.0, 10.7, z_top=0.5)
    rl = tr.relax_to_steady(p, mu=MU24, n=24)
    assert rl.evolution.stop_reason == "steady"
    assert rl.g_error < 1e-7
    assert rl.Fr_evolved == pytest.approx(rl.Fr_continuation, rel=1e-8)
    assert rl.sigma_flowing < 0
    assert rl.approach.rate == pytest.approx(rl.sigma_flowing, rel=1e-3)


def test_linearisation_is_the_eigen_solvers_spectrum() -> None:
    p = incline_problem(JOP, 24.0, 6.0, z_top=0.5)
    sd = dy.semi_discretise(p, n=28)
    ev = sd.linear_growth_rates()
    exact = [p.kappa * (p.a - ((2 * j + 1) * math.pi / (2 * p.H)) ** 2) for j in range(3)]
    assert ev[:3].real == pytest.approx(exact, rel=1e-10)
    assert np.max(np.abs(ev.imag)) <= 1e-8 * np.max(np.abs(ev))      # a real spectrum (self-adjoint problem)
    assert np.all(ev.real[1:] < 0)
    # about the flowing state: same numbers as spectrum(problem, state) on its own mesh
    st = solve_steady(p, lambda z: (p.a / p.b) * np.sqrt(z + p.z_top) * np.cos(0.5 * np.pi * z / p.H))
    sd = dy.semi_discretise(p, st.mesh)
    y = sd.collocation_values(st)
    assert np.max(np.abs(sd.rhs(0.0, y))) < 1e-8 * p.kappa * p.a * np.max(np.abs(y))  # a fixed point
    lead = sd.linear_growth_rates(y)[:2].real
    assert lead == pytest.approx(spectrum(p, st, modes=2).growth_rates, rel=1e-9)


def test_jacobian_against_finite_differences() -> None:
    p = incline_problem(JOP, 24.0, 3.0, z_top=0.0)
    sd = dy.semi_discretise(p, n=12)
    rng = np.random.default_rng(1)
    y = sd.collocation_values("bagnold") * (1 + 0.1 * rng.standard_normal(sd.size))
    J = sd.jac(0.0, y)
    h = 1e-6
    for j in rng.choice(sd.size, 4, replace=False):
        e = np.zeros(sd.size)
        e[j] = h
        fd = (sd.rhs(0.0, y + e) - sd.rhs(0.0, y - e)) / (2 * h)
        assert np.max(np.abs(fd - J[:, j])) < 1e-6 * np.max(np.abs(J[:, j]))


def test_linear_problem_from_its_eigenfunction_is_an_exact_exponential() -> None:
    p = FluidityProblem(a=1.0, b=0.0, H=1.0, z_top=0.3, kappa=0.7)
    sigma = eq10_rate(p)
    evo = dy.evolve(p, lambda z: np.cos(0.5 * np.pi * z), 3.0, n=20, rtol=1e-10)
    exact = np.exp(sigma * evo.t_final) * np.cos(0.5 * np.pi * evo.z)
    assert np.max(np.abs(evo.g_final - exact)) < 1e-8
    # and the surface velocity (mu = 1: the integral of g) is the integral of the exact solution
    assert evo.surface_velocity[-1] == pytest.approx(np.exp(sigma * evo.t_final) * 2 / np.pi, rel=1e-8)
    assert evo.N == 20 and evo.stats.success and evo.error_estimate < 1e-8


def test_log_slope_of_an_exponential() -> None:
    t = np.linspace(0, 10, 50)
    fit = dy.log_slope(t, 3.0 * np.exp(-0.25 * t), 2.0, 8.0)
    assert fit.rate == pytest.approx(-0.25, rel=1e-13)
    assert fit.rms_residual < 1e-13 and fit.t_start >= 2.0 and fit.t_end <= 8.0


def test_bagnold_fluidity_gives_the_bagnold_velocity() -> None:
    # v(z) = mu int_z^H g_loc dz' with g_loc ~ sqrt(z): v/v_s = 1 - (z/H)^(3/2) (Eq. 12)
    p = incline_problem(JOP, 24.0, 10.0, z_top=0.0)
    g = dy.bagnold_fluidity(p)
    z = np.linspace(0, p.H, 7)
    assert g(z) == pytest.approx(p.a / p.b * np.sqrt(z), rel=1e-15)
    v = (2.0 / 3.0) * (p.H**1.5 - z**1.5)
    assert v / v[0] == pytest.approx(dy.bagnold_velocity(z / p.H), rel=1e-14)


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(t_end=-1.0), "t_end"),
    (dict(t_end=1.0, method="RK45"), "method"),
    (dict(t_end=1.0, rtol=1.0), "rtol"),
    (dict(t_end=1.0, initial="parabola"), "bagnold"),
    (dict(t_end=1.0, initial=np.ones(3)), "length"),
    (dict(t_end=1.0, stop_below=0.0), "stop_below"),
])
def test_evolve_validation(kwargs: dict, fragment: str) -> None:
    p = incline_problem(JOP, 24.0, 2.0)
    initial = kwargs.pop("initial", "bagnold")
    with pytest.raises(ValueError, match=fragment):
        dy.evolve(p, initial, n=8, **kwargs)


def test_decay_above_hstop_is_reported() -> None:
    p = incline_problem(JOP, 24.0, 4.0)
    with pytest.raises(ValueError, match="H_stop"):
        tr.decay_to_rest(p, n=12, t_max=50.0)


@pytest.mark.parametrize("max_steps", [1, 7, 60])
def test_max_steps_stops_as_documented(max_steps: int) -> None:
    # the step budget is a continuous event (a discontinuous one made scipy's
    # event root-finder fail with "f(a) and f(b) must have different signs")
    p = incline_problem(JOP, 24.0, 4.0)
    ev = dy.evolve(p, "bagnold", 500.0, max_steps=max_steps, n=16)
    assert ev.stop_reason == "max_steps"
    assert max_steps <= ev.stats.steps <= max_steps + 1
    assert 0 < ev.t[-1] < 500.0 and np.all(np.diff(ev.t) > 0)
