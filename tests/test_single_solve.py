"""One solve from its predictor (issue 23): the two-mode onset start, and the entry points' warnings.

The two-mode start is checked against its own definition -- the Galerkin projections of the
steady equation, integrated independently by mpmath at 30 digits -- and by what it is for:
fewer Newton iterations than the one-mode state, on the same mesh, to the same state.
"""

from __future__ import annotations

import functools
import math
import warnings

import mpmath
import numpy as np
import pytest

from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.incline import incline_curve, solve_incline, unit_scaled
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.errors import AngleUnitWarning
from ngf_spectral.model.problem import FluidityProblem, scaled_problem
from ngf_spectral.model.rheology import GLASS_BEADS, make_rheology
from ngf_spectral.solvers.bvp import initial_state, solve_from
from ngf_spectral.solvers.continuation import leading_order_guess
from ngf_spectral.spectral.collocation import apriori_mesh


def _projections(a: float, b: float, H: float, z_top: float, c1: float, c3: float) -> list[float]:
    """``(a - j^2 k^2) c_j H/2 - b int_0^H g^2 cos(j k z)/sqrt(z + z_top) dz`` for j = 1, 3, with
    ``g = c1 cos(k z) + c3 cos(3 k z)``, by mpmath (tanh-sinh copes with z_top = 0's endpoint)."""
    mpmath.mp.dps = 30
    k = mpmath.pi / (2 * mpmath.mpf(H))
    g = lambda z: c1 * mpmath.cos(k * z) + c3 * mpmath.cos(3 * k * z)  # noqa: E731
    out = []
    for j, c in ((1, c1), (3, c3)):
        proj = mpmath.quad(lambda z, j=j: g(z) ** 2 * mpmath.cos(j * k * z) / mpmath.sqrt(z + z_top), [0, H])
        out.append(float((a - (j * k) ** 2) * c * mpmath.mpf(H) / 2 - b * proj))
    return out


@pytest.mark.parametrize(("R", "z_top"), [(1.01, 0.0), (1.5, 0.0), (1.5, 0.5), (1.9, 2.0)])
def test_two_mode_start_solves_its_galerkin_equations(R: float, z_top: float) -> None:
    """Below R = 2 (paper BCs) the predictor is ``c1 cos(kz) + c3 cos(3kz)`` with both Galerkin
    projections zero (mpmath at 30 digits: to 1e-13 of the linear term), c3 of the sign and
    size the quadratic term gives (negative, a few % of c1)."""
    H = 3.0
    k = 0.5 * math.pi / H
    a = (k * R) ** 2  # a H^2 = (pi R/2)^2: H/H_stop = R with the paper's BCs
    p = FluidityProblem(a=a, b=0.7 * a, H=H, z_top=z_top)  # (Neumann surface, Dirichlet base)
    assert p.paper_bcs and p.R == pytest.approx(R, rel=1e-14)
    guess = leading_order_guess(p)
    z = np.array([0.0, H])
    c1_plus_c3, c3_sign = guess(z)[0], guess(np.array([H / 3.0]))[0]  # cos(3k H/3) = cos(pi/2) = 0
    c1 = c3_sign / math.cos(k * H / 3.0)
    c3 = c1_plus_c3 - c1
    assert abs(guess(z)[1]) <= 1e-15 * c1  # g(H) = 0 (Dirichlet base)
    residual = _projections(a, p.b, H, z_top, c1, c3)
    scale = abs((a - k * k) * c1 * H / 2)
    assert max(abs(r) for r in residual) <= 1e-13 * scale
    assert -0.2 * c1 < c3 < 0.0


def _one_mode_amplitude(p: FluidityProblem) -> float:
    """The weakly nonlinear one-mode amplitude ``(a - k^2) (H/2) / (b int cos^3(kz)/sqrt(z + z_top))``
    (the predictor before the second mode), its integral by mpmath."""
    mpmath.mp.dps = 30
    k = mpmath.pi / (2 * mpmath.mpf(p.H))
    i3 = mpmath.quad(lambda z: mpmath.cos(k * z) ** 3 / mpmath.sqrt(z + p.z_top), [0, p.H])
    return float((p.a - k * k) * mpmath.mpf(p.H) / 2 / (p.b * i3))


