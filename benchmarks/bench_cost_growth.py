"""Benchmark, issue 11 target 6: how resolution and time per point grow with R = H/H_stop (Eq. 18).

Run as ``python benchmarks/bench_cost_growth.py`` (under a minute).  Measured
twice, in child processes, with BLAS at its default thread count and at one
thread.  Writes ``results/bench_cost_growth.json`` and the plot
``results/cost_growth.png``.

For R = 1.01 ... 1e4 (beta = 0.136, tol 1e-10), each from scratch:

* ``froude_curve([R])`` -- one point: Newton from the leading-order predictor
  on the a-priori mesh (no march); CPU and wall time (minimum over warm
  repeats), the polynomial degree N, the pieces, the Newton steps; timed
  twice in the same process: as shipped (block LU of the Jacobian above the
  crossover, ``ngf_spectral.solvers.block_lu``) and with dense getrf forced
  (``BLOCK_MIN_SIZE`` out of reach: the code before the block LU);
* **floors** -- the LU kernels alone for the factorisations and solves that
  call made, at its sizes and structures: dense (getrf/getrs at every call)
  and blocks (block LU + getrs at every call);
* **minimal N** -- the smallest degree per piece (same breakpoints, steps of
  2) at which the solution passes the happiness test at 1e-10: how generous
  the a-priori rule (``collocation.apriori_degrees``, fitted to this column)
  is;
* **accuracy** -- relative error of Fr against ``froude_curve([R], tol=1e-12)``
  on a 1.5x finer mesh (the solver's own, at higher resolution: not
  independent) and, at R = 1.01, 2, 10, 100, against the mpmath shooting
  reference (tests/reference.py; live for R <= 10, tabulated at 100).

Target 6: N and time per point O(log R) up to R = 1e4.  The fits are N and
time against log10 R (linear: O(log R)) and log-log (power law) over R >= 10,
for the block and the dense solver and both floors.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

from _baselines import LUCounter, machine_info, print_table, save_json, thread_modes, timed  # noqa: E402

from ngf_spectral.analysis.froude import froude_curve  # noqa: E402
from ngf_spectral.solvers import block_lu  # noqa: E402
from ngf_spectral.solvers.bvp import newton, resolution, solve_from  # noqa: E402
from ngf_spectral.spectral.collocation import Mesh, layer_breakpoints  # noqa: E402

R_LIST = (1.01, 1.1, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e4)
TOL = 1e-10


def minimal_degrees(st) -> list[int]:
    """Smallest degree per piece (steps of 2 from 12) passing the happiness test at TOL."""
    bp = layer_breakpoints(st.problem)
    ns = [12] * (len(bp) - 1)
    for _ in range(100):
        m = Mesh(st.problem, bp, ns)
        u, _ = newton(m, st.mesh.transfer(st.u, m), tol=1e-13)
        happy, _ = resolution(m, u, TOL)
        if all(happy):
            return ns
        ns = [n if h else n + 2 for n, h in zip(ns, happy, strict=True)]
    return ns


def child() -> dict:
    recs = []
    crossover = block_lu.BLOCK_MIN_SIZE
    for R in R_LIST:
        call = lambda R=R: froude_curve([R], tol=TOL, profiles=True)  # noqa: E731
        block_lu.BLOCK_MIN_SIZE = 10**9  # dense getrf at every size: the baseline, same process
        t_dense, fc_dense = timed(call, budget_s=0.6, max_runs=6)
        block_lu.BLOCK_MIN_SIZE = crossover
        t, fc = timed(call, budget_s=0.6, max_runs=6)
        with LUCounter() as lu:
            call()
        st = fc.states[0]
        recs.append(dict(R=R, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs, cpu_dense_s=t_dense.cpu,
                         wall_dense_s=t_dense.wall, floor_s=lu.floor_s(), floor_dense_s=lu.floor_s("dense"),
                         floor_blocks_s=lu.floor_s("blocks"), blocks=any(c["blocks"] for c in lu.calls.values()),
                         factorisations=lu.factorisations, lu_solves=lu.solves, N=st.N, size=st.mesh.size,
                         pieces=len(st.mesh.pieces), degrees=[p.n for p in st.mesh.pieces],
                         newton_steps=st.newton.iterations, Fr=float(fc.Fr[0]), Fr_dense=float(fc_dense.Fr[0]),
                         estimate=float(fc.error_estimate[0])))
    return dict(rows=recs, machine=machine_info(), crossover=crossover)


def accuracy_and_minimal(rows: list[dict]) -> None:
    from reference import TABLE_FR, fr_eq18

    for r in rows:
        R = r["R"]
        st = froude_curve([R], tol=TOL, profiles=True).states[0]
        fine = st.mesh.refined(1.5)
        ref = solve_from(fine, st.mesh.transfer(st.u, fine), tol=1e-12)
        r["err_fine"] = abs(r["Fr"] / (R * ref.first_moment()) - 1.0)
        r["minimal_degrees"] = minimal_degrees(st)
        r["minimal_N"] = int(sum(r["minimal_degrees"]))
        if R in TABLE_FR:
            r["err_mpmath"] = abs(r["Fr"] / float(TABLE_FR[R]) - 1.0)
        elif R in (1.01, 2.0, 10.0):
            r["err_mpmath"] = abs(r["Fr"] / fr_eq18(R) - 1.0)


def fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    c1, c0 = np.polyfit(x, y, 1)
    return float(c1), float(c0), float(np.sqrt(np.mean((c0 + c1 * x - y) ** 2)))


def laws(rows: list[dict]) -> dict:
    big = [r for r in rows if r["R"] >= 10]
    lR = np.log10([r["R"] for r in big])
    out = {}
    for key in ("N", "cpu_s", "wall_s", "cpu_dense_s", "floor_s", "floor_dense_s", "floor_blocks_s"):
        y = np.array([r[key] for r in big], dtype=float)
        per_decade, at_10, rms = fit(lR - 1.0, y)
        p, _, rms_log = fit(np.log(10.0) * lR, np.log(y))
        out[key] = dict(per_decade=per_decade, at_R10=at_10, linear_in_log10R_rel_rms=rms / float(np.mean(y)),
                        loglog_slope=p, loglog_rms=rms_log)
    return out


def plot(recs: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.0))
    R = np.array([r["R"] for r in recs[0]["rows"]])
    ax1.semilogx(R, [r["N"] for r in recs[0]["rows"]], "o-", label="N (a-priori)")
    ax1.semilogx(R, [r["minimal_N"] for r in recs[-1]["rows"]], "s--", label="minimal N (happy at 1e-10)")
    ax1.set_xlabel("R = H/H_stop")
    ax1.set_ylabel("total degree N")
    ax1.legend(fontsize=8)
    for rec, m in zip(recs, ("o", "s"), strict=True):
        ax2.semilogx(R, [1e3 * r["cpu_s"] for r in rec["rows"]], m + "-", color="C0", mfc="none" if m == "s" else None,
                     label=f"block LU (as shipped), BLAS {rec['blas_threads']}")
        ax2.semilogx(R, [1e3 * r["cpu_dense_s"] for r in rec["rows"]], m + "-", color="C3", mfc="none" if m == "s" else None,
                     label=f"dense getrf, BLAS {rec['blas_threads']}")
    one = recs[-1]["rows"]
    ax2.semilogx(R, [1e3 * r["floor_dense_s"] for r in one], ":", color="C3", lw=2, label="dense LU kernels alone (floor)")
    ax2.semilogx(R, [1e3 * r["floor_blocks_s"] for r in one], ":", color="C0", lw=2, label="block LU kernels alone (floor)")
    ax2.axvline(R[next(i for i, r in enumerate(one) if r["blocks"])], color="0.7", lw=0.8)
    ax2.set_xlabel(f"R = H/H_stop (blocks right of the grey line: 2+ pieces, >= {recs[-1]['crossover']} unknowns)",
                   fontsize=8)
    ax2.set_ylabel("CPU time per point [ms]")
    ax2.set_ylim(bottom=0)
    ax2.legend(fontsize=7)
    fig.suptitle("Cost growth of one steady solve, froude_curve([R]) (Eq. 18, tol 1e-10)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    if "--child" in sys.argv:
        print(json.dumps(child()))
        return 0
    t0 = time.perf_counter()
    recs = thread_modes(os.path.abspath(__file__), [])
    accuracy_and_minimal(recs[-1]["rows"])
    for rec in recs[:-1]:
        for r, q in zip(rec["rows"], recs[-1]["rows"], strict=True):
            r.update({k: q[k] for k in ("err_fine", "minimal_degrees", "minimal_N") if k in q})
    for rec in recs:
        rec["laws_R_ge_10"] = laws(rec["rows"])
        print_table(f"Cost against R (Eq. 18, tol {TOL:g}), BLAS threads {rec['blas_threads']}",
                    ["R", "wall [ms]", "cpu [ms]", "cpu dense [ms]", "dense/blocks", "floor dense", "floor blocks",
                     "LU", "unknowns", "N", "minimal N", "pieces", "Newton", "err (fine)", "err (mpmath)", "estimate",
                     "Fr", "|Fr/Fr_dense - 1|"],
                    [[r["R"], 1e3 * r["wall_s"], 1e3 * r["cpu_s"], 1e3 * r["cpu_dense_s"], r["cpu_dense_s"] / r["cpu_s"],
                      1e3 * r["floor_dense_s"], 1e3 * r["floor_blocks_s"], r["factorisations"], r["size"], r["N"],
                      r.get("minimal_N"), r["pieces"], r["newton_steps"], r.get("err_fine"),
                      recs[-1]["rows"][i].get("err_mpmath"), r["estimate"], r["Fr"], abs(r["Fr"] / r["Fr_dense"] - 1.0)]
                     for i, r in enumerate(rec["rows"])],
                    [".6g", ".2f", ".2f", ".2f", ".2f", ".3f", ".3f", "d", "d", "d", "d", "d", "d", ".1e", ".1e", ".1e",
                     ".12g", ".1e"])
        lw = rec["laws_R_ge_10"]
        print(f"   R >= 10: N grows by {lw['N']['per_decade']:.1f} per decade of R (log-log slope "
              f"{lw['N']['loglog_slope']:.2f})")
        for key, what in (("cpu_s", "CPU, block LU"), ("cpu_dense_s", "CPU, dense"), ("floor_blocks_s", "floor, blocks"),
                          ("floor_dense_s", "floor, dense")):
            print(f"   {what:14s}: {1e3 * lw[key]['per_decade']:.2f} ms per decade of R (linear-in-log R rms "
                  f"{100 * lw[key]['linear_in_log10R_rel_rms']:.0f} %), log-log slope {lw[key]['loglog_slope']:.2f} "
                  f"(rms {lw[key]['loglog_rms']:.2f} in ln)")
    png = os.path.join(HERE, "results", "cost_growth.png")
    plot(recs, png)
    path = save_json("bench_cost_growth", dict(tol=TOL, beta=0.136, modes=recs, elapsed_s=time.perf_counter() - t0))
    print(f"\nwrote {os.path.relpath(path)} and {os.path.relpath(png)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
