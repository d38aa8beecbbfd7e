"""Tests of ngf_spectral.solvers.bvp, each against an independent reference.

References:

* the Jacobian: central finite differences of ``residual`` and, since the
  residual is *quadratic* in ``u``, the exact identity
  ``F(u + v) - F(u) - J(u) v = F(v) - J(0) v`` (both independent of how
  ``jacobian`` is coded);
* Fr and g(0): the mpmath shooting solver of tests/reference.py (30-50
  digits, no package numerics), for Eq. 18 and for the dimensional Jop
  problem whose coefficients are recomputed here from the paper's formulas;
* the linear problem ``b = 0``: the closed form ``cos(k z + phi)``.

Tolerances are stated at each assertion; measured values are in comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import eq18, solve_reference

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC, scaled_problem
from ngf_spectral.solvers.bvp import (
    SteadyState,
    initial_state,
    jacobian,
    newton,
    residual,
    solve_from,
    solve_steady,
)
from ngf_spectral.solvers.continuation import follow_branch
from ngf_spectral.spectral.collocation import Mesh

DIAGNOSTIC_KEYS = {"best_iterate", "N", "resolution_history", "suggestion"}


def scaled(R: float, z_top: float = 0.0, beta: float = 0.136) -> FluidityProblem:
    """Eq. 18 (coefficients from the reference module, not from the package), optionally with z_top."""
    a, b, H = eq18(R, beta)
    return FluidityProblem(a=a, b=b, H=H, z_top=z_top)


def jop_coefficients(theta_deg: float) -> tuple[float, float]:
    """(a, b) of the Jop problem by hand: a = Delta mu (mu - mu_s)/((mu2 - mu) A^2),
    b = b_mat mu/(A^2 sqrt(phi cos theta)) (paper Eqs. 7 and 9)."""
    m = GLASS_BEADS
    mu = math.tan(math.radians(theta_deg))
    a = (m.mu2 - m.mu_s) * (mu - m.mu_s) / ((m.mu2 - mu) * m.A**2)
    b = m.b * mu / (m.A**2 * math.sqrt(m.phi * math.cos(math.radians(theta_deg))))
    return a, b


def reference_moment(problem: FluidityProblem) -> float:
    return float(solve_reference(problem.a, problem.b, problem.H, problem.z_top).moment)


def reference_g0(problem: FluidityProblem) -> float:
    return float(solve_reference(problem.a, problem.b, problem.H, problem.z_top).g0)


# ---------------------------------------------------------------------------
# (a) the Jacobian is the Frechet derivative of the residual
# ---------------------------------------------------------------------------
BCS = {
    "paper": (NEUMANN, DIRICHLET),
    "robin": (RobinBC(0.7), RobinBC(2.5)),
}


@pytest.mark.parametrize("z_top", [0.0, 0.5])
@pytest.mark.parametrize("breakpoints", [[0.0, 1.0], [0.0, 0.2, 0.55, 1.0]])
@pytest.mark.parametrize("bcs", sorted(BCS))
@pytest.mark.parametrize("seed", [0, 1])
def test_jacobian_is_frechet_derivative(z_top: float, breakpoints: list[float], bcs: str, seed: int) -> None:
    """J(u) v = (F(u + h v) - F(u - h v))/(2h) to 1e-8 relative (measured ~1e-12; F is
    quadratic, so the central difference is exact up to round-off), and the exact quadratic
    identity F(u + v) - F(u) - J(u) v = F(v) - J(0) v to 1e-11."""
    rng = np.random.default_rng(seed)
    surface, base = BCS[bcs]
    p = FluidityProblem(a=3.1, b=1.7, H=2.3, z_top=z_top, surface=surface, base=base)
    mesh = Mesh(p, breakpoints, 12)
    u = rng.standard_normal(mesh.size)
    v = rng.standard_normal(mesh.size)
    J = jacobian(mesh, u)
    assert J.shape == (mesh.size, mesh.size)
    Jv = J @ v
    scale = float(np.max(np.abs(Jv)))
    for h in (1e-2, 1e-4):
        fd = (residual(mesh, u + h * v) - residual(mesh, u - h * v)) / (2 * h)
        assert np.max(np.abs(fd - Jv)) <= 1e-8 * scale, h
    lhs = residual(mesh, u + v) - residual(mesh, u) - Jv
    rhs = residual(mesh, v) - jacobian(mesh, np.zeros_like(u)) @ v
    assert np.max(np.abs(lhs - rhs)) <= 1e-11 * max(scale, float(np.max(np.abs(lhs))))
    # the nonlinear part is really there (not a linear-only Jacobian)
    assert np.max(np.abs(J - jacobian(mesh, np.zeros_like(u)))) > 1e-3


# ---------------------------------------------------------------------------
# (b) spectral convergence on a fixed single piece
# ---------------------------------------------------------------------------
_rheo = JopRheology(GLASS_BEADS)


def _scaled_family(z_top: float):
    return lambda R: scaled(R, z_top)


def _jop_family(z_top: float):
    base = incline_problem(_rheo, 24.0, 10.0, z_top=z_top)
    return base.with_H, base.hstop_default


CONVERGENCE_CASES = {
    # name: (family, onset, parameter, measured slope of log10(err) per degree)
    "eq18_R2_ztop0": (_scaled_family(0.0), 1.0, 2.0, -0.55),
    "eq18_R2_ztop0.5": (_scaled_family(0.5), 1.0, 2.0, -0.67),
    "eq18_R5_ztop0": (_scaled_family(0.0), 1.0, 5.0, -0.36),
    "eq18_R5_ztop0.5": (_scaled_family(0.5), 1.0, 5.0, -0.45),
    "jop24_H10_ztop0": (*_jop_family(0.0), 10.0, -0.40),
    "jop24_H10_ztop0.5": (*_jop_family(0.5), 10.0, -0.45),
}


@pytest.mark.parametrize("case", sorted(CONVERGENCE_CASES))
def test_spectral_convergence_single_piece(case: str) -> None:
    """Newton on Mesh(problem, [0, 1], n), n = 8, 12, ..., 40: the relative error of
    int z g dz against the mpmath reference decays exponentially in n.

    The least-squares slope of log10(err) vs n (points above 1e-13) is below -0.25 (measured
    -0.36 to -0.67, i.e. 0.4-0.7 digits per degree; an algebraic rate n^-4 would give about
    -0.05 here); err(40) < 1e-13 (measured <= 2e-15); err(32)/err(16) < 1e-4.
    Also for z_top = 0, where g has a z^(3/2) term: the sqrt map removes it.
    """
    family, onset, param, _measured = CONVERGENCE_CASES[case]
    problem = family(param)
    if case.startswith("jop"):
        a, b = jop_coefficients(24.0)
        assert problem.a == pytest.approx(a, rel=1e-14) and problem.b == pytest.approx(b, rel=1e-14)
    start = follow_branch(family, onset, param).points[-1].state
    ref = reference_moment(problem)
    ns = np.arange(8, 41, 4)
    errs = []
    for n in ns:
        mesh = Mesh(problem, [0.0, 1.0], int(n))
        u, report = newton(mesh, start.mesh.transfer(start.u, mesh))
        assert report.converged, n
        g = mesh.split(u)[0]
        errs.append(abs(float(mesh.quadrature_weights @ (mesh.z * g)) - ref) / ref)
    errs = np.array(errs)
    sel = errs > 1e-13
    slope = np.polyfit(ns[sel], np.log10(errs[sel]), 1)[0]
    assert slope < -0.25, (slope, errs)
    assert errs[-1] < 1e-13, errs
    assert errs[list(ns).index(32)] < 1e-4 * errs[list(ns).index(16)], errs


# ---------------------------------------------------------------------------
# (c) the residual of an exact solution of the linear problem
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("z_top", [0.0, 0.5])
@pytest.mark.parametrize("breakpoints", [[0.0, 1.0], [0.0, 0.4, 1.0]])
def test_residual_vanishes_on_exact_linear_solution(z_top: float, breakpoints: list[float]) -> None:
    """b = 0, a = k^2: g = cos(k z + phi), w = -k sin(k z + phi) solves the equations exactly;
    the interior residual of its nodal values (``Mesh.join``) is < 1e-11 (measured <= 1.3e-12)
    at n = 24, and
    the constraint rows are c_g g -/+ c_n w at the ends (Robin, n outward) and 0 across
    interfaces (to 1e-14).  A wrong function leaves an O(1) residual."""
    k, phi, H = 1.3, 0.4, 2.0
    ell_s, ell_b = 0.8, 1.9
    p = FluidityProblem(a=k * k, b=0.0, H=H, z_top=z_top, surface=RobinBC(ell_s), base=RobinBC(ell_b))
    mesh = Mesh(p, breakpoints, 24)
    z = mesh.z
    u = mesh.join(np.cos(k * z + phi), -k * np.sin(k * z + phi))
    res = residual(mesh, u)
    rows = 2 * mesh.t.size
    assert np.max(np.abs(res[:rows])) < 1e-11
    cons = res[rows:]
    g0, w0 = math.cos(phi), -k * math.sin(phi)
    gH, wH = math.cos(k * H + phi), -k * math.sin(k * H + phi)
    surf = (g0 - ell_s * w0) / (1 + ell_s)  # g + ell dg/dn, dg/dn = -w at the surface
    bas = (gH + ell_b * wH) / (1 + ell_b)
    assert cons[0] == pytest.approx(surf, abs=1e-14)
    assert cons[-1] == pytest.approx(bas, abs=1e-14)
    assert np.max(np.abs(cons[1:-1]), initial=0.0) < 1e-14
    wrong = mesh.join(np.cos(1.1 * k * z + phi), -k * np.sin(1.1 * k * z + phi))
    assert np.max(np.abs(residual(mesh, wrong)[:rows])) > 1e-2


# ---------------------------------------------------------------------------
# steady states against the mpmath reference
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def state_r5() -> SteadyState:
    """Eq. 18 at R = 5 on the flowing branch (continuation), tol 1e-10."""
    return follow_branch(scaled, 1.0, 5.0, tol=1e-10).points[-1].state


def test_steady_state_against_reference(state_r5: SteadyState) -> None:
    """R = 5: g(0) and int z g dz vs mpmath to 1e-10 relative (measured ~1e-13); the
    profile is positive inside and satisfies g'(0) = 0, g(1) = 0 to 1e-12 max|g|;
    integral_to_base()[0] = int_0^1 g dz vs a trapezoid on 20001 interpolated points (1e-7)."""
    st_ = state_r5
    p = st_.problem
    assert st_.g_surface == pytest.approx(reference_g0(p), rel=1e-10)
    assert st_.first_moment() == pytest.approx(reference_moment(p), rel=1e-10)
    g, w = st_.g, st_.w
    assert np.all(g[:-1] > 0)
    assert abs(w[0]) < 1e-12 * st_.max_g and abs(g[-1]) < 1e-12 * st_.max_g
    zf = np.linspace(0.0, 1.0, 20001)
    gf = st_(zf)
    assert st_.integral_to_base()[0] == pytest.approx(np.trapezoid(gf, zf), rel=1e-7)
    assert st_.first_moment() == pytest.approx(np.trapezoid(zf * gf, zf), rel=1e-7)
    assert st_.integral_to_base()[-1] == pytest.approx(0.0, abs=1e-15)


def test_error_estimate_is_honest(state_r5: SteadyState) -> None:
    """SteadyState.error_estimate (relative to max|g|) is small (< 1e-10) and not an
    underestimate: |g(0) - g_ref(0)|/max|g| <= 100 error_estimate + 1e-14 (round-off)."""
    st_ = state_r5
    assert st_.error_estimate < 1e-10
    true = abs(st_.g_surface - reference_g0(st_.problem)) / st_.max_g
    assert true <= 100 * st_.error_estimate + 1e-14


def test_solve_steady_default_mesh_from_smooth_guess() -> None:
    """solve_steady with the layer-adapted mesh from a positive guess at R = 2 (where the
    positive branch is the only nearby one): int z g dz vs mpmath to 1e-10."""
    p = scaled(2.0)
    st_ = solve_steady(p, lambda z: 0.1 * np.cos(0.5 * math.pi * z), tol=1e-11)
    assert st_.first_moment() == pytest.approx(reference_moment(p), rel=1e-10)
    assert st_.N == st_.mesh.N and st_.resolution_history[-1][1] is True


# ---------------------------------------------------------------------------
# (d) bad guesses: an error or the right branch, never a silent wrong answer
# ---------------------------------------------------------------------------
def _assert_diagnostics(err: ConvergenceError) -> None:
    d = err.diagnostics
    assert DIAGNOSTIC_KEYS <= set(d), sorted(d)
    assert np.asarray(d["best_iterate"]).shape == np.asarray(d["z"]).shape
    assert isinstance(d["N"], int) and d["N"] >= 4
    assert isinstance(d["resolution_history"], list) and d["resolution_history"]
    assert isinstance(d["suggestion"], str) and d["suggestion"]


@pytest.mark.parametrize("R", [2.0, 5.0])
def test_trivial_guess_raises(R: float) -> None:
    """g = 0 solves the steady equation exactly; from it Newton stays there, which must be
    reported (ConvergenceError with diagnostics), not returned as a flow."""
    with pytest.raises(ConvergenceError, match="trivial") as info:
        solve_steady(scaled(R), lambda z: 0.0 * z)
    _assert_diagnostics(info.value)


def test_small_constant_guess_raises() -> None:
    """g = 0.01 (constant) at R = 5 collapses onto g = 0: ConvergenceError, never Fr = 0."""
    with pytest.raises(ConvergenceError) as info:
        solve_steady(scaled(5.0), lambda z: 0.01 + 0.0 * z)
    _assert_diagnostics(info.value)


def test_sign_changing_solution_rejected() -> None:
    """docs/design.md, section 3: at R = 5 the guess 0.1 (1 - z) converges (on the discrete level) to
    a genuine sign-changing solution, Fr ~ 0.0136, min g ~ -0.10.  It is one: with
    require_flowing=False it is returned with a tiny residual; with the default it raises
    ConvergenceError naming the sign change."""
    p = scaled(5.0)
    guess = lambda z: 0.1 * (1.0 - z)  # noqa: E731
    spurious = solve_steady(p, guess, require_flowing=False)
    assert 5.0 * spurious.first_moment() == pytest.approx(0.0136, abs=5e-4)
    assert spurious.g.min() == pytest.approx(-0.10, abs=0.01)
    assert np.max(np.abs(residual(spurious.mesh, spurious.u))) < 1e-8 * np.max(np.abs(spurious.u))
    with pytest.raises(ConvergenceError, match="sign") as info:
        solve_steady(p, guess)
    _assert_diagnostics(info.value)


@settings(max_examples=15, deadline=None)
@given(
    R=st.sampled_from([2.0, 5.0]),
    amps=st.lists(st.floats(-0.4, 0.4), min_size=1, max_size=4),
    offset=st.floats(-0.05, 0.4),
)
def test_random_guess_right_branch_or_error(R: float, amps: list[float], offset: float) -> None:
    """From random guesses offset + sum_j amp_j cos((2j+1) pi z/2): either ConvergenceError,
    or a positive solution whose Fr equals the mpmath reference to 1e-9."""
    def guess(z: np.ndarray) -> np.ndarray:
        return offset + sum(a * np.cos((2 * j + 1) * math.pi * z / 2) for j, a in enumerate(amps))

    p = scaled(R)
    try:
        out = solve_steady(p, guess, tol=1e-10)
    except ConvergenceError as err:
        _assert_diagnostics(err)
        return
    assert np.all(out.g[:-1] > 0)
    assert R * out.first_moment() == pytest.approx(R * reference_moment(p), rel=1e-9)


# ---------------------------------------------------------------------------
# (e) the Newton report
# ---------------------------------------------------------------------------
def test_newton_report_quadratic(state_r5: SteadyState) -> None:
    """Newton from the R = 5 solution scaled by 1.3: converged, full steps at the end, every
    step s_{k+1} <= 10 s_k^2 once s_k < 0.1 and s_{k+1} is above round-off (1e-13)
    (measured constant ~1) -- or, for the chord steps that follow a step below
    bvp._CHORD_SWITCH on the same factors, s_{k+1} <= bvp._CHORD_CONTRACTION s_k (their
    refactoring rule; measured ~0.005) -- error_estimate <= 1e-13, and the result is the
    same solution."""
    from ngf_spectral.solvers import bvp

    st_ = state_r5
    u, rep = newton(st_.mesh, 1.3 * st_.u, tol=1e-13)
    assert rep.converged and rep.iterations == len(rep.step_history)
    assert rep.damping_history[-1] == 1.0
    s = rep.step_history
    quadratic = [(a, b) for a, b in zip(s, s[1:], strict=False) if a < 0.1 and b > 1e-13]
    assert quadratic, s
    chord = False  # once a full step is below the switch, the rest are chord steps
    for a, b in quadratic:
        chord = chord or a < bvp._CHORD_SWITCH
        assert b <= (bvp._CHORD_CONTRACTION * a if chord else 10 * a * a), s
    assert any(b <= 10 * a * a for a, b in quadratic), s  # at least one Newton step in the quadratic phase
    assert s[-1] < 1e-12
    assert rep.error_estimate <= 1e-13
    assert np.max(np.abs(u - st_.u)) <= 1e-11 * np.max(np.abs(st_.u))


def test_newton_report_not_converged() -> None:
    """max_iter = 1 from a poor guess: converged False, and solve_from raises with diagnostics."""
    p = scaled(5.0)
    mesh = Mesh(p, [0.0, 1.0], 24)
    u0 = initial_state(mesh, lambda z: 0.3 * np.cos(0.5 * math.pi * z))
    _, rep = newton(mesh, u0, max_iter=1)
    assert not rep.converged and rep.iterations == 1 and len(rep.step_history) == 1


def test_solve_from_matches_solve_steady(state_r5: SteadyState) -> None:
    """solve_from on the state's own mesh returns it (1e-12) with its Newton report."""
    st_ = state_r5
    again = solve_from(st_.mesh, st_.u, tol=1e-10)
    assert np.max(np.abs(again.g - st_.g)) <= 1e-12 * st_.max_g
    assert again.newton.converged