@pytest.mark.parametrize(("case", "most", "before"), [("R = 1.5", 5, 8), ("H = 4, z_top = 0", 5, 9),
                                                      ("H = 4, z_top = 0.5", 4, 7)])
def test_two_mode_start_saves_newton_iterations(case: str, most: int, before: int) -> None:
    """Counted (issue 23): Newton from the two-mode start takes ``most`` iterations or fewer where the
    one-mode state takes ``before`` (Eq. 18 at R = 1.5; Jop at 24 deg, H = 4 d), on the same a-priori
    mesh and to the same state (first moment within 1e-13 of the one-mode start's)."""
    if case.startswith("R"):
        p = unit_scaled(scaled_problem(1.5))
    else:
        z_top = 0.0 if case.endswith("= 0") else 0.5
        flow = solve_incline(GLASS_BEADS, 24.0, 4.0, z_top=z_top)
        assert flow.state is not None
        p = unit_scaled(flow.state.problem)
    mesh = apriori_mesh(p, 1e-10)
    st = solve_from(mesh, initial_state(mesh, leading_order_guess(p)), tol=1e-10)
    assert st.newton.iterations <= most, st.newton.step_history
    k, c = 0.5 * math.pi / p.H, _one_mode_amplitude(p)
    one_mode = solve_from(mesh, initial_state(mesh, lambda z: c * np.cos(k * z)), tol=1e-10)
    assert one_mode.newton.iterations == before
    assert st.first_moment() == pytest.approx(one_mode.first_moment(), rel=1e-13)


def _warned_file(call: object) -> str:
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        call()  # type: ignore[operator]
    hits = [w for w in record if issubclass(w.category, AngleUnitWarning)]
    assert len(hits) == 1, [str(w.message) for w in record]
    return hits[0].filename


def test_small_angle_warning_names_the_callers_line() -> None:
    """solve_incline's and incline_curve's radians-as-degrees warning points at the line that called
    them (this file), not into the package (it named analysis/incline.py)."""
    # 1.5 deg is below theta_1: rest, no flowing solve
    assert _warned_file(lambda: solve_incline(GLASS_BEADS, 1.5, 10.0)) == __file__
    assert _warned_file(lambda: incline_curve(GLASS_BEADS, 1.5, [5.0, 10.0])) == __file__
    # checks further down the package (validation.user_stacklevel): H_stop through the incline
    # object (it named analysis/spec.py) and through stopping_height, one call deeper
    rheology = make_rheology("jop", GLASS_BEADS)
    assert _warned_file(lambda: Incline.build(GLASS_BEADS).hstop(1.5)) == __file__
    assert _warned_file(lambda: stopping_height(rheology, 1.5)) == __file__


def test_rescaled_state_is_the_state_its_constructor_builds() -> None:
    """rescaled_state builds the rescaled SteadyState without the constructor (issue 23): the result
    equals, field by field, the one the constructor builds from the same values (its derived report
    included), is read-only, and solves the physical problem (collocation residual at round-off of
    the unit-scale one's, relative to max |F| of the start)."""
    from ngf_spectral.solvers.bvp import SteadyState, rescaled_state, residual

    flow = solve_incline(GLASS_BEADS, 24.0, 4.0, z_top=0.0)
    assert flow.state is not None
    p = flow.state.problem
    unit = solve_from(apriori_mesh(unit_scaled(p), 1e-10),
                      initial_state(apriori_mesh(unit_scaled(p), 1e-10), leading_order_guess(unit_scaled(p))))
    c = unit.problem.b / p.b
    fast = rescaled_state(unit, p)
    built = SteadyState(p, unit.mesh.with_problem(p), unit.u * c, unit.coefficient_tail, unit.newton,
                        unit.resolution_history, N=unit.N, error_estimate=unit.error_estimate, status=unit.status)
    assert type(fast) is SteadyState and fast == built
    assert (fast.converged, fast.message, fast.N, fast.error_estimate) == (
        built.converged, built.message, built.N, built.error_estimate)
    assert not fast.u.flags.writeable and not unit.u.flags.writeable
    assert np.array_equal(fast.u, unit.u * c) and fast.problem == p and fast.mesh.problem == p
    start = residual(fast.mesh, initial_state(fast.mesh, lambda z: fast.max_g * np.cos(0.5 * math.pi * z / p.H)))
    assert float(np.max(np.abs(residual(fast.mesh, fast.u)))) <= 1e-11 * float(np.max(np.abs(start)))


