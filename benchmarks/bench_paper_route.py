"""Benchmark: the steady solver against the paper's own route (FD time stepping).

Run as ``python benchmarks/bench_paper_route.py`` (about a minute on one
core; BLAS pinned to one thread).

Problem: Jop rheology, glass beads, theta = 24 deg, H = 20 d, z_top = 0.5 d
(the paper's regularisation), Neumann surface, Dirichlet base.

The paper obtains steady states by integrating the fluidity PDE
``g_t = A^2 (g_zz + a g - b g^2/sqrt(z + z_top))`` (Eq. 7 with Eq. 9) in time
from the Bagnold profile (Eq. 12) with second-order finite differences,
dz = d/20 and finer.  Two variants (``_baselines.fd_explicit`` /
``fd_implicit``): explicit Euler at the stability limit
``dt = 0.4 dz^2 / A^2``, and backward Euler with Newton per step (tridiagonal
Jacobian, ``scipy.linalg.solve_banded``) and a time step ramped by 4x per
step up to 1e12 t0.  Both stop when ``max |g_t| < 1e-11 A^2 a max g`` (or
the round-off floor of that residual, ~16 eps/(a dz^2)), so that the
time-stepping error is far below the discretisation error (checked against
the discrete steady state solved directly by Newton, column "t-step err").

Ours: ``solve_incline(GLASS_BEADS, 24, 20, z_top=0.5, tol=...)`` -- the
whole call, including the static stability check and the continuation from
H_stop.  Errors are relative, in Fr and in g(0), against ours at tol 1e-12.

Measured: ours at every tol; explicit FD on the grids whose predicted run
time is under ~60 s (d/20, d/40, d/80); implicit FD on grids d/20 ...
d/81920 until a run exceeds ~8 s of CPU.  Extrapolated (and labelled so): the
explicit route on finer grids, as (number of steps, which the stability limit
makes grow like M^2 -- confirmed by the measured counts) x (CPU time of one
step, measured on that grid), and the grid each variant needs for 1e-10,
from the convergence order measured on d/40 and d/80.

Targets: at least 1000x faster than the explicit route at equal accuracy;
faster than the implicit route at its best accuracy.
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

from _baselines import (  # noqa: E402
    fd_explicit,
    fd_explicit_step_cost,
    fd_implicit,
    fd_newton,
    fd_observables,
    machine_info,
    print_table,
    save_json,
    timed,
)

from ngf_spectral.analysis.incline import incline_problem, solve_incline  # noqa: E402
from ngf_spectral.model.rheology import GLASS_BEADS, make_rheology  # noqa: E402

THETA, H, Z_TOP = 24.0, 20.0, 0.5
TARGET_ACC = 1e-10
EXPLICIT_TARGET = 1000.0
EXPLICIT_LIMIT_S = 60.0
IMPLICIT_LIMIT_S = 8.0
OURS_TOLS = (1e-4, 1e-6, 1e-8, 1e-10)
TOL_SS = 1e-11


def main() -> int:
    t_start = time.perf_counter()
    rh = make_rheology("jop", GLASS_BEADS)
    prob = incline_problem(rh, THETA, H, z_top=Z_TOP)
    a, b, kappa = prob.a, prob.b, prob.kappa
    mu = math.tan(math.radians(THETA))
    ref = solve_incline(GLASS_BEADS, THETA, H, z_top=Z_TOP, tol=1e-12)
    Fr_ref, g0_ref = ref.Fr, float(ref.g[0])

    def errs(Fr: float, g0: float) -> tuple[float, float]:
        return abs(Fr / Fr_ref - 1.0), abs(g0 / g0_ref - 1.0)

    # -- ours ----------------------------------------------------------------
    ours = []
    for tol in OURS_TOLS:
        t, fl = timed(lambda tol=tol: solve_incline(GLASS_BEADS, THETA, H, z_top=Z_TOP, tol=tol), budget_s=1.5)
        e_fr, e_g = errs(fl.Fr, float(fl.g[0]))
        ours.append(dict(tol=tol, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs, err_Fr=e_fr, err_g0=e_g, N=fl.N,
                         err_estimate=fl.error_estimate))

    def ours_for(acc: float) -> dict:
        """Ours' fastest tol at least as accurate as ``acc`` (max of the two errors)."""
        cands = [o for o in ours if max(o["err_Fr"], o["err_g0"]) <= acc]
        return min(cands, key=lambda o: o["cpu_s"]) if cands else min(ours, key=lambda o: max(o["err_Fr"], o["err_g0"]))

    # -- FD runs ---------------------------------------------------------------
    def fd_entry(method: str, M: int, t, res) -> dict:
        Fr, g0 = fd_observables(res.g, res.dz, H, mu)
        e_fr, e_g = errs(Fr, g0)
        g_ss = fd_newton(a, b, H, Z_TOP, M, res.g)
        Fr_ss, _ = fd_observables(g_ss, res.dz, H, mu)
        step_err = float(np.max(np.abs(res.g - g_ss)) / np.max(np.abs(g_ss)))
        return dict(method=method, M=M, dz=res.dz, d_over_dz=M / H, cpu_s=t.cpu, wall_s=t.wall, runs=t.runs,
                    steps=res.steps, newton_iterations=res.newton_iterations, t_final=res.t_final,
                    residual=res.residual, converged=res.converged, Fr=Fr, g0=g0, err_Fr=e_fr, err_g0=e_g,
                    tstep_err=step_err, measured=True)

    explicit: list[dict] = []
    M = int(round(20 * H))  # dz = d/20
    predicted = 0.0
    while predicted <= EXPLICIT_LIMIT_S:
        t, res = timed(lambda M=M: fd_explicit(a, b, H, Z_TOP, kappa, M, tol_ss=TOL_SS), budget_s=2.0, max_runs=3)
        explicit.append(fd_entry("explicit", M, t, res))
        predicted = t.cpu * 8.0  # M -> 2M: twice the points, four times the steps
        M *= 2

    implicit: list[dict] = []
    M = int(round(20 * H))
    while True:
        t, res = timed(lambda M=M: fd_implicit(a, b, H, Z_TOP, kappa, M, tol_ss=TOL_SS), budget_s=1.0, max_runs=4)
        implicit.append(fd_entry("implicit", M, t, res))
        if t.cpu > IMPLICIT_LIMIT_S or M >= 2**22:
            break
        M *= 2

    # -- convergence order (d/40 and d/80) and the grid for 1e-10 ---------------
    def order(entries: list[dict], key: str) -> tuple[float, dict]:
        e1, e2 = entries[1], entries[2]  # dz = d/40, d/80
        return math.log2(e1[key] / e2[key]), e2

    extrap = {}
    for key in ("err_Fr", "err_g0"):
        p, base = order(implicit, key)
        p_exp, base_exp = order(explicit, key)
        M_need = base["M"] * (base[key] / TARGET_ACC) ** (1.0 / p)
        extrap[key] = dict(order_implicit=p, order_explicit=p_exp, M_needed=M_need, d_over_dz=M_need / H,
                           dz=H / M_need)
    M_need = max(extrap["err_Fr"]["M_needed"], extrap["err_g0"]["M_needed"])

    # explicit cost at grids too fine to run: (number of steps) x (cost of one step).
    # The step count is dt-limited, dt = 0.4 dz^2/kappa, so it grows like M^2 (the
    # measured counts confirm it); the cost of one step is MEASURED on that grid.
    e_a, e_b = explicit[-2], explicit[-1]
    q_steps = math.log(e_b["steps"] / e_a["steps"]) / math.log(e_b["M"] / e_a["M"])
    q_exp = math.log(e_b["cpu_s"] / e_a["cpu_s"]) / math.log(e_b["M"] / e_a["M"])

    def explicit_cost(Mx: float) -> tuple[float, float, float]:
        steps = e_b["steps"] * (Mx / e_b["M"]) ** 2
        per_step = fd_explicit_step_cost(a, b, H, Z_TOP, kappa, int(round(Mx)),
                                         steps=max(5, int(2e7 / Mx)), repeat=2)
        return steps * per_step, steps, per_step

    for k in (1, 3):
        Mx = explicit[-1]["M"] * 2**k
        C_fr = explicit[-1]["err_Fr"] * (Mx / explicit[-1]["M"]) ** -extrap["err_Fr"]["order_explicit"]
        C_g = explicit[-1]["err_g0"] * (Mx / explicit[-1]["M"]) ** -extrap["err_g0"]["order_explicit"]
        cost, steps, per_step = explicit_cost(Mx)
        explicit.append(dict(method="explicit", M=Mx, dz=H / Mx, d_over_dz=Mx / H, cpu_s=cost, err_Fr=C_fr,
                             err_g0=C_g, steps=steps, step_cpu_s=per_step, measured=False))
    cost, steps, per_step = explicit_cost(M_need)
    explicit_1e10 = dict(method="explicit", M=M_need, dz=H / M_need, d_over_dz=M_need / H, cpu_s=cost,
                         err_Fr=TARGET_ACC, err_g0=TARGET_ACC, steps=steps, step_cpu_s=per_step, measured=False)

    rows = []
    for o in ours:
        rows.append([f"ours solve_incline tol {o['tol']:.0e}", "-", o["cpu_s"], o["wall_s"], o["runs"], o["err_Fr"],
                     o["err_g0"], "-", "-", f"N = {o['N']}", "measured"])
    for e in explicit + [explicit_1e10] + implicit:
        grid = f"d/{e['d_over_dz']:.0f}"
        what = "measured" if e["measured"] else ("EXTRAPOLATED" + (" (1e-10 grid)" if e is explicit_1e10 else ""))
        steps = (f"{e['steps']}" + (f"/{e['newton_iterations']}" if e.get("newton_iterations") else "")
                 if e["measured"] else f"~{e['steps']:.3g}")
        rows.append([f"FD {e['method']}", grid, e["cpu_s"], e.get("wall_s", "-"), e.get("runs", "-"), e["err_Fr"],
                     e["err_g0"], e.get("tstep_err", "-"), steps, f"M = {e['M']:.0f}", what])
    print_table(f"Steady state, jop, glass beads, theta = {THETA:g} deg, H = {H:g} d (R = {prob.R:.3f}), "
                f"z_top = {Z_TOP:g}; reference: ours at tol 1e-12 (Fr = {Fr_ref:.15g}, g(0) = {g0_ref:.15g})",
                ["solver", "grid", "cpu [s]", "wall [s]", "runs", "err Fr", "err g(0)", "t-step err",
                 "steps/Newton", "size", "status"],
                rows, ["s", "s", ".3g", ".3g", "d", ".1e", ".1e", ".1e", "s", "s", "s"])

    print_table("Convergence of the FD scheme (orders from d/40 -> d/80) and the grid for 1e-10",
                ["quantity", "order explicit", "order implicit", "M needed", "dz needed [d]", "d/dz"],
                [[k.replace("err_", ""), v["order_explicit"], v["order_implicit"], v["M_needed"], v["dz"],
                  v["d_over_dz"]] for k, v in extrap.items()],
                ["s", ".3f", ".3f", ".3g", ".2e", ".3g"])
    print(f"   explicit steps grow like M^{q_steps:.2f} (dt = 0.4 dz^2/A^2; cpu like M^{q_exp:.2f} on the measured "
          f"grids, where numpy's per-call overhead still dominates a step).  Finer grids are EXTRAPOLATED as "
          f"(steps ~ M^2 from d/{e_b['d_over_dz']:.0f}) x (cpu of one step MEASURED on that grid): at the 1e-10 grid "
          f"(M = {M_need:.3g}) ~{explicit_1e10['steps']:.2g} steps x {explicit_1e10['step_cpu_s'] * 1e3:.3g} ms = "
          f"{explicit_1e10['cpu_s']:.3g} s = {explicit_1e10['cpu_s'] / 86400 / 365:.3g} years.  Its stopping test "
          f"would need care there too: the residual's round-off floor 16 eps/(a dz^2) = "
          f"{16 * np.finfo(float).eps / (a * (H / M_need) ** 2):.1e}")
    imp_ok = [e for e in implicit if max(e["err_Fr"], e["err_g0"]) <= TARGET_ACC]
    print("   implicit at the 1e-10 grid: " + (
        f"MEASURED d/{imp_ok[0]['d_over_dz']:.0f} (M = {imp_ok[0]['M']}): err Fr {imp_ok[0]['err_Fr']:.1e}, "
        f"g(0) {imp_ok[0]['err_g0']:.1e}, {imp_ok[0]['cpu_s']:.3g} s" if imp_ok else
        f"not reached within the measured grids (finest d/{implicit[-1]['d_over_dz']:.0f})"))

    # -- verdicts ----------------------------------------------------------------
    verdict_rows = []
    for e in [x for x in explicit if x["measured"]] + [explicit_1e10]:
        acc = max(e["err_Fr"], e["err_g0"])
        o = ours_for(acc)
        verdict_rows.append(["explicit " + f"d/{e['d_over_dz']:.0f}" + ("" if e["measured"] else " (extrap.)"), acc,
                             e["cpu_s"], o["tol"], max(o["err_Fr"], o["err_g0"]), o["cpu_s"], e["cpu_s"] / o["cpu_s"]])
    best_imp = min(implicit, key=lambda e: max(e["err_Fr"], e["err_g0"]))
    for e in [implicit[0]] + ([imp_ok[0]] if imp_ok else []) + [best_imp]:
        acc = max(e["err_Fr"], e["err_g0"])
        o = ours_for(acc)
        tag = " (best)" if e is best_imp else (" (1e-10)" if imp_ok and e is imp_ok[0] else " (paper's grid)")
        verdict_rows.append([f"implicit d/{e['d_over_dz']:.0f}" + tag, acc,
                             e["cpu_s"], o["tol"], max(o["err_Fr"], o["err_g0"]), o["cpu_s"], e["cpu_s"] / o["cpu_s"]])
    print_table("FD vs ours at equal or better accuracy (ours: its fastest tol at least as accurate; "
                "accuracy = max of the Fr and g(0) errors)",
                ["FD run", "FD err", "FD cpu [s]", "ours tol", "ours err", "ours cpu [s]", "speedup"],
                verdict_rows, ["s", ".1e", ".3g", ".0e", ".1e", ".3g", ".3g"])
    sp_exp = verdict_rows[len([x for x in explicit if x["measured"]])][-1]
    sp_imp = verdict_rows[-1][-1]
    print(f"   target >= {EXPLICIT_TARGET:g}x the explicit route at equal accuracy (1e-10): {sp_exp:.3g}x "
          + ("MET" if sp_exp >= EXPLICIT_TARGET else "NOT MET") + " (explicit time EXTRAPOLATED)")
    coarse = verdict_rows[0]
    print(f"   at the paper's own grid d/20 (err {coarse[1]:.1e}) the explicit route takes {coarse[2]:.3g} s, "
          f"ours {coarse[5]:.3g} s (and is {coarse[1] / max(coarse[4], 1e-16):.2g}x more accurate): {coarse[6]:.3g}x")
    print(f"   target faster than the implicit route at its best accuracy ({max(best_imp['err_Fr'], best_imp['err_g0']):.1e}"
          f" at d/{best_imp['d_over_dz']:.0f}): {sp_imp:.3g}x " + ("MET" if sp_imp > 1 else "NOT MET"))

    elapsed = time.perf_counter() - t_start
    path = save_json("bench_paper_route", dict(
        machine=machine_info(), problem=dict(theta_deg=THETA, H_over_d=H, z_top=Z_TOP, a=a, b=b, kappa=kappa,
                                             R=prob.R, Fr_ref=Fr_ref, g0_ref=g0_ref, tol_ss=TOL_SS),
        ours=ours, explicit=explicit, explicit_1e10=explicit_1e10, implicit=implicit, extrapolation=extrap,
        explicit_cpu_exponent_measured=q_exp, explicit_steps_exponent_measured=q_steps, comparisons=[dict(zip(["run", "fd_err", "fd_cpu_s", "ours_tol", "ours_err",
                                                               "ours_cpu_s", "speedup"], r, strict=True))
                                                   for r in verdict_rows],
        elapsed_s=elapsed))
    print(f"\nwrote {os.path.relpath(path)}; total {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