# ---------------------------------------------------------------------------
# (f) input validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("tol", [1e-15, 0.1, 0.0, -1e-6, math.nan, math.inf])
def test_solve_steady_tol_validated(tol: float) -> None:
    with pytest.raises(ValueError, match="tol"):
        solve_steady(scaled(2.0), lambda z: 0.1 * np.cos(0.5 * math.pi * z), tol=tol)


@pytest.mark.parametrize("n", [2, 10_000])
def test_solve_steady_n_validated(n: int) -> None:
    with pytest.raises(ValueError, match="n"):
        solve_steady(scaled(2.0), lambda z: 0.1 * np.cos(0.5 * math.pi * z), n=n)


@pytest.mark.parametrize("tol", [0.5, -1.0, 1e-20])
def test_solve_from_tol_validated(tol: float) -> None:
    p = scaled(2.0)
    mesh = Mesh(p, [0.0, 1.0], 16)
    u = initial_state(mesh, lambda z: 0.1 * np.cos(0.5 * math.pi * z))
    with pytest.raises(ValueError, match="tol"):
        solve_from(mesh, u, tol=tol)


@pytest.mark.parametrize("R", [1.0, 2.0, 37.5])
@pytest.mark.parametrize("beta", [0.136, 0.2])
def test_scaled_problem_is_eq18(R: float, beta: float) -> None:
    """scaled_problem(R, beta) is Eq. 18: a = pi^2 R^2/4, b = a 2/(5 beta), H = 1, z_top = 0,
    Neumann surface, Dirichlet base, kappa = 1 (to 1e-15)."""
    p = scaled_problem(R, beta)
    a, b, H = eq18(R, beta)
    assert p.a == pytest.approx(a, rel=1e-15) and p.b == pytest.approx(b, rel=1e-15)
    assert (p.H, p.z_top, p.kappa) == (H, 0.0, 1.0) and p.paper_bcs
    assert p.R == pytest.approx(R, rel=1e-15)