def test_tall_layer_start_meets_the_neumann_surface() -> None:
    """The tall-layer composite at a Neumann surface (R >= 2) has dg/dz = 0 at z = 0 (its outer
    solution's slope taken out over the surface layer) and keeps the surface layer's value
    g(0) = (a/b) h0 a^(-1/4) at z_top = 0 (h0 of the free-surface inner problem); its slope is
    measured by a one-sided difference of the guess itself.  (R >= 30: the base's wall layer,
    ~exp(-sqrt(a) H) at the surface, is below round-off there.)"""
    from ngf_spectral.solvers.continuation import SURFACE_LAYER_H0

    for R in (30.0, 3e3):
        p = unit_scaled(scaled_problem(R))
        guess = leading_order_guess(p)
        h = 1e-6 / math.sqrt(p.a)
        z = np.array([0.0, h, 2.0 * h])
        g0, g1, g2 = guess(z)
        scale = p.a / p.b * p.a ** -0.25
        assert g0 == pytest.approx(scale * SURFACE_LAYER_H0, rel=1e-12)
        slope = (-3.0 * g0 + 4.0 * g1 - g2) / (2.0 * h)  # one-sided, second order
        outer_slope = p.a / p.b * 0.5 / math.sqrt(SURFACE_LAYER_H0**2 / math.sqrt(p.a))
        assert abs(slope) <= 1e-5 * outer_slope


@pytest.mark.parametrize(("H", "z_top", "most_lu", "most_it"), [(64.0, 0.0, 2, 6), (300.0, 0.0, 1, 10),
                                                              (300.0, 0.5, 1, 14)])
def test_tall_layer_start_factorisations(H: float, z_top: float, most_lu: int, most_it: int) -> None:
    """Counted (issue 23): the single solve of a tall layer (Jop, 24 deg) factors its Jacobian at
    most ``most_lu`` times in ``most_it`` Newton iterations (2 in 8, 2 in 8, 2 in 7 before the
    surface slope was taken out of the start), to the state the march reaches (Fr within 1e-12)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from _baselines import LUCounter  # (counts CollocatedEquation.factor_jacobian)

    from ngf_spectral.analysis.incline import incline_curve

    with LUCounter() as lu:
        flow = solve_incline(GLASS_BEADS, 24.0, H, z_top=z_top)
    assert lu.factorisations <= most_lu
    assert flow.state is not None and flow.state.newton.iterations <= most_it
    marched = incline_curve(GLASS_BEADS, 24.0, [H], z_top=z_top)[0]
    assert flow.Fr == pytest.approx(marched.Fr, rel=1e-12)


def test_the_rescaled_state_shortcut_copies_no_cache() -> None:
    """rescaled_state copies a SteadyState's instance dict and replaces problem, mesh and u: valid
    only while SteadyState keeps no cached property (a cache of the old state, e.g. of its Fr,
    would be copied with it, stale).  A cached property added to SteadyState must change
    rescaled_state first."""
    from ngf_spectral.solvers.bvp import SteadyState

    cached = [name for cls in SteadyState.__mro__ for name, v in vars(cls).items()
              if isinstance(v, functools.cached_property)]
    assert cached == []
