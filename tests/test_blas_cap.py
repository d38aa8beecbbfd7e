"""The BLAS cap (ngf_spectral/blas.py) also holds for a BLAS loaded inside the capped region.

scipy ships its own OpenBLAS, and the command line imports scipy lazily, inside its capped
``main``: the nested capped call that first sees the new library caps it.  It used to restore it
again at its own end, so the rest of the outer call (most of a width-20 hysteresis run) factored
its matrices on the default two threads: twice the CPU for the same wall time, and results no
longer independent of the caller's BLAS threads.  Checked in a fresh interpreter (scipy must not
be loaded yet) with BLAS at its default thread count.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy  # noqa: F401  (its OpenBLAS is loaded before the capped region)
    from threadpoolctl import threadpool_info
    from ngf_spectral.blas import blas_capped
    assert "scipy" not in sys.modules, "scipy must be loaded inside the capped region"

    def threads():
        return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    @blas_capped
    def nested():
        return threads()

    @blas_capped
    def outer():
        import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS)
        first = nested()     # the nested call that finds the new library
        later = threads()    # after it returned, still inside the outer call
        return first, later, nested()

    before = threads()
    first, later, again = outer()
    print(json.dumps(dict(before=before, first=first, later=later, again=again, after=threads())))
""")


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="BLAS's default is one thread here: nothing to cap")
def test_a_blas_loaded_inside_the_capped_region_stays_capped_until_the_outermost_call_ends() -> None:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "NGF_SPECTRAL_BLAS_THREADS")}
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    numpy_lib = set(seen["before"])
    scipy_lib = set(seen["after"]) - numpy_lib
    assert len(numpy_lib) == 1 and len(scipy_lib) == 1, seen  # two OpenBLAS builds, as shipped
    assert seen["before"][next(iter(numpy_lib))] > 1, seen   # the default: more than the cap
    for when in ("first", "later", "again"):
        assert set(seen[when]) == numpy_lib | scipy_lib and set(seen[when].values()) == {1}, (when, seen)
    # restored when the outermost call returned: numpy's as it was, scipy's at its own default
    assert seen["after"][next(iter(numpy_lib))] == seen["before"][next(iter(numpy_lib))], seen
    assert seen["after"][next(iter(scipy_lib))] > 1, seen
