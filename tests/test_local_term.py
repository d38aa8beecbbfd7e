"""A general local term f(g, s) in the solvers (issue 13, step 1).

Every problem carries a local term (``problem.local_term``: the quadratic of
its ``a`` and ``b`` when ``local = None``), and the solvers read only it.  A
problem given an explicit ``QuadraticLocalTerm`` equal to its quadratic must
give the same steady states, spectra and dynamics to round-off, and a term
that is not a ``QuadraticLocalTerm`` (the default weighted forms, ``z_y f``)
the same as the quadratic's own weighted forms (``z_y/s`` weight).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ngf_spectral.analysis.incline import incline_problem, solve_incline
from ngf_spectral.model.local_term import LocalTerm, QuadraticLocalTerm
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.solvers import bvp, dynamics, eigen
from ngf_spectral.solvers.continuation import march
from ngf_spectral.spectral.collocation import build_mesh


def _with_quadratic(p: FluidityProblem) -> FluidityProblem:
    return dataclasses.replace(p, local=QuadraticLocalTerm(p.a, p.b))


#: Fr at theta = 24 deg, H = 20 d, z_top = 0.5 (Jop, glass beads), printed before issue 13
def test_quadratic_local_term_reproduces_froude_numbers() -> None:
    rh = JopRheology(GLASS_BEADS)
    mu = math.tan(math.radians(24.0))
    for z_top in (0.5, 0.0):
        p = incline_problem(rh, 24.0, 40.0, z_top=z_top)
        q = _with_quadratic(p)
        hs = 0.5 * math.pi / math.sqrt(p.a)
        Hs = [15.0, 25.0, 40.0]
        ref = march(p.with_H, hs, Hs, tol=1e-11)
        new = march(q.with_H, hs, Hs, tol=1e-11)
        for r, n in zip(ref, new, strict=True):
            assert n.problem.local is not None
            fr_r = mu * r.first_moment() / r.problem.H**1.5
            fr_n = mu * n.first_moment() / n.problem.H**1.5
            assert abs(fr_n - fr_r) <= 1e-11 * fr_r


def test_residual_and_jacobian_agree_with_the_quadratic() -> None:
    rh = JopRheology(GLASS_BEADS)
    p = incline_problem(rh, 25.0, 30.0, z_top=0.0)
    q = _with_quadratic(p)
    st = solve_incline(GLASS_BEADS, 25.0, 30.0, z_top=0.0)
    mesh = build_mesh(p, n=40)
    rng = np.random.default_rng(3)
    u = mesh.join(np.interp(mesh.z, st.z, st.g) * (1 + 0.1 * rng.standard_normal(mesh.S)), np.zeros(mesh.S))
    mq = mesh.with_problem(q)
    r0, r1 = bvp.residual(mesh, u), bvp.residual(mq, u)
    assert np.max(np.abs(r1 - r0)) <= 1e-13 * np.max(np.abs(r0))
    J0, J1 = bvp.jacobian(mesh, u), bvp.jacobian(mq, u)
    assert np.max(np.abs(J1 - J0)) <= 1e-13 * np.max(np.abs(J0))


def test_flowing_spectrum_and_dynamics_agree_with_the_quadratic() -> None:
    rh = JopRheology(GLASS_BEADS)
    p = incline_problem(rh, 24.0, 20.0)
    q = _with_quadratic(p)
    hs = 0.5 * math.pi / math.sqrt(p.a)
    st_p = march(p.with_H, hs, [20.0], tol=1e-11)[0]
    st_q = march(q.with_H, hs, [20.0], tol=1e-11)[0]
    s_p = eigen.spectrum(p, st_p, modes=2)
    s_q = eigen.spectrum(q, st_q, modes=2)
    np.testing.assert_allclose(s_q.growth_rates, s_p.growth_rates, rtol=1e-9)
    assert np.all(s_q.growth_rates < 0)  # the flowing state is stable
    # static spectrum (H_stop eigenproblem) through the local branch: Eq. 10's rate
    s0 = eigen.spectrum(q, modes=1)
    assert abs(s0.leading - q.kappa * (q.a - (0.5 * math.pi / q.H) ** 2)) <= 1e-10 * abs(s0.leading)
    sd_p, sd_q = dynamics.semi_discretise(p, n=24), dynamics.semi_discretise(q, n=24)
    y = st_p(sd_p.mesh.z_t) * 1.3
    np.testing.assert_allclose(sd_q.rhs(0.0, y), sd_p.rhs(0.0, y), rtol=0, atol=1e-11 * np.max(np.abs(sd_p.rhs(0.0, y))))
    np.testing.assert_allclose(sd_q.jac(0.0, y), sd_p.jac(0.0, y), rtol=0, atol=1e-12 * np.max(np.abs(sd_p.jac(0.0, y))))
    ev_p = dynamics.evolve(p, lambda z: 0.5 * st_p(z), 200.0, n=24)
    ev_q = dynamics.evolve(q, lambda z: 0.5 * st_p(z), 200.0, n=24)
    assert abs(ev_q.Fr()[-1] - ev_p.Fr()[-1]) <= 1e-7 * ev_p.Fr()[-1]


def test_second_derivative_default_is_a_finite_difference() -> None:
    class Cubic(LocalTerm):
        def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
            return g - g**3 / s

        def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
            return 1 - 3 * g**2 / s

    g = np.linspace(0.1, 2.0, 7)
    s = np.linspace(0.5, 3.0, 7)
    np.testing.assert_allclose(Cubic().dgg(g, s), -6 * g / s, rtol=1e-7)
    np.testing.assert_allclose(QuadraticLocalTerm(1.0, 2.0).dgg(g, s), -4.0 / s, rtol=0)


def test_local_must_be_a_local_term() -> None:
    with pytest.raises(ValueError, match="local must be a LocalTerm"):
        FluidityProblem(a=1.0, b=1.0, H=2.0, local="quadratic")  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True)
class _PlainQuadratic(LocalTerm):
    """``a g - b g^2/s`` through the *default* weighted forms (``z_y f``, ``z_y f_g``, ...)."""

    a: float
    b: float

    def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a * g - self.b * g * g / s

    def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a - 2.0 * self.b * g / s


@pytest.mark.parametrize("z_top", [0.5, 0.0])
def test_default_weighted_forms_agree_with_the_quadratic(z_top: float) -> None:
    """The general path (multiply z_y into f, f_g; finite-difference f_gg) against the
    quadratic's own (the weight z_y/s): residual, Jacobian, the fold's f_gg rows, the
    method of lines and the batched chord residual agree to round-off (1e-12 relative;
    f_gg by its central difference to 1e-7)."""
    from ngf_spectral.model.local_term import batch_weighted_value
    from ngf_spectral.solvers.collocated import collocated

    p = incline_problem(JopRheology(GLASS_BEADS), 25.0, 30.0, z_top=z_top)
    q = dataclasses.replace(p, local=_PlainQuadratic(p.a, p.b))
    assert type(p.local_term) is QuadraticLocalTerm and p.local_term == QuadraticLocalTerm(p.a, p.b)
    mesh = build_mesh(p, n=30)
    mq = mesh.with_problem(q)
    z = mesh.z
    u = mesh.join(2.0 * np.cos(0.5 * math.pi * z / p.H) * (1.0 + 0.1 * z / p.H), np.zeros(mesh.S))
    r0, r1 = bvp.residual(mesh, u), bvp.residual(mq, u)
    assert np.max(np.abs(r1 - r0)) <= 1e-12 * np.max(np.abs(r0))
    J0, J1 = bvp.jacobian(mesh, u), bvp.jacobian(mq, u)
    assert np.max(np.abs(J1 - J0)) <= 1e-12 * np.max(np.abs(J0))
    e0, e1 = collocated(mesh), collocated(mq)
    gt = mesh.P @ u[: mesh.S]
    f0, f1 = e0.term.weighted_dgg(gt, e0.points), e1.term.weighted_dgg(gt, e1.points)
    assert np.max(np.abs(f1 - f0)) <= 1e-7 * np.max(np.abs(f0))
    rest0, rest1 = e0.term.weighted_dg_at_rest(e0.points), e1.term.weighted_dg_at_rest(e1.points)
    np.testing.assert_allclose(rest1, rest0, rtol=1e-14, atol=0)
    sd0, sd1 = dynamics.semi_discretise(p, mesh), dynamics.semi_discretise(q, mq)
    y = 1.3 * gt
    assert np.max(np.abs(sd1.rhs(0.0, y) - sd0.rhs(0.0, y))) <= 1e-12 * np.max(np.abs(sd0.rhs(0.0, y)))
    assert np.max(np.abs(sd1.jac(0.0, y) - sd0.jac(0.0, y))) <= 1e-12 * np.max(np.abs(sd0.jac(0.0, y)))
    G = np.column_stack([gt, 0.5 * gt])
    B0 = batch_weighted_value([p.local_term, p.local_term], G, e0.points, 7.0)
    B1 = batch_weighted_value([q.local_term, p.local_term], G, e0.points, 7.0)
    assert np.max(np.abs(B1 - B0)) <= 1e-12 * np.max(np.abs(B0))
    np.testing.assert_array_equal(B0[:, 1], p.local_term.weighted_value(0.5 * gt, e0.points, 7.0))


def test_mesh_is_immutable() -> None:
    mesh = build_mesh(FluidityProblem(a=1.0, b=1.0, H=2.0), n=8)
    with pytest.raises(AttributeError, match="read-only"):
        mesh.problem = FluidityProblem(a=2.0, b=1.0, H=2.0)  # type: ignore[misc]


def test_kept_weights_follow_the_points() -> None:
    """The quadratic keeps its weights for the last points (issue 23): evaluated at two sets of
    points in turn (A, B, A), every weighted value and derivative is the closed form
    ``H g (a z_y - b (z_y/s) g)``, ``a z_y - 2 b (z_y/s) g`` at *those* points, to the bit
    (the same products in the same order); and it pickles without them."""
    import pickle

    from ngf_spectral.model.local_term import WeightedPoints

    rng = np.random.default_rng(7)
    term = QuadraticLocalTerm(0.8, 2.5)
    points = [WeightedPoints(s, zy, zy / s) for s, zy in ((rng.uniform(0.1, 2.0, 9), rng.uniform(0.5, 1.5, 9))
                                                          for _ in range(2))]
    for at in (points[0], points[1], points[0], points[1]):
        g = rng.uniform(0.0, 1.0, 9)
        assert np.array_equal(term.weighted_value(g, at, 3.0), 3.0 * g * (0.8 * at.zy - 2.5 * at.zy_rsq * g))
        assert np.array_equal(term.weighted_dg(g, at), 0.8 * at.zy - 2.0 * 2.5 * at.zy_rsq * g)
    copy = pickle.loads(pickle.dumps(term))
    assert copy == term and "_kept" not in copy.__dict__ and "_kept" in term.__dict__
