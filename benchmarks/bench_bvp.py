"""Benchmark: the steady solvers against scipy.integrate.solve_bvp.

Run as ``python benchmarks/bench_bvp.py`` (about a minute on one core).  BLAS
is pinned to one thread.  Times are minima over repeated calls after one
warm-up call (caches warm) when a call is cheap, a single cold call when it
takes more than a second or so (``runs`` = 1); CPU time (``process_time``,
one thread) is the measure used for ratios and targets, wall time is shown
next to it (it is larger when other jobs share the machine).

1. The Fr curve of the scaled problem (Eq. 18, beta = 0.136): 200 values of
   R = H/H_stop, evenly spaced from 1.001 to 200, by
   ``ngf_spectral.analysis.incline.froude_curve`` and by solve_bvp on the same problem
   in its smooth form (``s = sqrt z``; see ``_baselines.bvp_continuation``
   for everything done to give it its best chance).  Target: under 0.1 s at
   tol 1e-10; at least 20 times faster than solve_bvp at equal or better
   accuracy.
2. The dimensional problem (Jop rheology, glass beads, theta = 24 deg,
   H = 4 ... 64 d, z_top = 0.5 and 0) by ``incline_curve`` and by solve_bvp
   in the s form and in the plain z form (singular at z = 0 when z_top = 0).

Errors are relative, the maximum over the sweep, against the package's own
solution at tol 1e-12, which is cross-checked here by solve_bvp at its
tightest working tolerance (agreement to that tolerance).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baselines import (  # noqa: E402
    bvp_continuation,
    machine_info,
    print_table,
    save_json,
    timed,
)

from ngf_spectral.analysis.froude import froude_curve  # noqa: E402
from ngf_spectral.analysis.incline import incline_curve, incline_problem  # noqa: E402
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, GLASS_BEADS, make_rheology  # noqa: E402

CURVE_TARGET_S = 0.1
SPEEDUP_TARGET = 20.0
R_CURVE = np.linspace(1.001, 200.0, 200)
THETA = 24.0
H_LIST = [4.0, 8.0, 16.0, 32.0, 64.0]
OURS_TOLS = (1e-4, 1e-6, 1e-8, 1e-10)
BVP_TOLS_CURVE = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
BVP_TOLS_DIM = (1e-4, 1e-6, 1e-8, 1e-9, 1e-10)


def rel_err(x: np.ndarray | list[float], ref: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(x) / np.asarray(ref) - 1.0)))


def lu_cost(n: int) -> float:
    """CPU seconds of one dense LU factorisation + solve of size n (scipy, one thread)."""
    rng = np.random.default_rng(0)
    A = rng.standard_normal((n, n)) + n * np.eye(n)
    rhs = rng.standard_normal(n)

    def batch() -> None:
        for _ in range(20):
            sla.lu_solve(sla.lu_factor(A, check_finite=False), rhs, check_finite=False)

    t, _ = timed(batch, budget_s=0.5, max_runs=5)
    return t.cpu / 20


def count_lu(fn):
    """Run ``fn`` with the solvers' LU factorisation (``ngf_spectral.solvers.bvp.lu_factor``,
    LAPACK getrf) instrumented: (result, sizes, CPU seconds in LU)."""
    from ngf_spectral.solvers import bvp

    orig = bvp.lu_factor
    log: list[tuple[int, float]] = []

    def counting(a, *args, **kw):
        c0 = time.process_time()
        out = orig(a, *args, **kw)
        log.append((int(np.shape(a)[0]), time.process_time() - c0))
        return out

    bvp.lu_factor = counting
    try:
        result = fn()
    finally:
        bvp.lu_factor = orig
    return result, [n for n, _ in log], sum(t for _, t in log)


def profile_top(fn, n: int = 6) -> str:
    """The ``n`` functions with the most own time in one call of ``fn`` (cProfile)."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.runcall(fn)
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values())  # type: ignore[attr-defined]
    items = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:n]  # type: ignore[attr-defined]
    return ", ".join(f"{name} {100 * v[2] / total:.0f}%" for (_, _, name), v in items)


def err_of(d: dict) -> float:
    return max(d["err_Fr"], d["err_g0"])


def headline(ours10: dict, bvp_ok: list[dict]) -> dict:
    """Ours at tol 1e-10 against the fastest solve_bvp run at least as accurate as
    ours (or as 1e-10, if ours is better than that); when solve_bvp never gets
    there, against its most accurate run."""
    goal = max(err_of(ours10), 1e-10)
    good = [b for b in bvp_ok if err_of(b) <= goal]
    if good:
        b = min(good, key=lambda b: b["cpu_s"])
        how = f"fastest solve_bvp run with err <= {goal:.0e}"
    else:
        b = min(bvp_ok, key=err_of)
        how = "solve_bvp's most accurate run (it never reaches 1e-10)"
    return dict(how=how, bvp_tol=b["tol"], bvp_err=err_of(b), bvp_cpu_s=b["cpu_s"], ours_err=err_of(ours10),
                ours_cpu_s=ours10["cpu_s"], speedup=b["cpu_s"] / ours10["cpu_s"],
                met=b["cpu_s"] / ours10["cpu_s"] >= SPEEDUP_TARGET and err_of(ours10) <= max(err_of(b), 1e-10))


