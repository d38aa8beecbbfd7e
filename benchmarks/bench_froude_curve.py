"""Benchmark, issue 11 target 1: the Froude curve against scipy's solve_bvp.

Run as ``python benchmarks/bench_froude_curve.py`` (about a minute).  The
measurement runs twice, in child processes, with BLAS at its default thread
count and at one thread; every ratio is taken within one child (same run,
same load).

* **Problem**: Fr(R) of Eq. 18 (beta = 0.136) at the issue's 200 values
  R = linspace(1.001, 200, 200).
* **Ours**: ``froude_curve(R, tol=1e-10)``: the first call of the process
  (what a user meets: every cache cold, the package's import timed apart) and
  the minimum wall time over repeated calls after it (warm); first/warm in wall
  and in CPU time, and the page faults (fresh memory touched) of the first and
  of a warm call: what the first call builds and keeps costs ~1-4 us per 4 KB
  page on this machine (issue 23).
* **Baseline**: ``scipy.integrate.solve_bvp`` with continuation in the smooth
  ``s = sqrt z`` form, analytic Jacobians and the amplitude predictor
  (``_baselines.bvp_continuation``), at tol 1e-8: the tightest tolerance at
  which it completes this sweep (at 1e-9 its mesh refinement runs away,
  README).  Timed once, cold (it takes seconds).
* **Floor**: the time the dense LU kernels (LAPACK getrf/getrs) alone take
  for the factorisations and solves our run made, at the sizes it used.
* **Accuracy** (parent process): against the independent mpmath shooting
  reference (tests/reference.py) at the curve's own points with R <= 11
  (computed live) and at R = 20, 50, 100 (its table; those three by a
  second ``froude_curve`` call on the same sweep plus them); all 200 points
  against solve_bvp (agreement to its own ~1e-8 level).

Target (issue 23): ratio >= 30 (aim 80) at <= 1e-10 for the first call of a
process, and the first call within 1.2x of a warm one.
"""

from __future__ import annotations

import json
import os
import sys
import time

T_IMPORT = time.perf_counter()
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

from _baselines import (  # noqa: E402
    LUCounter,
    bvp_continuation,
    machine_info,
    print_table,
    save_json,
    thread_modes,
    timed,
)

from ngf_spectral.analysis.froude import froude_curve  # noqa: E402

T_IMPORT = time.perf_counter() - T_IMPORT  # numpy, scipy, the solvers (the baselines' imports included)

R_CURVE = np.linspace(1.001, 200.0, 200)
TOL = 1e-10
BVP_TOL = 1e-8
TARGET, AIM = 30.0, 80.0


def family(r: float) -> tuple[float, float, float, float]:
    a = 0.25 * np.pi**2 * r * r
    return a, a * 2.0 / (5.0 * 0.136), 1.0, 0.0