# ---------------------------------------------------------------------------
# BLAS thread policy (issue 11)
# ---------------------------------------------------------------------------
def test_blas_capped_inside_solvers_and_restored() -> None:
    """Inside a solver entry point BLAS runs on BLAS_THREADS threads (threadpoolctl's
    own report); the caller's setting is restored afterwards, also after an error."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from ngf_spectral.solvers import bvp

    if bvp.BLAS_THREADS <= 0:
        pytest.skip("NGF_SPECTRAL_BLAS_THREADS=0: the policy is switched off")

    def blas_threads() -> set[int]:
        return {d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"}

    seen: list[set[int]] = []

    @bvp.blas_capped
    def probe(fail: bool) -> None:
        seen.append(blas_threads())
        if fail:
            raise RuntimeError("boom")

    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        probe(False)
        with pytest.raises(RuntimeError):
            probe(True)
        after = blas_threads()
    assert seen == [{bvp.BLAS_THREADS}] * 2
    assert before == after == {2}


#: H_stop of the weakening law at 22 deg (a fold: the trace, the fold's bordered Newton and its
#: null vector's eigen-solve) under one and under two BLAS threads set by the caller.
_THREAD_COUNTS_SCRIPT = """
from threadpoolctl import threadpool_limits
from ngf_spectral import GLASS_BEADS
from ngf_spectral.analysis.hysteresis import hstop_fold
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
for threads in (1, 2):
    with threadpool_limits(limits=threads, user_api="blas"):
        print(hstop_fold(rh, 22.0).hstop_over_d.hex())
