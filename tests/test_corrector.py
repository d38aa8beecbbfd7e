"""The continuation corrector's costs (issue 23): the parameter derivative without templates, and
chord steps once Newton's steps are small.

:func:`ngf_spectral.solvers.continuation.parameter_derivative` differences the collocated
residual at ``lambda +- h`` through :meth:`CollocatedEquation.residual_change`, which forms
only the rows that depend on the map or the coefficients.  Checked against the residuals
themselves (each with its full system template, as before), and the derivative against an
independent Richardson-extrapolated central difference at steps 1e3 times larger.  The chord
steps must leave a trace through a fold as it was (the same steps, points to the corrector's
tolerance) with fewer factorisations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ngf_spectral.analysis.spec import Incline
from ngf_spectral.model.problem import parse_bc, scaled_problem
from ngf_spectral.model.rheology import GLASS_BEADS
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.solvers.bvp import initial_state, residual
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.solvers.continuation import LinearParameter, LogParameter, parameter_derivative
from ngf_spectral.spectral.collocation import Mesh


def _weakening_family(z_top: float, base: str):
    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.2, 20.0)
    spec = Incline(rh, z_top, parse_bc("neumann"), parse_bc(base))
    return lambda H: spec.problem(24.0, H)


CASES = [
    # (family, parameter map, lambda, breakpoints, degrees): H through the map (one and three
    # pieces, a Robin base whose row scales with H), R through a and b on a fixed map
    (_weakening_family(0.5, "dirichlet"), LinearParameter(), 2.7, [0.0, 1.0], 40),
    (_weakening_family(0.0, "robin:0.7"), LinearParameter(), 0.9, [0.0, 0.3, 0.7, 1.0], [20, 24, 16]),
    (scaled_problem, LogParameter(1.0), math.log(3.0), [0.0, 0.5, 1.0], 24),
]


def _state(mesh: Mesh) -> np.ndarray:
    H = mesh.problem.H
    return initial_state(mesh, lambda z: 0.3 * np.cos(0.5 * math.pi * z / H) * (1.0 + 0.2 * z / H))


@pytest.mark.parametrize("family, pmap, lam, bp, n", CASES)
def test_residual_change_is_the_difference_of_the_residuals(family, pmap, lam, bp, n) -> None:
    mesh = Mesh(family(pmap.parameter(lam)), bp, n)
    u = _state(mesh)
    other = mesh.with_problem(family(pmap.parameter(lam * 1.01)))
    direct = residual(mesh, u) - residual(other, u)  # both with their templates
    change = collocated(mesh).residual_change(collocated(other), u)
    # the template products carry round-off of the size of their largest terms
    scale = np.max(np.abs(residual(mesh, u))) + np.max(np.abs(collocated(mesh).template @ np.abs(u)))
    assert np.max(np.abs(change - direct)) <= 1e-13 * scale
    assert np.max(np.abs(direct)) > 1e-5 * scale  # the check is not of a vanishing difference


def test_residual_change_on_other_pieces_falls_back_to_the_residuals() -> None:
    family = _weakening_family(0.5, "dirichlet")
    mesh = Mesh(family(2.0), [0.0, 1.0], 30)
    other = Mesh(family(2.1), [0.0, 0.5, 1.0], [15, 14])
    u = _state(mesh)
    assert other.size == u.size
    change = collocated(mesh).residual_change(collocated(other), u)
    assert np.array_equal(change, residual(mesh, u) - residual(other, u))


@pytest.mark.parametrize("family, pmap, lam, bp, n", CASES)
def test_parameter_derivative_against_richardson(family, pmap, lam, bp, n) -> None:
    mesh = Mesh(family(pmap.parameter(lam)), bp, n)
    u = _state(mesh)

    def central(h: float) -> np.ndarray:
        plus = mesh.with_problem(family(pmap.parameter(lam + h)))
        minus = mesh.with_problem(family(pmap.parameter(lam - h)))
        return (residual(plus, u) - residual(minus, u)) / (2.0 * h)

    h = 1e-3 * pmap.scale(lam)
    reference = (4.0 * central(h / 2) - central(h)) / 3.0  # O(h^4): ~1e-12 relative
    got = parameter_derivative(family, pmap, mesh, u, lam)
    # the package's step 1e-6: truncation ~1e-12, round-off ~eps/1e-6 ~ 1e-10 of the residual's terms
    assert np.max(np.abs(got - reference)) <= 1e-8 * np.max(np.abs(reference))


def test_chord_steps_keep_the_trace_with_fewer_factorisations(monkeypatch: pytest.MonkeyPatch) -> None:
    """A velocity-weakening branch (delta_mu 0.02, 24 deg) from the tall layer down through its fold:
    the same points (H and g to 1e-11 of the pure-Newton trace's) at fewer dense factorisations."""
    from ngf_spectral.analysis.weakening_branch import tall_layer_state
    from ngf_spectral.solvers import continuation, newton
    from ngf_spectral.solvers.continuation import trace_branch

    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    H0 = 7.8
    start = tall_layer_state(rh, 24.0, H0)
    family = start.problem.with_H
    count = {"lu": 0}
    lu_factor = newton.lu_factor

    def counted(J: np.ndarray):  # type: ignore[no-untyped-def]
        count["lu"] += 1
        return lu_factor(J)

    monkeypatch.setattr(newton, "lu_factor", counted)

    def trace():  # type: ignore[no-untyped-def]
        count["lu"] = 0
        tr = trace_branch(family, start.mesh, start.u, H0, -1.0, stop=lambda H, g: None, ds_max=0.04,
                          max_steps=40)
        return tr, count["lu"]

    chord, n_chord = trace()
    monkeypatch.setattr(continuation, "_CORRECTOR_CHORD_SWITCH", 0.0)
    plain, n_plain = trace()
    assert chord.turning_points and chord.turning_points == plain.turning_points  # through the fold
    assert len(chord.points) == len(plain.points)
    assert np.max(np.abs(chord.H - plain.H) / plain.H) <= 1e-11
    g_scale = float(np.max(start.g))
    assert max(float(np.max(np.abs(a.g - b.g))) for a, b in zip(chord.points, plain.points, strict=True)) <= 1e-11 * g_scale
    assert [p.newton_iterations for p in chord.points] == [p.newton_iterations for p in plain.points]
    assert n_chord < 0.9 * n_plain, (n_chord, n_plain)
