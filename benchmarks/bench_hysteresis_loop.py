"""Benchmark, issue 23: the hysteresis loop of the main job against the staircase it replaced.

Run as ``python benchmarks/bench_hysteresis_loop.py`` (about a minute).  Twice, in
child processes, with BLAS at its default thread count and at one thread; every
ratio is taken within one child.

* **Ours**: ``ramp_loop`` (one Radau integration per leg of the ramp, the crossings
  of ``g_c`` as events; its error estimate needs a second integration at 30x the
  tolerance, included) for the velocity-weakening law (delta_mu = 0.02), H = 3 d,
  at the main job's rates 4e-3, 2e-3, 1e-3 deg/t0; and ``angle_thresholds`` (one
  H-fold and the theta-fold Newton), timed apart.
* **Baseline**: the method before issue 23, the same method of lines as a
  staircase -- the angle held for ``dtheta/r`` at each step of 0.01 deg, one
  ``evolve`` call per step (the implementation the main job ran, restated here:
  the up leg from the start angle, as the floor made it, and the down leg from
  the staircase's own flowing state).
* **Agreement**: the dynamic angles of the two within the staircase's resolution
  (0.01 deg up, 0.02 deg down: the down leg starts 0.01 deg apart).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _baselines import machine_info, print_table, save_json, thread_modes  # noqa: E402

RATES = (4e-3, 2e-3, 1e-3)
H = 3.0
DTHETA = 0.01


def staircase(rh, theta_start: float, rate: float) -> tuple[float, float, int]:
    """(start, stop, evolve calls) of the staircase ramp from rest at theta_start."""
    from ngf_spectral.analysis.incline import incline_problem
    from ngf_spectral.solvers.dynamics import evolve
    from ngf_spectral.spectral.collocation import Mesh

    mesh = Mesh(incline_problem(rh, theta_start, H), [0.0, 1.0], 20, "sqrt")
    g = 1e-6 * np.cos(0.5 * math.pi * mesh.z / H)
    theta, calls = theta_start, 0
    while float(np.max(g)) <= 1e-2:
        theta += DTHETA
        g = evolve(incline_problem(rh, theta, H), g, DTHETA / rate, mesh=mesh).g_final
        calls += 1
    start = theta
    while float(np.max(g)) >= 1e-2:
        theta -= DTHETA
        g = evolve(incline_problem(rh, theta, H), g, DTHETA / rate, mesh=mesh).g_final
        calls += 1
    return start, theta, calls


def child() -> dict:
    from ngf_spectral.analysis.hysteresis_loop import angle_thresholds, ramp_loop
    from ngf_spectral.blas import blas_capped
    from ngf_spectral.model.rheology import GLASS_BEADS
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    rh = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
    w0 = time.perf_counter()
    thr = angle_thresholds(rh, H)
    t_thr = time.perf_counter() - w0
    rows = []
    for r in RATES:
        w0 = time.perf_counter()
        lp = ramp_loop(rh, H, thr.theta_stop_deg - 0.4, thr.theta_start_deg + 3.0, r, dtheta=DTHETA)
        t_ours = time.perf_counter() - w0
        w0 = time.perf_counter()
        start, stop, calls = blas_capped(staircase)(rh, thr.theta_start_deg, r)
        t_base = time.perf_counter() - w0
        rows.append(dict(rate=r, ours_s=t_ours, staircase_s=t_base, ratio=t_base / t_ours, evolve_calls=calls,
                         start=lp.theta_start_dyn, stop=lp.theta_stop_dyn, start_staircase=start,
                         stop_staircase=stop, estimate=lp.error_estimate))
    return dict(thresholds_s=t_thr, theta_start=thr.theta_start_deg, theta_stop=thr.theta_stop_deg, rows=rows,
                machine=machine_info())


def main() -> int:
    if "--child" in sys.argv:
        print(json.dumps(child()))
        return 0
    t0 = time.perf_counter()
    recs = thread_modes(os.path.abspath(__file__), [])
    table = []
    for rec in recs:
        for r in rec["rows"]:
            agree = abs(r["start"] - r["start_staircase"]) <= DTHETA and abs(r["stop"] - r["stop_staircase"]) <= 2 * DTHETA
            table.append([rec["blas_threads"], r["rate"], r["ours_s"], r["staircase_s"], r["evolve_calls"], r["ratio"],
                          r["start"], r["start_staircase"], r["stop"], r["stop_staircase"],
                          "yes" if agree else "NO", r["estimate"]])
    print_table(f"Hysteresis loop, H = {H:g} d, delta_mu = 0.02: continuous ramp (ours) against the staircase "
                f"of evolve calls (dtheta = {DTHETA:g} deg), same run",
                ["BLAS", "rate", "ours [s]", "staircase [s]", "evolve calls", "ratio", "start", "start (stair)",
                 "stop", "stop (stair)", "agree", "estimate"],
                table, ["s", ".0e", ".2f", ".2f", "d", ".1f", ".5f", ".5f", ".5f", ".5f", "s", ".1e"])
    for rec in recs:
        print(f"   BLAS {rec['blas_threads']}: angle_thresholds {rec['thresholds_s']:.2f} s "
              f"(theta_start {rec['theta_start']:.10f}, theta_stop {rec['theta_stop']:.10f} deg)")
    path = save_json("bench_hysteresis_loop", dict(modes=recs, elapsed_s=time.perf_counter() - t0))
    print(f"\nwrote {os.path.relpath(path)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