def _minor_faults() -> int:
    """Page faults of this process so far (fresh memory touched: ~1-4 us each here, issue 23)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def child() -> dict:
    f0 = _minor_faults()
    c0, w0 = time.process_time(), time.perf_counter()
    froude_curve(R_CURVE, tol=TOL)  # the first curve of this process: nothing cached
    first_cpu, first_wall = time.process_time() - c0, time.perf_counter() - w0
    first_faults = _minor_faults() - f0
    t_ours, fc = timed(lambda: froude_curve(R_CURVE, tol=TOL), budget_s=3.0, max_runs=6)
    f0 = _minor_faults()
    froude_curve(R_CURVE, tol=TOL)
    warm_faults = _minor_faults() - f0
    with LUCounter() as lu:
        froude_curve(R_CURVE, tol=TOL)
    floor = lu.floor_s()
    c0, w0 = time.process_time(), time.perf_counter()
    cur = bvp_continuation(family, 1.0, R_CURVE, tol=BVP_TOL, form="s")
    bvp_cpu, bvp_wall = time.process_time() - c0, time.perf_counter() - w0
    Fr_bvp = [float(R * p.moment) for R, p in zip(R_CURVE, cur.points, strict=False)]
    return dict(import_s=T_IMPORT, first_wall_s=first_wall, first_cpu_s=first_cpu,
                ratio_first_wall=bvp_wall / first_wall, first_over_warm=first_wall / t_ours.wall,
                first_over_warm_cpu=first_cpu / t_ours.cpu, first_faults=first_faults, warm_faults=warm_faults,
                ours_wall_s=t_ours.wall, ours_cpu_s=t_ours.cpu, ours_runs=t_ours.runs,
                bvp_wall_s=bvp_wall, bvp_cpu_s=bvp_cpu, bvp_failure=cur.failure, bvp_points=len(cur.points),
                bvp_max_nodes=cur.max_nodes_used, ratio_wall=bvp_wall / t_ours.wall,
                ratio_cpu=bvp_cpu / t_ours.cpu, floor_s=floor, factorisations=lu.factorisations,
                lu_solves=lu.solves, sizes=sorted(lu.factor), N_max=int(fc.N.max()), N_median=float(np.median(fc.N)),
                Fr=fc.Fr.tolist(), Fr_bvp=Fr_bvp, est_rel=fc.error_estimate.tolist(),
                machine=machine_info())


def accuracy(Fr: np.ndarray) -> dict:
    from reference import TABLE_FR, fr_eq18

    rows = []
    for i in np.flatnonzero(R_CURVE <= 11.0)[::3]:
        R = float(R_CURVE[i])
        ref = fr_eq18(R)
        rows.append(dict(R=R, source="mpmath live", err=abs(Fr[i] / ref - 1.0)))
    tab = sorted(TABLE_FR)
    fc = froude_curve(np.concatenate([R_CURVE, tab]), tol=TOL)
    for k, R in enumerate(tab):
        ref = float(TABLE_FR[R])
        rows.append(dict(R=R, source="mpmath table", err=abs(fc.Fr[R_CURVE.size + k] / ref - 1.0),
                         same_sweep_shift=float(np.max(np.abs(fc.Fr[: R_CURVE.size] / Fr - 1.0)))))
    return dict(points=rows, max_err=max(r["err"] for r in rows))


def main() -> int:
    if "--child" in sys.argv:
        print(json.dumps(child()))
        return 0
    t0 = time.perf_counter()
    recs = thread_modes(os.path.abspath(__file__), [])
    Fr = np.array(recs[-1]["Fr"])
    acc = accuracy(Fr)
    rows = []
    for r in recs:
        bvp = np.array(r["Fr_bvp"])
        agree = float(np.max(np.abs(bvp / Fr[: bvp.size] - 1.0))) if bvp.size else float("nan")
        r["agreement_with_solve_bvp"] = agree
        met = r["ratio_first_wall"] >= TARGET and r["first_over_warm"] <= 1.2
        rows.append([r["blas_threads"], r["import_s"], r["first_wall_s"], r["ours_wall_s"], r["first_over_warm"],
                     r["first_over_warm_cpu"], r["first_faults"], r["warm_faults"], r["floor_s"], r["factorisations"], r["lu_solves"], r["N_max"], r["bvp_wall_s"],
                     r["ratio_first_wall"], r["ratio_wall"], "MET" if met else "NOT MET", agree])
    print_table(f"Fr curve, 200 R in [1.001, 200], tol {TOL:g} (solve_bvp at {BVP_TOL:g}); first = first call "
                "of the process",
                ["BLAS", "import [s]", "first [s]", "warm [s]", "first/warm", "first/warm CPU", "faults first",
                 "faults warm", "floor [s]", "LU", "solves",
                 "N max", "solve_bvp wall [s]", "ratio first", "ratio warm", f">= {TARGET:g}x, <= 1.2",
                 "|ours/bvp - 1|"],
                rows, ["s", ".2f", ".3f", ".3f", ".2f", ".2f", "d", "d", ".3f", "d", "d", "d", ".2f", ".1f", ".1f", "s",
                       ".1e"])
    print_table("Accuracy against the independent mpmath reference (tests/reference.py)",
                ["R", "source", "rel err Fr"], [[p["R"], p["source"], p["err"]] for p in acc["points"]],
                [".6g", "s", ".1e"])
    print(f"   max error {acc['max_err']:.1e} (target 1e-10); ours' own estimate max "
          f"{max(recs[-1]['est_rel']):.1e}")
    for r in recs:
        r.pop("Fr"), r.pop("Fr_bvp"), r.pop("est_rel")
    path = save_json("bench_froude_curve", dict(target=TARGET, aim=AIM, tol=TOL, bvp_tol=BVP_TOL, modes=recs,
                                                accuracy=acc, elapsed_s=time.perf_counter() - t0))
    print(f"\nwrote {os.path.relpath(path)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
