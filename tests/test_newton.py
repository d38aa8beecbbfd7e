"""Tests of ngf_spectral.solvers.newton, the package's one damped Newton, each
against an independent reference.

References:

* a coupled system with a closed-form root: ``x^2 - y = 1``, ``x - y^2 = -1``
  has the root ``x = y = phi = (1 + sqrt 5)/2`` (eliminating ``y`` leaves
  ``x (x + 1)(x^2 - x - 1) = 0``);
* the Bratu problem ``u'' + e^u = 0``, ``u(0) = u(1) = 0``, on Chebyshev
  collocation: ``u = -2 ln(cosh((x - 1/2) t/2)/cosh(t/4))`` with
  ``t = sqrt 2 cosh(t/4)`` (lower root, brentq to machine precision);
* ``arctan x = 0`` from ``x0 = 10``: undamped Newton diverges from any
  ``|x0| > 1.3917`` (checked here too), so convergence is the damping's doing;
* singular and non-finite Jacobians, residuals that leave the finite numbers;
* the tall-layer surface inner problem: the digits of c_{3/2} published in
  ``flow_rule.GAMMA3_2`` and an independent solve by scipy's ``solve_bvp``.

Tolerances are stated at each assertion; measured values are in comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq

from ngf_spectral.analysis.asymptotics import surface_layer
from ngf_spectral.analysis.asymptotics.tall_layer import outer_coefficients
from ngf_spectral.analysis.flow_rule import GAMMA3_2
from ngf_spectral.solvers.newton import (
    NEWTON_TOL_FLOOR,
    Factorize,
    NewtonReport,
    Solve,
    damped_newton,
    dense_lu,
    lu_factor,
)
from ngf_spectral.spectral import chebyshev as cheb

PHI = (1.0 + math.sqrt(5.0)) / 2.0


def golden_residual(x: np.ndarray) -> np.ndarray:
    return np.array([x[0] ** 2 - x[1] - 1.0, x[0] - x[1] ** 2 + 1.0])


def golden_jacobian(x: np.ndarray) -> np.ndarray:
    return np.array([[2.0 * x[0], -1.0], [1.0, -2.0 * x[1]]])


def assert_quadratic(steps: list[float] | tuple[float, ...], constant: float, floor: float = 1e-13) -> None:
    """``s_{k+1} <= constant s_k^2`` whenever ``s_k < 0.1`` and ``s_{k+1}`` is above round-off."""
    pairs = [(a, b) for a, b in zip(steps, steps[1:], strict=False) if a < 0.1 and b > floor]
    assert pairs, steps
    for a, b in pairs:
        assert b <= constant * a * a, steps


# -- a closed-form root --------------------------------------------------------------
def test_closed_form_root() -> None:
    """From (2, 1): the golden root to 2 ulps, full quadratic steps, an honest error estimate."""
    x, rep = damped_newton(golden_residual, dense_lu(golden_jacobian), np.array([2.0, 1.0]), tol=1e-14)
    assert isinstance(rep, NewtonReport)
    assert rep.converged and rep.iterations == len(rep.step_history) == len(rep.damping_history)
    err = float(np.max(np.abs(x - PHI))) / PHI
    assert err <= 2 * np.finfo(float).eps
    assert all(lam == 1.0 for lam in rep.damping_history)  # a good start needs no damping
    assert_quadratic(rep.step_history, constant=2.0)      # measured s_{k+1}/s_k^2 <= 0.75
    assert rep.step_history[-1] <= 1e-14
    # the estimate bounds the error after the last step (measured: error 0, estimate one ulp)
    assert err <= max(rep.error_estimate, 2 * np.finfo(float).eps)
    assert rep.error_estimate <= 1e-14


def test_tolerance_below_round_off_is_floored() -> None:
    """tol = 0 is met at 200 ulps (the floor), not chased for ever."""
    x, rep = damped_newton(golden_residual, dense_lu(golden_jacobian), np.array([2.0, 1.0]), tol=0.0)
    assert rep.converged and rep.step_history[-1] <= NEWTON_TOL_FLOOR
    assert np.max(np.abs(x - PHI)) <= 4 * np.finfo(float).eps


def test_chord_steps_same_root_fewer_factorisations() -> None:
    """chord_switch: the same root (2 ulps) with fewer factorisations than plain Newton."""
    calls = {"plain": 0, "chord": 0}

    def counting(key: str) -> Factorize:
        inner = dense_lu(golden_jacobian)

        def factorize(x: np.ndarray) -> Solve | None:
            calls[key] += 1
            return inner(x)

        return factorize

    x0 = np.array([2.0, 1.0])
    xp, rp = damped_newton(golden_residual, counting("plain"), x0, tol=1e-15)
    xc, rc = damped_newton(golden_residual, counting("chord"), x0, tol=1e-15, chord_switch=1e-2)
    assert rp.converged and rc.converged
    assert np.max(np.abs(xc - PHI)) <= 2 * np.finfo(float).eps * PHI
    assert calls["chord"] < calls["plain"]  # measured 4 against 6
    # the chord steps contract linearly, by about the error where the factors were made
    # (measured 4e-5 and 8e-5 below 1e-2)
    late = [(a, b) for a, b in zip(rc.step_history, rc.step_history[1:], strict=False) if a < 1e-2 and b > 0]
    assert late and all(b / a < 1e-3 for a, b in late), rc.step_history


# -- a differential equation with a closed-form solution -------------------------------
def bratu_exact(x: np.ndarray) -> np.ndarray:
    t = brentq(lambda t: t - math.sqrt(2.0) * math.cosh(t / 4.0), 0.1, 3.0, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return -2.0 * np.log(np.cosh((x - 0.5) * t / 2.0) / math.cosh(t / 4.0))


def test_bratu_against_closed_form() -> None:
    """Chebyshev collocation of u'' + e^u = 0 (degree 32): the closed form to 1e-13,
    quadratic steps (measured s_{k+1}/s_k^2 ~ 0.008)."""
    n = 32
    x = cheb.cheb_points(n, 0.0, 1.0)
    D2 = cheb.diff_matrices(n, 0.0, 1.0, 2)[1]
    ends = [0, n]

    def residual(u: np.ndarray) -> np.ndarray:
        F = D2 @ u + np.exp(u)
        F[ends] = u[ends]
        return F

    def jacobian(u: np.ndarray) -> np.ndarray:
        J = D2 + np.diag(np.exp(u))
        J[ends, :] = 0.0
        J[ends, ends] = 1.0
        return J

    u, rep = damped_newton(residual, dense_lu(jacobian), 0.5 * x * (1.0 - x), tol=1e-14)
    assert rep.converged
    exact = bratu_exact(x)
    assert np.max(np.abs(u - exact)) <= 1e-13 * np.max(np.abs(exact))  # measured 3e-15
    assert_quadratic(rep.step_history, constant=1.0)


# -- damping -------------------------------------------------------------------------
def test_damping_engages_from_far_start() -> None:
    """arctan x = 0 from x0 = 10: plain Newton diverges, the damped one converges with lambda < 1."""
    x = 10.0
    for _ in range(5):  # undamped: |x| grows without bound (10 -> -138 -> 2.9e4 -> ...)
        x = x - (1.0 + x * x) * math.atan(x)
    assert abs(x) > 1e10

    out, rep = damped_newton(lambda v: np.arctan(v), dense_lu(lambda v: np.diag(1.0 / (1.0 + v * v))),
                             np.array([10.0]), tol=1e-14, scale=lambda v: 1.0)
    assert rep.converged and abs(float(out[0])) <= 1e-14
    assert min(rep.damping_history) < 1.0      # the monotonicity test cut the first steps
    assert rep.damping_history[-1] == 1.0     # and the last are full
    assert_quadratic(rep.step_history, constant=1.0, floor=1e-15)  # arctan: cubic in fact


def test_residual_outside_domain_backs_off() -> None:
    """sqrt(x) - 1/2 = 0 from x0 = 4: the full step lands at x < 0 (NaN residual); damping backs off."""
    with np.errstate(invalid="ignore"):
        out, rep = damped_newton(lambda v: np.sqrt(v) - 0.5, dense_lu(lambda v: np.diag(0.5 / np.sqrt(v))),
                                 np.array([4.0]), tol=1e-14)
    assert rep.converged and abs(float(out[0]) - 0.25) <= 1e-15
    assert rep.damping_history[0] < 1.0


# -- failures are reports, not crashes -----------------------------------------------
def test_singular_jacobian_is_not_converged() -> None:
    """x^2 + 1 = 0 from x = 0: J = 0 at the start -> converged False, one iteration, no step."""
    out, rep = damped_newton(lambda v: v * v + 1.0, dense_lu(lambda v: np.diag(2.0 * v)), np.array([0.0]))
    assert not rep.converged and rep.iterations == 1 and rep.step_history == ()
    assert rep.error_estimate == math.inf and float(out[0]) == 0.0


def test_singular_jacobian_midway() -> None:
    """A Jacobian singular at the first iterate (rank-one, exactly): converged False after one step."""
    def jac(v: np.ndarray) -> np.ndarray:
        return np.ones((2, 2)) if v[0] != 3.0 else np.eye(2)

    # from x0 = (3, 3): J = I, step to (0, 0) where J is the singular all-ones matrix
    out, rep = damped_newton(lambda v: v.copy(), dense_lu(jac), np.array([3.0, 3.0]))
    assert rep.converged is False and rep.iterations == 2 and len(rep.step_history) == 1
    assert lu_factor(np.ones((2, 2))) is None


def test_non_finite_jacobian_and_residual() -> None:
    """NaN in the Jacobian or inf in the residual: converged False, no exception."""
    _, rep = damped_newton(lambda v: v - 1.0, dense_lu(lambda v: np.full((1, 1), math.nan)), np.array([0.0]))
    assert not rep.converged and rep.error_estimate == math.inf
    _, rep = damped_newton(lambda v: np.full_like(v, math.inf), dense_lu(lambda v: np.eye(v.size)),
                           np.array([0.0, 1.0]))
    assert not rep.converged and rep.iterations == 1


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
@pytest.mark.parametrize("per_component", [False, True])
def test_one_non_finite_residual_entry_ends_the_solve(bad: float, per_component: bool) -> None:
    """One entry of the residual not finite (the others finite, a coupled 3x3 Jacobian): not
    converged, at the first iteration, x unchanged -- the LU solve carries NaN/inf into the
    correction, and that test alone decides (damped_newton no longer tests F separately)."""
    J = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])

    def residual(v: np.ndarray) -> np.ndarray:
        F = J @ v - 1.0
        F[1] = bad
        return F

    scale = (lambda v: np.array([1.0, 2.0, math.inf])) if per_component else (lambda v: max(float(np.abs(v).max()), 1.0))
    x0 = np.array([0.5, -0.25, 2.0])
    out, rep = damped_newton(residual, dense_lu(lambda v: J.copy()), x0, scale=scale)
    assert not rep.converged and rep.iterations == 1 and rep.step_history == ()
    assert rep.error_estimate == math.inf and np.array_equal(out, x0)


def test_max_iter_is_reported() -> None:
    """max_iter = 2 from a far start: not converged, two steps recorded, estimate = the last step."""
    _, rep = damped_newton(golden_residual, dense_lu(golden_jacobian), np.array([40.0, -30.0]), max_iter=2)
    assert not rep.converged and rep.iterations == 2 and len(rep.step_history) == 2
    assert rep.error_estimate == rep.step_history[-1]


def test_give_up_on_collapse() -> None:
    """F(x) = x from x0 = 1 jumps to 0 in one step: a correction 1/eps times the new iterate.
    With give_up_above the solve stops there (a collapse, as to g = 0); without, it converges to 0."""
    _, rep = damped_newton(lambda v: v.copy(), dense_lu(lambda v: np.eye(v.size)), np.array([1.0]),
                           give_up_above=10.0)
    assert not rep.converged and rep.iterations == 1
    out, rep = damped_newton(lambda v: v.copy(), dense_lu(lambda v: np.eye(v.size)), np.array([1.0]))
    assert rep.converged and float(out[0]) == 0.0


def test_scale_per_component() -> None:
    """One scale per component; inf leaves a component out of the stop rule (as the fold's null vector)."""
    # x0 solves its equation from the start; x1 = 1e6 z, and its correction is measured against 1e6
    def residual(v: np.ndarray) -> np.ndarray:
        return np.array([v[0] ** 2 - 4.0, v[1] - 1e6 * v[0]])

    def jacobian(v: np.ndarray) -> np.ndarray:
        return np.array([[2.0 * v[0], 0.0], [-1e6, 1.0]])

    x0 = np.array([3.0, 0.0])
    out, rep = damped_newton(residual, dense_lu(jacobian), x0, tol=1e-13,
                             scale=lambda v: np.array([abs(v[0]), math.inf]))
    assert rep.converged and abs(out[0] - 2.0) <= 1e-15 and abs(out[1] - 2e6) <= 1e-6
    # the first correction is |dx0|/|x0| = (9 - 4)/(6 * 3), not dominated by x1's 3e6
    assert rep.step_history[0] == pytest.approx(5.0 / 18.0, rel=1e-15)


# -- the tall-layer inner problems, through the one Newton -----------------------------
def test_surface_layer_keeps_published_digits() -> None:
    """c_{3/2}/beta = 5 (2/pi)^(3/2) D/pi equals flow_rule.GAMMA3_2 to the last digit stated (16)."""
    surf = surface_layer()
    assert 5.0 * (2.0 / math.pi) ** 1.5 * surf.D / math.pi == pytest.approx(GAMMA3_2, rel=2e-16)
    assert surf.error_estimate < 1e-12  # measured 8.0e-14


def test_surface_layer_against_solve_bvp() -> None:
    """h(0) and D against scipy's solve_bvp (4th-order collocation, tol 1e-10) on the same
    equations in s = sqrt(zeta) with the same far condition: agree to 1e-9 (measured 4e-14 and,
    with the trapezoidal D on 2e5 intervals, 6e-12)."""
    L = 42.0
    a = outer_coefficients(40)
    terms = [a[m] * L ** (0.5 - 2 * m) for m in range(len(a))]
    m_opt = int(np.argmin(np.abs(terms)))
    hL = float(sum(terms[:m_opt]))
    S = math.sqrt(L)
    s = np.linspace(0.0, S, 400)

    def rhs(s: np.ndarray, y: np.ndarray) -> np.ndarray:
        h, w = y
        return np.vstack([2 * s * w, 2 * h * h - 2 * s * h])

    def bc(ya: np.ndarray, yb: np.ndarray) -> np.ndarray:
        return np.array([ya[1], yb[0] - hL])

    h_guess = np.sqrt(s * s + 0.45)
    w_guess = 0.5 / h_guess  # dh/dzeta of the guess
    sol = solve_bvp(rhs, bc, s, np.vstack([h_guess, w_guess]), tol=1e-10, max_nodes=200000)
    assert sol.status == 0
    surf = surface_layer()
    assert float(sol.sol(0.0)[0]) == pytest.approx(surf.h0, rel=1e-9)
    # D = int_0^S 2 s^3 (h - s) + 1/2 ds + the outer series beyond S (as in tall_layer)
    fine = np.linspace(0.0, S, 200001)
    g = 2 * fine**3 * (sol.sol(fine)[0] - fine) + 0.5
    inner = float(np.sum((g[1:] + g[:-1]) / 2 * np.diff(fine)))
    tail = sum(a[m] * L ** (2.5 - 2 * m) / (2 * m - 2.5) for m in range(2, m_opt))
    assert inner + tail == pytest.approx(surf.D, rel=1e-9)
