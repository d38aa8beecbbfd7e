"""Run every ``benchmarks/bench_*.py`` in turn (each in its own interpreter).

Usage: ``python benchmarks/run_all.py [substring ...]`` -- with arguments,
only the scripts whose name contains one of them.  Any new ``bench_*.py``
(e.g. a stability module's ``bench_wellposed.py`` or ``bench_waves.py``) is
picked up without being registered here.  BLAS is pinned to one thread for
the children (the scripts that measure both settings start their own children
with BLAS at its default thread count as well).  Each script writes its JSON to
``benchmarks/results/``; this runner adds ``results/run_all.json`` (exit codes,
wall times, the load average before and after each script: the ratios inside a
script are the numbers to quote, absolute times only on a quiet machine).
Exits non-zero if any script fails.
"""

from __future__ import annotations

import glob
import json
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
        load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, path], env=env)
        load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
        summary.append((name, rc, time.perf_counter() - t0, load0, load1))
    print("\n==== summary ====")
    for name, rc, dt, l0, l1 in summary:
        load = f"load {l0:.1f} -> {l1:.1f}" if l0 is not None and l1 is not None else ""
        print(f"{name:32s} {'ok' if rc == 0 else f'FAILED (exit {rc})':>16s} {dt:8.1f} s  {load}")
    os.makedirs(os.path.join(here, "results"), exist_ok=True)
    with open(os.path.join(here, "results", "run_all.json"), "w", encoding="utf-8") as fh:
        json.dump([{"script": n, "exit": rc, "wall_s": dt, "load_before": l0, "load_after": l1}
                   for n, rc, dt, l0, l1 in summary], fh, indent=1)
    return 0 if all(rc == 0 for _, rc, _, _, _ in summary) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
