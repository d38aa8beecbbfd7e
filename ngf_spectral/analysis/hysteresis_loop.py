"""The hysteresis loop by the method of lines: tilt a layer up from rest, then down (issue 13).

A layer of fixed thickness H is tilted at a constant rate ``r`` (degrees per
t0), ``theta(t) = theta_0 + r t``: from below its start angle, at rest with a
tiny seed ``eps phi``, up until it flows, then back down until it stops.  The
dynamics is the method of lines of :mod:`ngf_spectral.solvers.dynamics` (its
:class:`~ngf_spectral.solvers.dynamics.SemiDiscretisation`, on one mesh) with
the angle entering through the local term ``f(g, s; theta(t))``; each leg of
the ramp is one stiff integration (Radau, exact Jacobian), and where the layer
starts and stops is located as an event of that integration, not on a grid of
angles.  (Until issue 23 the angle was a staircase of ``evolve`` calls, one per
0.01 deg: 10x the cost, and the angles resolved only to the step.)

The seed is a floor, as noise in an experiment would be: the layer sits at
``eps phi`` (``phi = cos(pi z/2H)``) while rest is linearly stable, i.e. below
``theta_start(H)``.  ``phi`` is the exact critical mode of the paper's BCs at
every angle (the linearisation about rest is ``g'' + a(theta) g``, whatever the
local law's nonlinearity or ``z_top``), so the up leg integrates from ``eps
phi`` at ``theta_start`` and the time to grow at onset is finite and the same
for every rate.

The layer "flows" when ``max g`` rises above ``g_c`` and has "stopped" when it
falls below ``g_c`` (default ``1e-2 sqrt(G/d)``, between the seed and the
flowing states' 0.1-0.4).  The static thresholds they approach as ``r -> 0``:

* ``theta_start(H)``: rest loses stability, ``H_start(theta) = H``.  For the
  paper's BCs Eq. 11 inverts in closed form:
  ``mu = (S mu2 + Delta mu mu_s)/(S + Delta mu)``, ``S = (pi A/(2H))^2``.
* ``theta_stop(H)``: ``H_stop(theta) = H`` -- the same fold, now in theta at
  fixed H, a regular point of the extended system with theta as parameter
  (:func:`ngf_spectral.solvers.fold.locate_fold`).

Delays: the start is late by ``~ sqrt(r)`` (linear growth from the seed), the
stop by ``~ r^(2/3)`` (slow passage through the saddle-node's bottleneck); so
the dynamic angles bracket the static ones and converge to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.hysteresis import HysteresisPoint, hstop_fold
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.blas import blas_capped
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.local_term import LocalTerm, QuadraticLocalTerm
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.dynamics import SemiDiscretisation, semi_discretise
from ngf_spectral.solvers.fold import FoldPoint, locate_fold
from ngf_spectral.spectral import chebyshev as cheb
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["Thresholds", "RampLoop", "LoopConvergence", "angle_thresholds", "ramp_loop", "loop_convergence"]


@dataclass(frozen=True, repr=False, eq=False)
class Thresholds(Result):
    """``theta_start(H)`` and ``theta_stop(H)`` in degrees with absolute error bounds (degrees).

    ``error_estimate`` is the larger relative error of the two angles.
    """

    record_report = {"N": "stop_error", "converged": "N", "message": "converged", "error_estimate": "message"}

    H_over_d: float
    theta_start_deg: float
    theta_stop_deg: float
    start_error: float
    stop_error: float


def _start_angle(rheology: VelocityWeakeningRheology, H: float) -> float:
    """``theta_start(H)`` in degrees: Eq. 11 inverted in closed form (module notes)."""
    m = rheology.material
    S = (0.5 * math.pi * m.A / H) ** 2
    return math.degrees(math.atan((S * m.mu2 + m.delta_mu * m.mu_s) / (S + m.delta_mu)))


def _theta_fold(rheology: VelocityWeakeningRheology, H: float, z_top: float, theta0: float,
                pt: HysteresisPoint) -> FoldPoint:
    """The theta-fold at fixed H, by Newton from the H-fold ``pt`` found at ``theta0``."""
    assert pt.fold is not None
    family = lambda t: incline_problem(rheology, t, H, z_top=z_top)  # noqa: E731
    fm = pt.fold.mesh
    mesh = Mesh(family(theta0), fm.breakpoints, [p.n for p in fm.pieces], fm.coordinate)
    return locate_fold(family, mesh, pt.fold.u, theta0, pt.fold.v)


@blas_capped
def angle_thresholds(rheology: VelocityWeakeningRheology, H_over_d: float, *, z_top: float = 0.5) -> Thresholds:
    """The static start and stop angles of a layer of thickness H (paper BCs; module notes).

    ``theta_stop`` is the theta-fold at fixed H, found by Newton on the extended
    system from the H-fold at ``theta_start(H)`` (where a flowing branch exists
    and turns below H).  Newton converges from there in the cases measured (H-folds
    16 % away); if it does not, or lands outside ``(theta_stop(inf), theta_start)``,
    the start is refined by Brent's root of ``H_stop(theta) = H`` to 1e-3 deg first.
    """
    from scipy.optimize import brentq

    rh = rheology
    H = check.positive("H_over_d", H_over_d)
    th_start = _start_angle(rh, H)
    lo = rh.theta_stop_inf_deg + 1e-3
    fold: FoldPoint | None = None
    first = hstop_fold(rh, th_start, z_top=z_top)
    if first.fold is not None and first.hstop_over_d < H:
        try:
            fold = _theta_fold(rh, H, z_top, th_start, first)
        except ConvergenceError:
            fold = None
        if fold is not None and not (lo < fold.H < th_start):
            fold = None
    if fold is None:
        # the fallback: a coarse root of H_stop(theta) = H on [theta_M-ish, theta_start], then the theta-fold
        def gap(t: float) -> float:
            p = hstop_fold(rh, t, z_top=z_top)
            return (p.hstop_over_d if math.isfinite(p.hstop_over_d) else 1e9) - H

        if not gap(th_start) < 0:
            raise ValueError(f"H_over_d = {H!r}: no stop angle below the start angle {th_start:.6g} deg")
        t0 = brentq(gap, lo, th_start, xtol=1e-3)
        fold = _theta_fold(rh, H, z_top, t0, hstop_fold(rh, t0, z_top=z_top))
    # the start angle is a closed form (13 digits); the stop angle's bound is the fold's
    return Thresholds(H, th_start, fold.H, 1e-13 * th_start, fold.H_error, N=fold.N, converged=fold.converged,
                      message=fold.message, error_estimate=max(1e-13, fold.error_estimate))


@dataclass(frozen=True, repr=False, eq=False)
class RampLoop(Result):
    """One up-and-down ramp: angles and ``max g`` along it, and where it started and stopped flowing.

    ``error_estimate`` is the relative error of the two dynamic angles (the larger): their
    change when the integration is repeated at 30 times the tolerance, and the spatial
    truncation of the states at the two crossings.
    """

    record_report = {"N": "theta_stop_dyn", "converged": "N", "message": "converged", "error_estimate": "message"}

    H_over_d: float
    rate: float
    theta_up: np.ndarray
    amp_up: np.ndarray
    theta_down: np.ndarray
    amp_down: np.ndarray
    theta_start_dyn: float
    theta_stop_dyn: float


@dataclass(frozen=True)
class _Leg:
    """One leg of a ramp: sampled angles and amplitudes, and the crossing (nan if none)."""

    theta: np.ndarray
    amp: np.ndarray
    crossing: float
    state: np.ndarray  # collocation values at the crossing (or at the end)


class _RampODE:
    """``d gt/dt = L0 gt + kappa f(gt, s; theta(t))``: the semi-discretisation with the angle ramped.

    The linear part ``L0`` (diffusion, BCs and continuity eliminated) does not depend on
    theta; the local term does (:meth:`SemiDiscretisation.rhs` with the angle's term).
    """

    def __init__(self, rheology: VelocityWeakeningRheology, H: float, z_top: float, sd: SemiDiscretisation) -> None:
        self.rh, self.H, self.z_top, self.sd = rheology, H, z_top, sd
        p = sd.problem
        self.kappa = p.kappa
        self.L0 = sd.L - p.kappa * p.a * np.eye(sd.size)  # L holds kappa a I (module dynamics)
        self.s = np.sqrt(sd.mesh.z_t + z_top)

    def term(self, theta: float) -> LocalTerm:
        t = self.rh.local_term(theta)
        if t is not None:
            return t
        p = incline_problem(self.rh, theta, self.H, z_top=self.z_top)  # delta_mu = 0: Jop's quadratic
        return QuadraticLocalTerm(p.a, p.b)

    def leg(self, theta0: float, direction: float, rate: float, theta_end: float, y0: np.ndarray, g_c: float,
            dtheta: float, rtol: float) -> _Leg:
        """Integrate from ``theta0`` towards ``theta_end`` until ``max g`` crosses ``g_c`` (up: rising)."""
        from scipy.integrate import solve_ivp

        def theta(t: float) -> float:
            return theta0 + direction * rate * t

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            return self.L0 @ y + self.kappa * self.term(theta(t)).value(y, self.s)

        def jac(t: float, y: np.ndarray) -> np.ndarray:
            J = self.L0.copy()
            J[np.diag_indices_from(J)] += self.kappa * self.term(theta(t)).dg(y, self.s)
            return J

        def amplitude(y: np.ndarray) -> np.ndarray:
            return np.max(np.abs(self.sd.nodal(y)), axis=0)

        def crossing(t: float, y: np.ndarray) -> float:
            return math.log(float(amplitude(y)) + 1e-300) - math.log(g_c)

        crossing.terminal = True  # type: ignore[attr-defined]
        crossing.direction = 1.0 if direction > 0 else -1.0  # type: ignore[attr-defined]
        T = abs(theta_end - theta0) / rate
        t_eval = np.arange(0.0, T, dtheta / rate)
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(rhs, (0.0, T), y0, method="Radau", jac=jac, rtol=rtol,
                            atol=1e-3 * rtol * float(amplitude(y0)), events=crossing, t_eval=t_eval)
        if sol.status < 0:
            raise ConvergenceError(f"the ramp's integration failed at theta = {theta(float(sol.t[-1])):.6g} deg: "
                                   f"{sol.message}", suggestion="a slower rate or a larger n")
        ts, ys = sol.t, sol.y
        hit = sol.t_events[0].size > 0
        if hit:
            ts = np.append(ts, sol.t_events[0][0])
            ys = np.hstack([ys, sol.y_events[0][0][:, None]])
        th = theta0 + direction * rate * ts
        return _Leg(th, amplitude(ys), float(th[-1]) if hit else math.nan, ys[:, -1].copy())


@blas_capped
def ramp_loop(rheology: VelocityWeakeningRheology, H_over_d: float, theta_lo: float, theta_hi: float, rate: float,
              *, dtheta: float = 0.005, seed: float = 1e-6, g_c: float = 1e-2, n: int = 20,
              z_top: float = 0.5, rtol: float = 1e-8) -> RampLoop:
    """Tilt from ``theta_lo`` up (at most to ``theta_hi``) until ``max g > g_c``, then down until ``max g < g_c``.

    ``rate`` in degrees per t0; the ramp is continuous and the crossings are events of the
    integration (module notes).  ``dtheta`` is the spacing of the recorded angles (the
    curve drawn), not a resolution of the crossings; ``rtol`` the integrator's relative
    tolerance.  Below ``theta_start(H)`` the layer sits at the seed floor ``seed phi``.
    """
    rh = rheology
    H = check.positive("H_over_d", H_over_d)
    rate = check.positive("rate", rate)
    dtheta = check.positive("dtheta", dtheta)
    rtol = check.in_range("rtol", rtol, 1e-12, 1e-4)
    p = incline_problem(rh, theta_lo, H, z_top=z_top)
    mesh = Mesh(p, [0.0, 1.0], n, "sqrt")
    ode = _RampODE(rh, H, z_top, semi_discretise(p, mesh))
    y_seed = seed * np.cos(0.5 * math.pi * mesh.z_t / H)
    theta0 = max(theta_lo, _start_angle(rh, H))  # rest is stable, and at the floor, below theta_start
    floor = np.arange(theta_lo, theta0, dtheta)

    def run(tol: float) -> tuple[_Leg, _Leg | None]:
        up = ode.leg(theta0, 1.0, rate, theta_hi, y_seed, g_c, dtheta, tol) if theta0 < theta_hi else \
            _Leg(np.zeros(0), np.zeros(0), math.nan, y_seed)
        if not math.isfinite(up.crossing):
            return up, None
        return up, ode.leg(up.crossing, -1.0, rate, theta_lo - 5.0, up.state, g_c, dtheta, tol)

    up, down = run(rtol)
    start = up.crossing
    stop = down.crossing if down is not None else math.nan
    ok = math.isfinite(start) and math.isfinite(stop)
    err = math.inf
    if ok:
        assert down is not None
        up2, down2 = run(30.0 * rtol)
        change = max(abs(up2.crossing - start) / start,
                     abs(down2.crossing - stop) / stop if down2 is not None else math.inf)
        spatial = max(cheb.piecewise_resolution(mesh.coefficients(g), rtol, max(float(np.max(np.abs(g))), 1e-300))[1]
                      for g in (ode.sd.nodal(up.state), ode.sd.nodal(down.state)))
        err = max(change, spatial, 1e-15)
    msg = "started and stopped" if ok else ("never started below theta_hi" if not math.isfinite(start)
                                            else "never stopped")
    theta_up = np.concatenate([floor, up.theta])
    amp_up = np.concatenate([np.full(floor.size, seed), up.amp])
    th_dn = down.theta if down is not None else np.zeros(0)
    amp_dn = down.amp if down is not None else np.zeros(0)
    return RampLoop(H, rate, theta_up, amp_up, th_dn, amp_dn, start, stop, N=mesh.N, converged=ok, message=msg,
                    error_estimate=err)


@dataclass(frozen=True, repr=False, eq=False)
class LoopConvergence(Result):
    """Ramps at decreasing rates against the static thresholds."""

    record_report = {"N": "loops", "converged": "N", "message": "converged", "error_estimate": "message"}

    thresholds: Thresholds
    loops: list[RampLoop]

    @property
    def start_delay(self) -> np.ndarray:
        return np.array([lp.theta_start_dyn - self.thresholds.theta_start_deg for lp in self.loops])

    @property
    def stop_delay(self) -> np.ndarray:
        return np.array([self.thresholds.theta_stop_deg - lp.theta_stop_dyn for lp in self.loops])


@blas_capped
def loop_convergence(rheology: VelocityWeakeningRheology, H_over_d: float = 3.0,
                     rates: tuple[float, ...] = (4e-3, 1e-3, 2.5e-4), *, dtheta: float = 0.002,
                     margin: float = 0.4, z_top: float = 0.5) -> LoopConvergence:
    """:func:`ramp_loop` at each rate, from ``theta_stop(H) - margin``, against :func:`angle_thresholds`."""
    thr = angle_thresholds(rheology, H_over_d, z_top=z_top)
    loops = [ramp_loop(rheology, H_over_d, thr.theta_stop_deg - margin, thr.theta_start_deg + 3.0, r,
                       dtheta=dtheta, z_top=z_top) for r in rates]
    ok = thr.converged and all(lp.converged for lp in loops)
    return LoopConvergence(thr, loops, N=max(lp.N for lp in loops), converged=ok,
                           message="all ramps started and stopped" if ok else "some ramp did not start or stop",
                           error_estimate=max([thr.error_estimate] + [lp.error_estimate for lp in loops]))