def matched_table(title: str, ours: list[dict], bvp_ok: list[dict]) -> list[dict]:
    rows = []
    for b in bvp_ok:
        cands = [o for o in ours if err_of(o) <= err_of(b)]
        if not cands:
            rows.append(dict(bvp_tol=b["tol"], bvp_err=err_of(b), bvp_cpu_s=b["cpu_s"], ours_tol=None,
                             ours_err=None, ours_cpu_s=None, speedup=None))
            continue
        o = min(cands, key=lambda o: o["cpu_s"])
        rows.append(dict(bvp_tol=b["tol"], bvp_err=err_of(b), bvp_cpu_s=b["cpu_s"], ours_tol=o["tol"],
                         ours_err=err_of(o), ours_cpu_s=o["cpu_s"], speedup=b["cpu_s"] / o["cpu_s"]))
    print_table(title, ["bvp tol", "bvp err", "bvp cpu [s]", "ours tol", "ours err", "ours cpu [s]", "speedup"],
                [[r["bvp_tol"], r["bvp_err"], r["bvp_cpu_s"], r["ours_tol"], r["ours_err"], r["ours_cpu_s"],
                  r["speedup"]] for r in rows],
                [".0e", ".1e", ".3g", ".0e", ".1e", ".3g", ".1f"])
    return rows


def print_headline(h: dict) -> None:
    print(f"   target >= {SPEEDUP_TARGET:g}x solve_bvp at equal or better accuracy: {h['how']}: tol {h['bvp_tol']:g}, "
          f"err {h['bvp_err']:.1e}, {h['bvp_cpu_s']:.3f} s; ours at 1e-10: err {h['ours_err']:.1e}, "
          f"{h['ours_cpu_s']:.3f} s -> {h['speedup']:.1f}x " + ("MET" if h["met"] else "NOT MET"))


def ours_row(label: str, tol: float, t, e_fr: float, e_g: float, est, n: int) -> list[object]:
    return [label, tol, t.cpu, t.wall, t.runs, e_fr, e_g, est, n, "-", "-"]


