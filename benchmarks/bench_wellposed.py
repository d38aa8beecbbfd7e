"""Benchmark of the well-posedness module (issue 21): the window, a dispersion map, the supremum.

Run as ``python benchmarks/bench_wellposed.py`` (a few seconds).  BLAS pinned to one thread; times
are the minimum over repeats of ``time.perf_counter`` batches.  Each timed result is checked against
an independent reference: the window against an mpmath root of C (30 digits), the map against
scipy's dense generalised eigen-solve of the 4 x 4 primitive pencil at every point.

Columns: ``ours`` (closed forms, vectorised over the (k, phi) grid) and the **floor**, the same
eigenvalues from ``scipy.linalg.eig(L, B)`` per point (the dense generalised eigen-solve of the same
size, what a generic code would do).  Targets (issue 21): the window in milliseconds, a 200 k x 90
phi map under a second.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import mpmath as mp  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg as sl  # noqa: E402

from ngf_spectral.analysis.wellposedness import (  # noqa: E402
    dispersion_map,
    primitive_symbol,
    shear_state,
    well_posedness,
)
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology  # noqa: E402
from ngf_spectral.model.wellposedness import well_posed_window  # noqa: E402

WINDOW_TARGET_S = 1e-2
MAP_TARGET_S = 1.0


def best_time(fn: Callable[[], object], repeat: int = 5) -> float:
    """Seconds per call: the minimum over ``repeat`` calls after one warm-up."""
    fn()
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def mp_window() -> tuple[float, float]:
    with mp.workdps(30):
        m = GLASS_BEADS
        mu_s, mu2, I0 = mp.mpf(m.mu_s), mp.mpf(m.mu2), mp.mpf(m.mu2 - m.mu_s) / mp.mpf(m.b)

        def C(I: mp.mpf) -> mp.mpf:
            mu = mu_s + (mu2 - mu_s) * I / (I0 + I)
            nu = I * (mu2 - mu_s) * I0 / (I0 + I) ** 2 / mu
            return 4 * nu**2 - 4 * nu + mu**2 * (1 - nu / 2) ** 2

        return (float(mp.findroot(C, (I0 * mp.mpf("1e-6"), I0), solver="anderson")),
                float(mp.findroot(C, (I0, I0 * mp.mpf("1e6")), solver="anderson")))


def main() -> None:
    jop = JopRheology(GLASS_BEADS)
    lo, hi = mp_window()
    w = well_posed_window(jop)
    t_window = best_time(lambda: well_posed_window(jop))
    err_window = max(abs(w.I_min - lo) / lo, abs(w.I_max - hi) / hi)

    k = np.geomspace(1e-3, 1e3, 200)
    phi = np.linspace(0.0, math.pi, 90, endpoint=False)
    rows = []
    for label, A, t0 in (("local mu(I)", 0.0, 0.0), ("NGF t0 = 0", None, 0.0), ("NGF t0 = 1", None, 1.0)):
        t_map = best_time(lambda A=A, t0=t0: dispersion_map(jop, 0.005, k, phi, A=A, t0=t0))
        m = dispersion_map(jop, 0.005, k, phi, A=A, t0=t0)
        st = shear_state(jop, 0.005, A=A, t0=t0)
        t0_floor = time.perf_counter()
        ref = np.empty((k.size, phi.size))
        for i, kk in enumerate(k):
            for j, pp in enumerate(phi):
                L, B = primitive_symbol(st, float(kk), float(pp))
                ev = sl.eig(L, B, right=False)
                ev = ev[np.isfinite(ev) & (np.abs(ev) < 1e4 * np.abs(L).max() / min(st.epsilon, st.T or 1.0))]
                ref[i, j] = ev.real.max()
        t_floor = time.perf_counter() - t0_floor
        scale = st.mu * k[:, None] ** 2 / st.epsilon + 1.0
        rows.append((label, t_map, t_floor, float(np.max(np.abs(m.growth_rate - ref) / scale))))
    t_sup = best_time(lambda: well_posedness(jop, 0.005), repeat=3)

    print(f"window (Jop, glass beads): {w.I_min:.12g} < I < {w.I_max:.12g}; {t_window * 1e3:.2f} ms "
          f"(target {WINDOW_TARGET_S * 1e3:g} ms); max relative error vs mpmath {err_window:.1e}")
    print(f"{'200 k x 90 phi map':24s} {'ours (ms)':>10s} {'floor: eig(L, B) per point (ms)':>33s} "
          f"{'ratio':>7s} {'max error / scale':>18s}")
    for label, t_map, t_floor, err in rows:
        print(f"{label:24s} {t_map * 1e3:10.3f} {t_floor * 1e3:33.1f} {t_floor / t_map:7.0f} {err:18.1e}")
    print(f"well_posedness (sup over k, phi; NGF, I = 0.005): {t_sup * 1e3:.1f} ms")
    assert err_window < 1e-12 and all(r[3] < 1e-9 for r in rows)
    assert t_window < WINDOW_TARGET_S and all(r[1] < MAP_TARGET_S for r in rows)


if __name__ == "__main__":
    main()
