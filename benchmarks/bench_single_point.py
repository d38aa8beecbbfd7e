"""Benchmark, issue 11 target 2: one solve anywhere, against solve_bvp from the Bagnold profile.

Run as ``python benchmarks/bench_single_point.py`` (about a minute).  Like
bench_froude_curve.py it measures twice, in child processes, with BLAS at its
default thread count and at one thread; ratios are within one child.

* **Ours**: ``solve_incline(GLASS_BEADS, 24 deg, H)`` (Jop, z_top = 0.5 and 0,
  paper BCs) for H = 4, 20, 64, 300 d, and ``froude_curve([R])`` for R = 1.5,
  10, 100, 1000: a single call each, which solves by Newton from the
  leading-order predictor (no march from H_stop); minimum wall time over
  up to 45 warm calls (solve_bvp's over up to 9), and the
  first call (``first``: the very first call of the process for the first
  case, the first of its case after the others for the rest).  Ours and
  solve_bvp are sampled interleaved (9 rounds of 5 calls of ours and one of
  solve_bvp's, 3 s budget), so that both minima see the same load.
* **Baseline**: ``scipy.integrate.solve_bvp`` on the same a, b, H, z_top from
  the Bagnold profile (``_baselines.bvp_single``: smooth s form, analytic
  Jacobians, unknown scaled by the Bagnold amplitude) at tol 1e-10, or at
  the tightest of 1e-9, 1e-8 at which it converges.
* **Floor**: the dense LU kernels alone (getrf/getrs) for the factorisations
  and solves the call made, at its sizes.
* **Accuracy**: against the mpmath shooting reference (tests/reference.py) where
  it is affordable (R <= 11 live, R = 100 tabulated); elsewhere against
  solve_bvp (its own accuracy, ~tol) -- stated per row.

Target: ratio >= 20 at <= 1e-10.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

from _baselines import (  # noqa: E402
    LUCounter,
    Timing,
    bvp_single,
    machine_info,
    print_table,
    save_json,
    thread_modes,
    timed,
)

from ngf_spectral.analysis.froude import froude_curve  # noqa: E402
from ngf_spectral.analysis.incline import incline_problem, solve_incline  # noqa: E402
from ngf_spectral.model.problem import scaled_problem  # noqa: E402
from ngf_spectral.model.rheology import GLASS_BEADS, make_rheology  # noqa: E402

THETA = 24.0
H_LIST = (4.0, 20.0, 64.0, 300.0)
R_LIST = (1.5, 10.0, 100.0, 1000.0)
TOL = 1e-10
TARGET = 20.0


def cases() -> list[dict]:
    rh = make_rheology("jop", GLASS_BEADS)
    out = []
    for zt in (0.5, 0.0):
        for H in H_LIST:
            p = incline_problem(rh, THETA, H, z_top=zt)
            mu = math.tan(math.radians(THETA))
            out.append(dict(label=f"solve_incline H={H:g} z_top={zt:g}", a=p.a, b=p.b, H=H, z_top=zt, R=p.R,
                            scale=mu / H**1.5, call=lambda H=H, zt=zt: solve_incline(GLASS_BEADS, THETA, H, z_top=zt).Fr))
    for R in R_LIST:
        p = scaled_problem(R)
        out.append(dict(label=f"froude_curve([{R:g}])", a=p.a, b=p.b, H=1.0, z_top=0.0, R=R, scale=R,
                        call=lambda R=R: float(froude_curve([R]).Fr[0])))
    return out


def _one(fn: Callable[[], object]) -> tuple[float, float, object]:
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.process_time() - c0, time.perf_counter() - t0, out


def interleaved(ours: Callable[[], object], theirs: Callable[[], object], rounds: int = 9,
                per_round: int = 5, budget_s: float = 3.0) -> tuple[Timing, object, Timing, object]:
    """Minima over ``rounds`` rounds of ``per_round`` calls of ``ours`` then one of ``theirs``
    (both called once before, warm): the two minima are taken over the same stretch of time, so
    that a busy spell of the machine slows both, not one (issue 23: sampled one after the other,
    the ratio of a 0.3 ms call to a 10 ms one moved by 2x from run to run at load ~2)."""
    best = {"ours": [math.inf, math.inf, 0, None], "theirs": [math.inf, math.inf, 0, None]}
    t_start = time.perf_counter()
    for _ in range(rounds):
        for name, fn, n in (("ours", ours, per_round), ("theirs", theirs, 1)):
            for _ in range(n):
                dc, dw, out = _one(fn)
                rec = best[name]
                rec[0], rec[1], rec[2], rec[3] = min(rec[0], dc), min(rec[1], dw), rec[2] + 1, out
        if time.perf_counter() - t_start > budget_s:
            break
    o, t = best["ours"], best["theirs"]
    return Timing(o[0], o[1], o[2], True), o[3], Timing(t[0], t[1], t[2], True), t[3]


def child() -> dict:
    rows = []
    for c in cases():
        w0 = time.perf_counter()
        c["call"]()  # the first call of this case (of the process, for the first case)
        first = time.perf_counter() - w0
        with LUCounter() as lu:
            c["call"]()
        floor = lu.floor_s()
        # solve_bvp at the tightest tolerance at which it converges (one call each to find it)
        bvp, tol_b = None, None
        for tol in (1e-10, 1e-9, 1e-8):
            dc, dw, bvp = _one(lambda tol=tol, c=c: bvp_single(c["a"], c["b"], c["H"], c["z_top"], tol=tol))
            if bvp.ok:
                tol_b = tol
                break
        if tol_b is not None:
            # minima over 9 rounds of 5 of our calls and one of solve_bvp's (3 s budget), interleaved
            # (before: 39 of ours, then 9 of solve_bvp's, each at its own moment)
            t, Fr, t_b, bvp = interleaved(
                c["call"], lambda tol=tol_b, c=c: bvp_single(c["a"], c["b"], c["H"], c["z_top"], tol=tol))
        else:  # no baseline to interleave with (solve_bvp fails at R >= 10): ours alone, 45 calls
            t, Fr = timed(c["call"], budget_s=1.0, max_runs=46)
            t_b = Timing(dc, dw, 1, False)  # (its failed call at 1e-8, for the record)
        rows.append(dict(label=c["label"], R=c["R"], a=c["a"], b=c["b"], H=c["H"], z_top=c["z_top"],
                         ours_wall_s=t.wall, ours_cpu_s=t.cpu, first_wall_s=first, Fr=Fr, floor_s=floor,
                         factorisations=lu.factorisations, lu_solves=lu.solves, sizes=sorted(lu.factor),
                         bvp_ok=bool(bvp.ok), bvp_tol=tol_b, bvp_wall_s=t_b.wall, bvp_cpu_s=t_b.cpu,
                         bvp_nodes=bvp.nodes, bvp_message=bvp.message,
                         Fr_bvp=c["scale"] * bvp.moment if bvp.ok else None,
                         ratio_wall=t_b.wall / t.wall if bvp.ok else None,
                         ratio_first_wall=t_b.wall / first if bvp.ok else None))
    return dict(rows=rows, machine=machine_info())


def reference(row: dict) -> tuple[float | None, str]:
    from reference import TABLE_FR, solve_reference

    if row["H"] == 1.0 and row["R"] in TABLE_FR:
        return float(TABLE_FR[row["R"]]), "mpmath table"
    if row["R"] <= 11.0:
        sol = solve_reference(row["a"], row["b"], row["H"], row["z_top"])
        scale = row["R"] if row["H"] == 1.0 else math.tan(math.radians(THETA)) / row["H"] ** 1.5
        return scale * float(sol.moment), "mpmath live"
    return None, "-"


def main() -> int:
    if "--child" in sys.argv:
        print(json.dumps(child()))
        return 0
    t0 = time.perf_counter()
    recs = thread_modes(os.path.abspath(__file__), [])
    refs = [reference(r) for r in recs[-1]["rows"]]
    table = []
    for rec in recs:
        for r, (ref, src) in zip(rec["rows"], refs, strict=True):
            r["reference"], r["reference_source"] = ref, src
            r["err_ref"] = abs(r["Fr"] / ref - 1.0) if ref else None
            r["err_bvp_vs_ours"] = abs(r["Fr_bvp"] / r["Fr"] - 1.0) if r["Fr_bvp"] else None
            r["err_bvp_ref"] = abs(r["Fr_bvp"] / ref - 1.0) if ref and r["Fr_bvp"] else None
            met = r["ratio_wall"] is not None and r["ratio_wall"] >= TARGET
            # where solve_bvp fails (R >= 10 of Eq. 18) there is no ratio to judge, not a miss
            verdict = "no baseline" if r["ratio_wall"] is None else ("MET" if met else "NOT MET")
            table.append([rec["blas_threads"], r["label"], r["R"], r["first_wall_s"] * 1e3, r["ours_wall_s"] * 1e3,
                          r["floor_s"] * 1e3, r["factorisations"], r["bvp_wall_s"] * 1e3, r["bvp_tol"],
                          r["ratio_wall"], verdict, r["err_ref"], src, r["err_bvp_vs_ours"]])
    print_table(f"One point, tol {TOL:g}, against solve_bvp from the Bagnold profile (ratio: warm)",
                ["BLAS", "call", "R", "first [ms]", "warm [ms]", "floor [ms]", "LU", "solve_bvp [ms]", "bvp tol",
                 "ratio", f">= {TARGET:g}x", "err vs ref", "reference", "|bvp/ours - 1|"],
                table, ["s", "s", ".4g", ".2f", ".2f", ".2f", "d", ".1f", ".0e", ".1f", "s", ".1e", "s", ".1e"])
    path = save_json("bench_single_point", dict(target=TARGET, tol=TOL, modes=recs,
                                                elapsed_s=time.perf_counter() - t0))
    print(f"\nwrote {os.path.relpath(path)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