# ---------------------------------------------------------------------------
# 1. the Fr curve of Eq. 18
# ---------------------------------------------------------------------------
def curve_section(record: dict) -> dict:
    R = R_CURVE
    k = 2.0 / (5.0 * BETA_GLASS_BEADS)

    def family(r: float) -> tuple[float, float, float, float]:
        a = 0.25 * math.pi**2 * r * r
        return a, a * k, 1.0, 0.0

    t_ref, ref = timed(lambda: froude_curve(R, tol=1e-12), budget_s=0)
    rows = []
    ours: dict[float, dict] = {}
    for tol in OURS_TOLS:
        t, c = timed(lambda tol=tol: froude_curve(R, tol=tol), budget_s=5.0)
        e_fr, e_g = rel_err(c.Fr, ref.Fr), rel_err(c.g_surface, ref.g_surface)
        est = float(np.max(c.error_estimate))  # relative (the one meaning of error_estimate)
        ours[tol] = dict(tol=tol, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs, warm=t.warm, err_Fr=e_fr, err_g0=e_g,
                         err_estimate=est, N_max=int(c.N.max()), N_median=float(np.median(c.N)))
        rows.append(ours_row("ours froude_curve", tol, t, e_fr, e_g, est, int(c.N.max())))
    rows.append(ours_row("ours (reference)", 1e-12, t_ref, 0.0, 0.0, float(np.max(ref.error_estimate)),
                         int(ref.N.max())))

    # where ours' time goes, and the floor: a few dense LU solves per point
    c0 = time.process_time()
    _, lu_sizes, lu_cpu = count_lu(lambda: froude_curve(R, tol=1e-10))
    total_cpu = time.process_time() - c0
    states = froude_curve(R, tol=1e-10, profiles=True).states
    sizes = [st.mesh.size for st in states if st is not None]
    costs = {n: lu_cost(n) for n in sorted(set(sizes) | {130})}
    floor_ours = 3.0 * sum(costs[n] for n in sizes)
    floor_issue = 3.0 * len(sizes) * costs[130]

    bvp: list[dict] = []
    runs_plan = [(t, True, True) for t in BVP_TOLS_CURVE] + [(1e-6, False, True), (1e-6, True, False)]
    for tol, thin, norm in runs_plan:
        limit = 15.0 if tol < 1e-8 else math.inf
        t, cur = timed(lambda tol=tol, thin=thin, limit=limit, norm=norm: bvp_continuation(
            family, 1.0, R, tol=tol, thin=thin, time_limit_s=limit, max_halvings=3 if tol < 1e-8 else 20,
            normalise=norm), budget_s=3.0)
        entry: dict = dict(tol=tol, thin=thin, normalised=norm, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs,
                           solves=cur.solves,
                           rejected=cur.rejected, failure=cur.failure, max_nodes=cur.max_nodes_used,
                           targets_done=len(cur.points))
        if cur.failure is None:
            Fr = np.array([p.parameter * p.moment for p in cur.points])
            gs = np.array([p.g_surface for p in cur.points])
            entry.update(err_Fr=rel_err(Fr, ref.Fr), err_g0=rel_err(gs, ref.g_surface),
                         min_g_rel=min(p.min_g_rel for p in cur.points))
        bvp.append(entry)
        label = "solve_bvp s-form" + ("" if thin else " (no thinning)") + ("" if norm else " (raw g)")
        rows.append([label, tol, t.cpu, t.wall, t.runs, entry.get("err_Fr", "FAILED"), entry.get("err_g0", "-"),
                     "-", cur.max_nodes_used, f"{cur.solves}/{cur.rejected}",
                     f"{entry['min_g_rel']:.1e}" if "min_g_rel" in entry else cur.failure])

    print_table(
        f"1. Fr curve of Eq. 18: {R.size} values of R in [{R[0]:g}, {R[-1]:g}] (linspace), beta = {BETA_GLASS_BEADS}",
        ["solver", "tol", "cpu [s]", "wall [s]", "runs", "err Fr", "err g(0)", "estimate", "N / nodes",
         "solves/rej", "min g/max g | failure"],
        rows, [".20s", ".0e", ".3g", ".3g", "d", ".1e", ".1e", ".1e", "d", "s", "s"])
    o10 = ours[1e-10]
    print(f"   floor (the issue's estimate): 3 dense LU solves of 130 x 130 per point = {floor_issue * 1e3:.0f} ms "
          f"for the curve on this machine; at the sizes ours ends with (median {int(np.median(sizes))}, "
          f"max {max(sizes)} unknowns) = {floor_ours * 1e3:.0f} ms")
    print(f"   ours at 1e-10 (chord Newton reuses factors): {len(lu_sizes)} LU factorisations (median size "
          f"{int(np.median(lu_sizes))}) = {lu_cpu:.3f} s of {total_cpu:.3f} s CPU ({100 * lu_cpu / total_cpu:.0f}%); "
          f"the rest is per-point overhead, top by own time: {profile_top(lambda: froude_curve(R, tol=1e-10))}")

    ok_bvp = [b for b in bvp if b["failure"] is None and b["thin"] and b["normalised"]]
    matched = matched_table("   solve_bvp vs ours at equal or better accuracy (ours: its fastest tol at least as accurate)",
                            list(ours.values()), ok_bvp)
    h = headline(o10, ok_bvp)
    curve_ok = o10["cpu_s"] < CURVE_TARGET_S
    print(f"   target curve < {CURVE_TARGET_S} s at tol 1e-10: {o10['cpu_s']:.3f} s CPU -> "
          + ("MET" if curve_ok else f"NOT MET (x{o10['cpu_s'] / CURVE_TARGET_S:.1f} over the target; "
             f"x{o10['cpu_s'] / floor_ours:.2f} the LU floor at ours' sizes)"))
    print_headline(h)
    best = min(ok_bvp, key=err_of)
    print(f"   reference check: solve_bvp at tol {best['tol']:g} agrees with ours at 1e-12 to {err_of(best):.1e}")
    record["curve"] = dict(R="linspace(1.001, 200, 200)", ours=list(ours.values()),
                           reference_cpu_s=t_ref.cpu, lu_count=len(lu_sizes), lu_cpu_s=lu_cpu,
                           lu_median_size=int(np.median(lu_sizes)), total_cpu_s=total_cpu,
                           lu_floor_ours_sizes_s=floor_ours, lu_floor_130_s=floor_issue,
                           system_size_median=int(np.median(sizes)), system_size_max=max(sizes),
                           solve_bvp=bvp, matched=matched, headline=h, curve_target_met=curve_ok)
    return record


