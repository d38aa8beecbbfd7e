"""The hysteresis loop by the method of lines: tilt a layer up from rest, then down (issue 13).

A layer of fixed thickness H is tilted at a constant rate ``r`` (degrees per
t0): from below its start angle, at rest with a tiny seed ``eps phi``, up
until it flows, then back down until it stops.  The dynamics is
:func:`ngf_spectral.solvers.dynamics.evolve` on one mesh, with the angle held
constant over steps of ``dtheta`` (a staircase ramp: segment ``k`` lasts
``dtheta/r`` at ``theta_k``; the staircase's own error is below ``dtheta``).
The seed is a floor, as noise in an experiment would be: whenever ``max g``
falls below ``eps`` it is reset to ``eps phi`` (``phi = cos(pi z/2H)``), so the
time to grow at onset is finite and the same for every rate.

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
from ngf_spectral.analysis.hysteresis import hstop_fold
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.dynamics import evolve
from ngf_spectral.solvers.fold import locate_fold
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


def angle_thresholds(rheology: VelocityWeakeningRheology, H_over_d: float, *, z_top: float = 0.5) -> Thresholds:
    """The static start and stop angles of a layer of thickness H (paper BCs; module notes)."""
    from scipy.optimize import brentq

    rh = rheology
    H = check.positive("H_over_d", H_over_d)
    m = rh.material
    S = (0.5 * math.pi * m.A / H) ** 2
    mu_start = (S * m.mu2 + m.delta_mu * m.mu_s) / (S + m.delta_mu)
    th_start = math.degrees(math.atan(mu_start))
    # coarse root of H_stop(theta) = H on [theta_M-ish, theta_start], then the theta-fold directly
    lo = rh.theta_stop_inf_deg + 1e-3
    f_lo = 1.0  # H_stop > H near the thick-layer limit

    def gap(t: float) -> float:
        p = hstop_fold(rh, t, z_top=z_top)
        return (p.hstop_over_d if math.isfinite(p.hstop_over_d) else 1e9) - H

    a, b = lo, th_start
    if not (f_lo > 0 > gap(b)):
        raise ValueError(f"H_over_d = {H!r}: no stop angle below the start angle {th_start:.6g} deg")
    t0 = brentq(gap, a, b, xtol=1e-3)
    pt = hstop_fold(rh, t0, z_top=z_top)
    assert pt.fold is not None
    family = lambda t: incline_problem(rh, t, H, z_top=z_top)  # noqa: E731
    mesh = Mesh(family(t0), pt.fold.mesh.breakpoints, [p.n for p in pt.fold.mesh.pieces], pt.fold.mesh.coordinate)
    fold = locate_fold(family, mesh, pt.fold.u, t0, pt.fold.v)
    # the start angle is a closed form (13 digits); the stop angle's bound is the fold's
    return Thresholds(H, th_start, fold.H, 1e-13 * th_start, fold.H_error, N=fold.N, converged=fold.converged,
                      message=fold.message, error_estimate=max(1e-13, fold.error_estimate))


@dataclass(frozen=True, repr=False, eq=False)
class RampLoop(Result):
    """One up-and-down ramp: angles and ``max g`` along it, and where it started and stopped flowing."""

    record_report = {"N": "theta_stop_dyn", "converged": "N", "message": "converged", "error_estimate": "message"}

    H_over_d: float
    rate: float
    theta_up: np.ndarray
    amp_up: np.ndarray
    theta_down: np.ndarray
    amp_down: np.ndarray
    theta_start_dyn: float
    theta_stop_dyn: float


def ramp_loop(rheology: VelocityWeakeningRheology, H_over_d: float, theta_lo: float, theta_hi: float, rate: float,
              *, dtheta: float = 0.005, seed: float = 1e-6, g_c: float = 1e-2, n: int = 20,
              z_top: float = 0.5) -> RampLoop:
    """Tilt from ``theta_lo`` up (at most to ``theta_hi``) until ``max g > g_c``, then down until ``max g < g_c``.

    ``rate`` in degrees per t0; ``dtheta`` the staircase step (the angles'
    resolution).  ``error_estimate`` is the staircase's relative resolution of the two
    dynamic angles, ``dtheta / theta_stop_dyn``.
    """
    rh = rheology
    H = check.positive("H_over_d", H_over_d)
    rate = check.positive("rate", rate)
    dt = dtheta / rate
    p = incline_problem(rh, theta_lo, H, z_top=z_top)
    mesh = Mesh(p, [0.0, 1.0], n, "sqrt")
    phi = np.cos(0.5 * math.pi * mesh.z / H)
    g = seed * phi
    th_up, a_up, th_dn, a_dn = [], [], [], []
    theta = theta_lo
    start = stop = math.nan
    while theta <= theta_hi:
        if float(np.max(np.abs(g))) < seed:
            g = seed * phi
        ev = evolve(incline_problem(rh, theta, H, z_top=z_top), g, dt, mesh=mesh)
        g = ev.g_final
        th_up.append(theta)
        a_up.append(float(np.max(g)))
        if a_up[-1] > g_c:
            start = theta
            break
        theta += dtheta
    if math.isfinite(start):
        while theta > theta_lo - 5.0:
            theta -= dtheta
            ev = evolve(incline_problem(rh, theta, H, z_top=z_top), g, dt, mesh=mesh)
            g = ev.g_final
            th_dn.append(theta)
            a_dn.append(float(np.max(g)))
            if a_dn[-1] < g_c:
                stop = theta
                break
    ok = math.isfinite(start) and math.isfinite(stop)
    msg = "started and stopped" if ok else ("never started below theta_hi" if not math.isfinite(start)
                                            else "never stopped")
    return RampLoop(H, rate, np.array(th_up), np.array(a_up), np.array(th_dn), np.array(a_dn), start, stop, N=mesh.N,
                    converged=ok, message=msg, error_estimate=relative_error(dtheta, min(start, stop)) if math.isfinite(start) and math.isfinite(stop)
                    else math.inf)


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
