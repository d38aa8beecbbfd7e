"""Run every ``benchmarks/bench_*.py`` in turn (each in its own interpreter).

Usage: ``python benchmarks/run_all.py [substring ...]`` -- with arguments,
only the scripts whose name contains one of them.  BLAS is pinned to one
thread for the children.  Exits non-zero if any script fails.
"""

from __future__ import annotations

import glob
import os
import subprocess
import sys
import time


def main(argv: list[str]) -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    scripts = sorted(glob.glob(os.path.join(here, "bench_*.py")))
    if argv:
        scripts = [s for s in scripts if any(a in os.path.basename(s) for a in argv)]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    summary = []
    for path in scripts:
        name = os.path.basename(path)
        print(f"\n==== {name} ====", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, path], env=env)
        summary.append((name, rc, time.perf_counter() - t0))
    print("\n==== summary ====")
    for name, rc, dt in summary:
        print(f"{name:32s} {'ok' if rc == 0 else f'FAILED (exit {rc})':>16s} {dt:8.1f} s")
    return 0 if all(rc == 0 for _, rc, _ in summary) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