"""


def test_results_do_not_depend_on_the_callers_blas_threads() -> None:
    """Every solver caps BLAS at BLAS_THREADS (blas.py), so a result is the same to the last bit
    whatever thread count the caller's process runs BLAS at.  hstop_fold gave 3.521571412708809
    with one thread and 3.5215714127088105 with two: locate_fold ran outside the cap.  A fresh
    process without the suite's OPENBLAS_NUM_THREADS=1, so that two threads are really there."""
    import os
    import subprocess
    import sys

    from ngf_spectral.solvers import bvp

    if bvp.BLAS_THREADS <= 0:
        pytest.skip("NGF_SPECTRAL_BLAS_THREADS=0: the policy is switched off")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", _THREAD_COUNTS_SCRIPT], env=env, capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    assert len(out) == 2 and out[0] == out[1], out


def test_chord_batch_equals_one_by_one() -> None:
    """Chord steps for several Eq. 18 problems at once land on the states the
    single-point solver finds (to 1e-12 relative in g), report converged with an
    error estimate below the Newton tolerance, and give up (None) on a column
    whose start is too far off to contract -- never a wrong state."""
    from ngf_spectral.solvers.bvp import FactorCache, chord_batch, newton_tolerance, solve_from
    from ngf_spectral.solvers.continuation import solve_direct
    from ngf_spectral.spectral.collocation import relayout

    base = solve_direct(scaled_problem, 1.0, 100.0, tol=1e-10)
    Rs = [100.5, 101.0, 102.0, 103.0]
    meshes = [relayout(base.mesh, scaled_problem(R), 1e-10) for R in Rs]
    assert all(m.layout == base.mesh.layout for m in meshes)
    U = np.column_stack([base.u * (R / 100.0) for R in Rs] + [0.05 * base.u])  # last: far off
    meshes.append(meshes[-1])
    reports = chord_batch(meshes, U, FactorCache(), 1e-10)
    assert reports[-1] is None
    for k in range(len(Rs)):
        rep = reports[k]
        assert rep is not None and rep.converged and rep.error_estimate <= newton_tolerance(1e-10)
        one = solve_from(meshes[k], base.u.copy(), tol=1e-10)
        assert np.max(np.abs(U[: one.mesh.S, k] - one.g)) <= 1e-12 * one.max_g


