"""Benchmark, issues 11 (target 4) and 23: the main job against the solve_bvp Froude curve.

Run as ``python benchmarks/bench_main_job.py`` (about two minutes).  Twice, in
child processes, with BLAS at its default thread count and at one thread; the
ratios are taken within one child (same run, same load).

* **Ours**: ``make_all`` of ``ngf-spectral reproduce`` (every figure, PNG and
  PDF, into a temporary directory), with the time spent computing the
  figures' data and the time spent drawing and saving them reported apart
  (``Reproduction.compute_seconds`` / ``draw_seconds``; drawing runs in forked
  worker processes when there are spare cores, ``plotting.reproduce.draw_workers``,
  so the job's wall time is less than their sum); the headline H_stop table
  (``hstop_gap``) is computed too, as the command does.  Also timed: the same
  job with drawing in line (``workers=0``).
* **Baseline**: scipy's ``solve_bvp`` Froude curve of target 1 (200 values of
  R in [1.001, 200], the s = sqrt(z) form, analytic Jacobians, amplitude
  predictor, tol 1e-8: ``_baselines.bvp_continuation``), timed once, cold.
* **Floor**: none is meaningful for a whole job; the compute column *is* the
  part the solvers own, drawing is matplotlib's.

Targets: whole job <= 6 x baseline (issue 23; issue 11 asked compute <= 1 x and
job <= 3 x before the three hysteresis figures existed), at both BLAS settings.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _baselines import bvp_continuation, machine_info, print_table, save_json, thread_modes  # noqa: E402

R_CURVE = np.linspace(1.001, 200.0, 200)
BVP_TOL = 1e-8


def family(r: float) -> tuple[float, float, float, float]:
    a = 0.25 * np.pi**2 * r * r
    return a, a * 2.0 / (5.0 * 0.136), 1.0, 0.0


def child() -> dict:
    import matplotlib

    matplotlib.use("Agg")
    from ngf_spectral.analysis.collapse import hstop_gap
    from ngf_spectral.plotting.reproduce import draw_workers, make_all

    with tempfile.TemporaryDirectory() as out:
        w0, c0, k0 = time.perf_counter(), time.process_time(), os.times()
        t_gap = time.perf_counter()
        hstop_gap()
        t_gap = time.perf_counter() - t_gap
        rep = make_all(out, progress=lambda line: None)
        job_wall, job_cpu, k1 = time.perf_counter() - w0, time.process_time() - c0, os.times()
        # the drawing (and computing-ahead) processes' CPU: the work the job did beside this process
        job_cpu_children = k1.children_user + k1.children_system - k0.children_user - k0.children_system
    with tempfile.TemporaryDirectory() as out:
        w0 = time.perf_counter()
        hstop_gap()
        make_all(out, progress=lambda line: None, workers=0)
        inline_wall = time.perf_counter() - w0
    compute = t_gap + sum(rep.compute_seconds.values())
    draw = sum(rep.draw_seconds.values())
    c0, w0 = time.process_time(), time.perf_counter()
    cur = bvp_continuation(family, 1.0, R_CURVE, tol=BVP_TOL, form="s")
    bvp_cpu, bvp_wall = time.process_time() - c0, time.perf_counter() - w0
    return dict(job_wall_s=job_wall, job_cpu_s=job_cpu, job_cpu_children_s=job_cpu_children,
                compute_s=compute, draw_s=draw,
                draw_workers=draw_workers(), inline_job_wall_s=inline_wall,
                per_figure_compute_s=dict(rep.compute_seconds), per_figure_draw_s=dict(rep.draw_seconds),
                files=len(rep.files), bvp_wall_s=bvp_wall, bvp_cpu_s=bvp_cpu, bvp_points=len(cur.points),
                bvp_failure=cur.failure, compute_ratio=compute / bvp_wall, job_ratio=job_wall / bvp_wall,
                machine=machine_info())


def main() -> int:
    if "--child" in sys.argv:
        print(json.dumps(child()))
        return 0
    t0 = time.perf_counter()
    recs = thread_modes(os.path.abspath(__file__), [])
    rows = [[r["blas_threads"], r["compute_s"], r["draw_s"], r["draw_workers"], r["job_wall_s"],
             r["job_cpu_s"] + r["job_cpu_children_s"], r["inline_job_wall_s"], r["bvp_wall_s"], r["compute_ratio"],
             r["job_ratio"], "MET" if r["job_ratio"] <= 6.0 else "NOT MET"] for r in recs]
    print_table("The main job (make_all, every figure) against the solve_bvp Fr curve, same run",
                ["BLAS", "compute [s]", "draw+save [s]", "draw workers", "job wall [s]", "job CPU, all [s]",
                 "in line [s]", "solve_bvp curve [s]", "compute/bvp", "job/bvp", "<= 6"],
                rows, ["s", ".2f", ".2f", "d", ".2f", ".2f", ".2f", ".2f", ".2f", ".2f", "s"])
    # the same runs without the three issue-13 (hysteresis) figures, which came after the target was set
    rows = []
    for r in recs:
        keep = [k for k in r["per_figure_compute_s"] if not k.startswith("hysteresis")]
        comp = sum(r["per_figure_compute_s"][k] for k in keep)
        draw = sum(r["per_figure_draw_s"][k] for k in keep)
        r["without_hysteresis"] = dict(compute_s=comp, draw_s=draw, compute_ratio=comp / r["bvp_wall_s"],
                                       job_ratio=(comp + draw) / r["bvp_wall_s"])
        rows.append([r["blas_threads"], comp, draw, comp + draw, r["bvp_wall_s"], comp / r["bvp_wall_s"],
                     "MET" if comp <= r["bvp_wall_s"] else "NOT MET", (comp + draw) / r["bvp_wall_s"],
                     "MET" if comp + draw <= 3 * r["bvp_wall_s"] else "NOT MET"])
    print_table("The same runs, without the three hysteresis figures (issue 13)",
                ["BLAS", "compute [s]", "draw+save [s]", "figures [s]", "solve_bvp curve [s]",
                 "compute/bvp", "<= 1", "figures/bvp", "<= 3"],
                rows, ["s", ".2f", ".2f", ".2f", ".2f", ".2f", "s", ".2f", "s"])
    for r in recs:
        slow = sorted(r["per_figure_compute_s"].items(), key=lambda kv: -kv[1])[:4]
        print(f"   BLAS {r['blas_threads']}: largest compute shares " +
              ", ".join(f"{k} {v:.2f} s" for k, v in slow))
    path = save_json("bench_main_job", dict(target_job_ratio=6.0, modes=recs,
                                            elapsed_s=time.perf_counter() - t0))
    print(f"\nwrote {os.path.relpath(path)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
