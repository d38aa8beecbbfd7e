"""Benchmark of H_stop for general Robin BCs: the static layer's scalar equation against the Chebyshev route.

Run as ``python benchmarks/bench_hstop.py`` (about 10-30 s).  Issue 11, target 3:
``hstop_general`` (now the closed-form root of the static layer's equation,
:mod:`ngf_spectral.solvers.static_layer`) at least 100x faster than the route it
replaced, Brent's root of ``sigma_max(H) = 0`` on Chebyshev eigen-solves
(kept as :func:`ngf_spectral.solvers.eigen.hstop_chebyshev`), timed in the same run.

How it is measured: each call is repeated in batches of >= 20 ms of wall time;
the time per call is the median over 5 batches (other jobs share this 2-core
machine).  Everything is timed twice, at the default BLAS thread count and
inside ``threadpoolctl.threadpool_limits(1)``.  The ``floor`` column is the
cost of the kernels alone: for the scalar route the bare formula with the
``math`` module (two atan2, one sqrt, one division; no validation, no result
object), for the Chebyshev route the QZ eigen-solves it makes, each timed on
a prebuilt mesh (``mesh_eigenvalues``, no eigenvectors) times their count.

Accuracy: both routes against the first root in ``t = kH`` of the
determinant ``(alpha_s alpha_b - beta_s beta_b k^2) sin t + k (alpha_s beta_b +
beta_s alpha_b) cos t`` at 50 digits (mpmath; the formulation of
tests/test_eigen.py, independent of the arctan form).

Writes ``benchmarks/results/bench_hstop.json``.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from collections.abc import Callable

import mpmath as mp
from threadpoolctl import threadpool_info, threadpool_limits

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _baselines import machine_info, print_table, save_json  # noqa: E402

import ngf_spectral.solvers.eigen as eigen_mod  # noqa: E402
from ngf_spectral.analysis.incline import incline_problem  # noqa: E402
from ngf_spectral.model.problem import FluidityProblem, RobinBC  # noqa: E402
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology  # noqa: E402
from ngf_spectral.solvers.eigen import hstop_chebyshev, hstop_general, mesh_eigenvalues  # noqa: E402
from ngf_spectral.spectral.collocation import Mesh  # noqa: E402

TARGET = 100.0
INF = math.inf


def per_call(fn: Callable[[], object], batches: int = 5, min_batch_s: float = 0.02) -> float:
    """Median over ``batches`` of the wall time per call in a batch of >= ``min_batch_s``."""
    fn()
    number = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_batch_s or number >= 1 << 16:
            break
        number *= 2 if dt <= 0 else max(2, min(16, int(1.5 * min_batch_s / dt)))
    out = [dt / number]
    for _ in range(batches - 1):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return statistics.median(out)


def _ab(ell: float) -> tuple[mp.mpf, mp.mpf]:
    if math.isinf(ell):
        return mp.mpf(0), mp.mpf(1)
    e = mp.mpf(ell)
    return 1 / (1 + e), e / (1 + e)


def ref_hstop(a: float, ell_s: float, ell_b: float) -> mp.mpf:
    """First root t in (0, pi] of the determinant at k = sqrt(a), over k (50 digits)."""
    with mp.workdps(50):
        k = mp.sqrt(mp.mpf(a))
        if ell_s == 0 and ell_b == 0:
            return mp.pi / k
        (a_s, b_s), (a_b, b_b) = _ab(ell_s), _ab(ell_b)

        def f(t):
            return (a_s * a_b - b_s * b_b * k * k) * mp.sin(t) + k * (a_s * b_b + b_s * a_b) * mp.cos(t)

        lo, hi = mp.mpf(0), mp.pi
        flo = f(mp.mpf(10) ** -60)
        while not (lo > 0 and hi / lo < 4):  # log-bisection down to the (possibly tiny) root
            mid = mp.sqrt(lo * hi) if lo > 0 else hi / 1024
            if f(mid) * flo > 0:
                lo = mid
            else:
                hi = mid
        return mp.findroot(f, (lo, hi), solver="anderson") / k


def bare_formula(a: float, ell_s: float, ell_b: float) -> Callable[[], float]:
    """The kernel alone: (atan2(1, ell_s k) + atan2(1, ell_b k))/k with the math module."""
    ys = INF if math.isinf(ell_s) else ell_s
    yb = INF if math.isinf(ell_b) else ell_b

    def f() -> float:
        k = math.sqrt(a)
        return (math.atan2(1.0, ys * k) + math.atan2(1.0, yb * k)) / k

    return f


def chebyshev_solves(p: FluidityProblem) -> int:
    """Eigen-solves made by one hstop_chebyshev call (counted by wrapping the public helper)."""
    orig = eigen_mod.leading_static_eigenvalue
    count = [0]

    def counted(mesh: Mesh) -> float:
        count[0] += 1
        return orig(mesh)

    eigen_mod.leading_static_eigenvalue = counted  # type: ignore[assignment]
    try:
        hstop_chebyshev(p)
    finally:
        eigen_mod.leading_static_eigenvalue = orig  # type: ignore[assignment]
    return count[0]


def cases() -> list[tuple[str, FluidityProblem]]:
    jop = JopRheology(GLASS_BEADS)
    out = [(f"glass beads 24 deg, base {b}", incline_problem(jop, 24.0, 1.0, z_top=0.0, base=b))
           for b in ("dirichlet", "robin:1", "robin:1e3")]
    out += [("a = 3, Robin 0.5/0.2", FluidityProblem(a=3.0, b=1.0, H=1.0, surface=RobinBC(0.5), base=RobinBC(0.2))),
            ("a = 3, Robin 4/4", FluidityProblem(a=3.0, b=1.0, H=1.0, surface=RobinBC(4.0), base=RobinBC(4.0)))]
    return out


def measure(label: str, p: FluidityProblem) -> dict[str, object]:
    ref = ref_hstop(p.a, p.surface.ell, p.base.ell)
    new, old = hstop_general(p), hstop_chebyshev(p)
    n_solves = chebyshev_solves(p)
    mesh = Mesh(p.with_H(1.0 / math.sqrt(p.a)), [0.0, 1.0], 16, "linear")
    row: dict[str, object] = {
        "case": label, "a": p.a, "ell_s": p.surface.ell, "ell_b": p.base.ell, "hstop": new,
        "err_new": float(abs(mp.mpf(new) - ref) / ref), "err_chebyshev": float(abs(mp.mpf(old) - ref) / ref),
        "chebyshev_eigen_solves": n_solves,
    }
    for threads in ("default", "1"):
        def run() -> dict[str, float]:
            t_new = per_call(lambda: hstop_general(p))
            t_old = per_call(lambda: hstop_chebyshev(p), batches=3)
            floor_new = per_call(bare_formula(p.a, p.surface.ell, p.base.ell))
            floor_old = n_solves * per_call(lambda: mesh_eigenvalues(mesh, None, 0.0, vectors=False))
            return {"new_s": t_new, "chebyshev_s": t_old, "ratio": t_old / t_new,
                    "floor_new_s": floor_new, "floor_chebyshev_s": floor_old}

        if threads == "1":
            with threadpool_limits(1):
                row[f"threads_{threads}"] = run()
        else:
            row[f"threads_{threads}"] = run()
    return row


def calibration_rows() -> list[dict[str, object]]:
    """calibrate() on 1e4 Robin rows, 20 distinct (theta, H) pairs (issue 12: one eigen-solve per row took ~50 s).

    New route only (the old one is not re-timed: minutes); wall time of one call, default threads.
    """
    import numpy as np

    from ngf_spectral.analysis.calibrate import calibrate, hstop_data, theta_stop

    H = np.tile(np.geomspace(1.5, 10.0, 20), 500)
    # exact theta_stop(H), then 0.1 deg of noise at the 20 distinct H (kept distinct: 20 lambda_1 solves)
    th = np.asarray(theta_stop(H, GLASS_BEADS, base="robin:1")) + np.tile(
        np.random.default_rng(1).normal(0, 0.1, 20), 500)
    out = []
    for space in ("theta", "H"):
        t0 = time.perf_counter()
        res = calibrate(hstop_data(th, H), base="robin:1", space=space)
        out.append({"space": space, "rows": int(H.size), "wall_s": time.perf_counter() - t0,
                    "success": res.success, "A": res.parameters["A"], "A_se": res.standard_errors["A"]})
    return out


def main() -> int:
    rows = [measure(label, p) for label, p in cases()]
    cal = calibration_rows()
    print_table("calibrate(), 1e4 rows at 20 distinct (theta, H), base robin:1 (true A = 0.48, 0.1 deg noise)",
                ["space", "rows", "wall s", "success", "A", "se(A)"],
                [[c["space"], c["rows"], c["wall_s"], c["success"], c["A"], c["A_se"]] for c in cal])
    table = []
    for r in rows:
        for th in ("default", "1"):
            m = r[f"threads_{th}"]
            assert isinstance(m, dict)
            table.append([r["case"], th, m["new_s"] * 1e6, m["floor_new_s"] * 1e6, m["chebyshev_s"] * 1e3,
                          m["floor_chebyshev_s"] * 1e3, r["chebyshev_eigen_solves"], m["ratio"],
                          "met" if m["ratio"] >= TARGET else "NOT MET", r["err_new"], r["err_chebyshev"]])
    print_table(f"H_stop, static-layer equation (new) vs Chebyshev eigen-solves + Brent (old); target >= {TARGET:g}x",
                ["case", "BLAS", "new us", "floor us", "old ms", "old floor ms", "solves", "ratio", "target",
                 "err new", "err old"],
                table, [".3g", ".3g", ".3g", ".3g", ".3g", ".3g", ".3g", ".4g", ".3g", ".2e", ".2e"])
    ratios = [row[7] for row in table]
    worst = min(ratios)
    print(f"\nratio old/new: min {worst:.4g}, median {statistics.median(ratios):.4g} "
          f"(target >= {TARGET:g}x: {'met' if worst >= TARGET else 'NOT MET'})")
    print(f"max relative error vs 50-digit roots: new {max(r['err_new'] for r in rows):.2e}, "
          f"old {max(r['err_chebyshev'] for r in rows):.2e}")
    info = machine_info()
    info["blas"] = [{k: d.get(k) for k in ("internal_api", "num_threads", "version")} for d in threadpool_info()]
    path = save_json("bench_hstop", {
        "machine": info, "target_ratio": TARGET, "timing": "median over 5 batches (old: 3) of wall time per call",
        "reference": "first root of the Robin determinant in kH, mpmath 50 digits",
        "cases": rows, "min_ratio": worst, "met": worst >= TARGET, "calibration_1e4_rows": cal})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