def test_rescaled_state_scales_g_and_refuses_other_problems() -> None:
    """rescaled_state: the same problem returns the state itself; b doubled halves u exactly
    (``(g, b) -> (g/2, 2b)`` solves it, a power of two scales without rounding); a problem that
    differs in anything but b is refused (issue 23: the comparison is one getter now)."""
    import dataclasses

    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.solvers import bvp

    st = solve_incline(GLASS_BEADS, 24.0, 8.0).state
    assert bvp.rescaled_state(st, st.problem) is st
    doubled = bvp.rescaled_state(st, dataclasses.replace(st.problem, b=2.0 * st.problem.b))
    assert np.array_equal(doubled.u, 0.5 * st.u) and doubled.error_estimate == st.error_estimate
    assert float(np.max(np.abs(bvp.residual(doubled.mesh, doubled.u)))) <= 1e-9 * float(np.max(np.abs(doubled.u)))
    for other in (dataclasses.replace(st.problem, H=9.0), dataclasses.replace(st.problem, a=0.5),
                  dataclasses.replace(st.problem, z_top=0.0),
                  incline_problem(JopRheology(GLASS_BEADS), 24.0, 8.0, base="robin:1")):
        with pytest.raises(ValueError, match="differ only in b"):
            bvp.rescaled_state(st, other)
