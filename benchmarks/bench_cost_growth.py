"""Benchmark: how the cost of the steady solver grows with R = H/H_stop (Eq. 18).

Run as ``python benchmarks/bench_cost_growth.py`` (well under a minute on one
core; BLAS pinned to one thread).

For R = 1.01 ... 1e4 (beta = 0.136, tol 1e-10):

* ``froude_curve([R])`` -- everything from scratch: the weakly nonlinear
  start at R = 1 and the march up to R;
* ``branch.solve_at(R)`` -- one Newton solve from the interpolant of a
  nearby branch point, on a branch ``scaled_branch(1.5e4)`` computed once
  (untimed here; its cost is printed) so that every R lies between branch
  points, as a sweep would use it.

Columns: CPU seconds (minimum over repeats after a warm-up call; one cold
run when a call takes over a second), the polynomial degree N and the number
of Chebyshev pieces, Fr, the solver's own error estimate and the measured
error against ``froude_curve([R], tol=1e-12)``.  The laws are least-squares
fits in log-log (and N against log R) over R >= 10, where the base boundary
layer of width ~1/R sets the resolution.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baselines import machine_info, print_table, save_json, timed  # noqa: E402

from ngf_spectral.analysis.incline import froude_curve, scaled_branch  # noqa: E402

R_LIST = (1.01, 1.1, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e4)
R_BRANCH = 1.5e4
TOL = 1e-10


def fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least squares ``y = c0 + c1 x``: (c1, c0, rms residual)."""
    c1, c0 = np.polyfit(x, y, 1)
    return float(c1), float(c0), float(np.sqrt(np.mean((c0 + c1 * x - y) ** 2)))


def main() -> int:
    t_start = time.perf_counter()
    c0, w0 = time.process_time(), time.perf_counter()
    branch = scaled_branch(R_BRANCH, tol=TOL)
    branch_cpu, branch_wall = time.process_time() - c0, time.perf_counter() - w0
    ps = branch.parameters

    rows, recs = [], []
    for R in R_LIST:
        t_fc, fc = timed(lambda R=R: froude_curve([R], tol=TOL), budget_s=1.5, max_runs=3)
        t_sa, st = timed(lambda R=R: branch.solve_at(R, TOL), budget_s=1.0, max_runs=4)
        ref = froude_curve([R], tol=1e-12)
        Fr_fc = float(fc.Fr[0])
        Fr_sa = R * st.first_moment()
        Fr_ref = float(ref.Fr[0])
        i = int(np.searchsorted(ps, R))
        near = min((ps[j] for j in (i - 1, i) if 0 <= j < ps.size), key=lambda q: abs(math.log(q / R)))
        rec = dict(R=R, fc_cpu_s=t_fc.cpu, fc_wall_s=t_fc.wall, fc_runs=t_fc.runs, fc_N=int(fc.N[0]),
                   Fr=Fr_fc, fc_err_estimate=float(fc.error_estimate[0]) / Fr_fc,
                   fc_err=abs(Fr_fc / Fr_ref - 1.0), sa_cpu_s=t_sa.cpu, sa_wall_s=t_sa.wall, sa_runs=t_sa.runs,
                   sa_N=st.N, sa_pieces=len(st.mesh.pieces), sa_err_estimate=st.error_estimate,
                   sa_err=abs(Fr_sa / Fr_ref - 1.0), sa_newton=st.newton.iterations, nearest_branch_point=near,
                   ref_N=int(ref.N[0]))
        recs.append(rec)
        rows.append([R, rec["fc_cpu_s"], rec["fc_N"], rec["fc_err"], rec["fc_err_estimate"], rec["sa_cpu_s"],
                     rec["sa_N"], rec["sa_pieces"], rec["sa_newton"], near, rec["sa_err"], rec["sa_err_estimate"],
                     Fr_fc])
    print_table(f"Cost against R (Eq. 18, beta = 0.136, tol {TOL:g}); errors relative in Fr vs tol 1e-12",
                ["R", "froude_curve cpu [s]", "N", "err", "estimate", "solve_at cpu [s]", "N", "pieces",
                 "Newton", "from R_b", "err", "estimate", "Fr"],
                rows, [".6g", ".3g", "d", ".1e", ".1e", ".3g", "d", "d", "d", ".4g", ".1e", ".1e", ".12g"])
    print(f"   branch scaled_branch({R_BRANCH:g}): {len(branch.points)} points, {branch_cpu:.2f} s CPU "
          f"({branch_wall:.2f} s wall), computed once")

    big = [r for r in recs if r["R"] >= 10]
    lr = np.log(np.array([r["R"] for r in big]))
    laws = {}
    law_rows = []
    for key, label in (("fc_N", "N, froude_curve"), ("sa_N", "N, solve_at"), ("fc_cpu_s", "cpu, froude_curve"),
                       ("sa_cpu_s", "cpu, solve_at")):
        y = np.array([r[key] for r in big], dtype=float)
        slope, _, rms = fit(lr, np.log(y))
        entry = dict(loglog_slope=slope, loglog_rms=rms)
        row = [label, slope, rms]
        if key.endswith("_N"):
            b1, b0, rms_lin = fit(lr / math.log(10.0), y)
            entry.update(per_decade=b1, intercept=b0, linear_in_logR_rms=rms_lin)
            row += [b1, b0, rms_lin]
        else:
            row += ["-", "-", "-"]
        laws[key] = entry
        law_rows.append(row)
    print_table("Fitted laws over R >= 10: y ~ R^p (log-log slope p, rms of log y), and N = n0 + n1 log10 R",
                ["quantity", "p", "rms (log)", "n1 per decade", "n0", "rms (N)"],
                law_rows, ["s", ".3f", ".2f", ".1f", ".1f", ".1f"])
    pN, pt = laws["sa_N"]["loglog_slope"], laws["sa_cpu_s"]["loglog_slope"]
    pNf, ptf = laws["fc_N"]["loglog_slope"], laws["fc_cpu_s"]["loglog_slope"]
    print(f"   observed: N ~ R^{pNf:.2f} (froude_curve) / R^{pN:.2f} (solve_at) -- below the R^(1/2) a single "
          f"Chebyshev piece needs for an end layer of width ~1/R (the layer-adapted pieces grow in number "
          f"with log R); time ~ R^{ptf:.2f} from scratch, R^{pt:.2f} per solve from a branch point")
    elapsed = time.perf_counter() - t_start
    path = save_json("bench_cost_growth", dict(machine=machine_info(), tol=TOL, beta=0.136,
                                               branch=dict(R_max=R_BRANCH, points=len(branch.points),
                                                           cpu_s=branch_cpu, wall_s=branch_wall),
                                               rows=recs, laws_R_ge_10=laws, elapsed_s=elapsed))
    print(f"\nwrote {os.path.relpath(path)}; total {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
