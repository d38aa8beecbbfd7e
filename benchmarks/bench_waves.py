"""Benchmark of the surface-wave eigen-solver (issue 22): one dispersion relation of 100 k.

Run as ``python benchmarks/bench_waves.py`` (a few seconds).  BLAS pinned to one thread.  One
timing: ``dispersion`` at theta = 25 deg, H = 20 d (glass beads) for 100 wavenumbers, against its
floor in the same process -- one dense generalised eigen-solve (``scipy.linalg.eig``) of the
fine pencil's size, the cost of the "all modes" route per k, and the complex LU of that size that
the shift-invert continuation pays per k and grid.  The result is checked: its largest relative
eigenvalue error estimate must be below 1e-8 and the k -> 0 phase speed must match c1.
Target (issue 22): well under a second for the 100 k.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from ngf_spectral.analysis import surface_waves as aw  # noqa: E402
from ngf_spectral.model.rheology import GLASS_BEADS  # noqa: E402
from ngf_spectral.solvers import surface_waves as sw  # noqa: E402


def main() -> int:
    wb = aw.wave_base(GLASS_BEADS, 25.0, 20.0)
    ks = np.linspace(0.005, 0.5, 100)
    aw.dispersion(GLASS_BEADS, 25.0, 20.0, ks[:3], wave_base_state=wb)  # warm caches
    t = time.perf_counter()
    d = aw.dispersion(GLASS_BEADS, 25.0, 20.0, ks, wave_base_state=wb)
    t_disp = time.perf_counter() - t
    A, B = sw.assemble(wb, wb.grid, 0.1)
    t = time.perf_counter()
    sla.eig(A, B, right=False)
    t_eig = time.perf_counter() - t
    t = time.perf_counter()
    for _ in range(10):
        sla.lu_factor(A)
    t_lu = (time.perf_counter() - t) / 10
    lw = aw.long_wave(GLASS_BEADS, 25.0, 20.0)
    # the phase speed tends to c1 like k^2 (measured -2.5e-4 relative at k = 1e-4/d, -4.9e-2 at the
    # curve's first k = 5e-3/d, where c2 k / c1 is already O(1)): check the limit at k = 1e-4/d
    tiny = aw.dispersion(GLASS_BEADS, 25.0, 20.0, [1e-4], wave_base_state=wb)
    ok = float(np.max(d.error_estimate)) < 1e-8 and abs(tiny.phase_speed[0] - lw.c1) / lw.c1 < 1e-3
    print(f"dispersion, 100 k, N = {d.N} (matrix {A.shape[0]}): {t_disp:.3f} s; "
          f"floor: one dense QZ {t_eig:.3f} s, one complex LU {t_lu * 1e3:.2f} ms; "
          f"largest error estimate {np.max(d.error_estimate):.1e}; {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