# ---------------------------------------------------------------------------
# 2. the dimensional problem
# ---------------------------------------------------------------------------
def dimensional_section(record: dict) -> dict:
    rh = make_rheology("jop", GLASS_BEADS)
    mu = math.tan(math.radians(THETA))
    out: dict = {}
    for zt in (0.5, 0.0):
        p = incline_problem(rh, THETA, 20.0, z_top=zt)
        hs = p.hstop_default
        t_ref, ref = timed(lambda zt=zt: incline_curve(GLASS_BEADS, THETA, H_LIST, z_top=zt, tol=1e-12),
                           budget_s=2.0)
        rFr = np.array([f.Fr for f in ref])
        rg = np.array([f.g[0] for f in ref])
        rows = []
        ours = {}
        for tol in (1e-6, 1e-8, 1e-10):
            t, fl = timed(lambda tol=tol, zt=zt: incline_curve(GLASS_BEADS, THETA, H_LIST, z_top=zt, tol=tol),
                          budget_s=2.0)
            e_fr = rel_err([f.Fr for f in fl], rFr)
            e_g = rel_err([f.g[0] for f in fl], rg)
            est = max(f.error_estimate for f in fl)
            ours[tol] = dict(tol=tol, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs, err_Fr=e_fr, err_g0=e_g,
                             err_estimate=est, N_max=max(f.N for f in fl))
            rows.append(ours_row("ours incline_curve", tol, t, e_fr, e_g, est, max(f.N for f in fl)))
        rows.append(ours_row("ours (reference)", 1e-12, t_ref, 0.0, 0.0, max(f.error_estimate for f in ref),
                             max(f.N for f in ref)))

        def run(form: str, tol: float, z_top: float, hs=hs, p=p, rFr=rFr, rg=rg) -> dict:
            def fam(H: float) -> tuple[float, float, float, float]:
                return p.a, p.b, H, z_top

            t, cur = timed(lambda: bvp_continuation(fam, hs, H_LIST, tol=tol, form=form), budget_s=2.0)
            e: dict = dict(form=form, tol=tol, z_top_used=z_top, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs,
                           solves=cur.solves, rejected=cur.rejected, failure=cur.failure,
                           max_nodes=cur.max_nodes_used, warnings=cur.warnings_seen)
            if cur.failure is None:
                Fr = np.array([mu * q.moment / q.parameter**1.5 for q in cur.points])
                gs = np.array([q.g_surface for q in cur.points])
                e.update(err_Fr=rel_err(Fr, rFr), err_g0=rel_err(gs, rg),
                         min_g_rel=min(q.min_g_rel for q in cur.points))
            return e

        bvp = [run("s", tol, zt) for tol in BVP_TOLS_DIM] + [run("z", tol, zt) for tol in BVP_TOLS_DIM]
        if zt == 0.0:
            # the usual workaround for the singular z form: a small artificial z_top
            bvp += [run("z", 1e-6, eps) for eps in (1e-4, 1e-8, 1e-12)]
        for e in bvp:
            label = f"solve_bvp {e['form']}-form" + (f" z_top={e['z_top_used']:g}" if e["z_top_used"] != zt else "")
            rows.append([label, e["tol"], e["cpu_s"], e["wall_s"], e["runs"], e.get("err_Fr", "FAILED"),
                         e.get("err_g0", "-"), "-", e["max_nodes"] or "-", f"{e['solves']}/{e['rejected']}",
                         f"{e['min_g_rel']:.1e}" if "min_g_rel" in e else (e["failure"] or "")[:72]])
        print_table(f"2. dimensional: jop, glass beads, theta = {THETA:g} deg (H_stop = {hs:.4f} d), "
                    f"H = {', '.join(f'{h:g}' for h in H_LIST)} d, z_top = {zt:g}",
                    ["solver", "tol", "cpu [s]", "wall [s]", "runs", "err Fr", "err g(0)", "estimate",
                     "N / nodes", "solves/rej", "min g/max g | failure"],
                    rows, [".26s", ".0e", ".3g", ".3g", "d", ".1e", ".1e", ".1e", "d", "s", "s"])
        ok_s = [e for e in bvp if e["failure"] is None and e["form"] == "s"]
        matched = matched_table("   solve_bvp (s-form) vs ours at equal or better accuracy", list(ours.values()), ok_s)
        h = headline(ours[1e-10], ok_s)
        print_headline(h)
        best = min(ok_s, key=err_of)
        print(f"   reference check: solve_bvp s-form at tol {best['tol']:g} agrees with ours at 1e-12 to {err_of(best):.1e}")
        out[f"z_top={zt:g}"] = dict(hstop=hs, H=H_LIST, Fr_ref=rFr, g0_ref=rg, reference_cpu_s=t_ref.cpu,
                                    ours=list(ours.values()), solve_bvp=bvp, matched=matched, headline=h)
    record["dimensional"] = out
    return record


def main() -> int:
    t0 = time.perf_counter()
    record: dict = dict(machine=machine_info(), reference="ngf_spectral at tol 1e-12")
    curve_section(record)
    dimensional_section(record)
    elapsed = time.perf_counter() - t0
    record["elapsed_s"] = elapsed
    path = save_json("bench_bvp", record)
    print(f"\nwrote {os.path.relpath(path)}; total {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
