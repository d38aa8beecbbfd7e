"""Shared test configuration: the hypothesis profiles.

Two profiles are registered here:

``ci`` (the default)
    Few, derandomised examples and no deadline, so that the whole suite stays
    fast and reproducible on shared CI machines (the fuzz tests run about 200
    examples, some 400 calls, in a few seconds).
``deep``
    Many random examples (thousands across the fuzz tests), shrinking on, for
    local hunting: ``HYPOTHESIS_PROFILE=deep python -m pytest tests/test_fuzz.py``.

Tests that fix ``max_examples`` themselves keep their own budget; tests that
leave it to the profile scale with it.  The fuzz tests record how many inputs
they tried; the count is printed in the terminal summary.
"""

from __future__ import annotations

import gc
import os

# The toolkit's linear algebra is many small dense solves; with OpenBLAS's
# threads on a shared 2-core machine they ran 5-50x slower (measured), so the
# suite uses one thread unless told otherwise. Must precede numpy's import.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

# The cyclic garbage collector, tuned for a test process (issue 23): with numpy, scipy, sympy,
# matplotlib and the package loaded, a process holds ~210 000 long-lived objects the collector tracks, and
# CPython 3.11's default thresholds (700, 10, 10) traverse them again and again while the
# tests (SymPy above all) allocate: measured on the notebook and symbolic tests, 10 % of their
# CPU, and 1.9 of the 8 s a process spends collecting the suite.  A larger first threshold
# collects young cycles less often (collection is the same, later); what exists once the tests
# are collected (modules, fixtures' code, the items) is frozen out of every later pass
# (pytest_collection_finish).  Subprocesses the tests start keep the defaults.
gc.set_threshold(100_000, 50, 100)

import mpmath  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, Phase, settings  # noqa: E402  (imported under the threshold above)

settings.register_profile(
    "ci",
    max_examples=4,
    deadline=None,
    derandomize=True,
    print_blob=False,
    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target],
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "deep",
    max_examples=400,
    deadline=None,
    derandomize=False,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


#: The order the test files run in, ahead of the others (issue 23).  pytest-xdist's worksteal
#: scheduling (pyproject.toml) gives each worker half of the collection, in order, and an idle
#: worker takes half of the other's queue from its end; so the front of the order runs on one
#: worker, in this order, and the end is what gets shared out.  First the notebooks, with the
#: files whose cached derivations and branches they compute too (the velocity-weakening and
#: surface-wave SymPy checks, 4.3 and 4.6 s in notebooks 05 and 07, the equation checks of 01/02,
#: the H_stop folds of 05): on one worker each is computed once, not once per worker; then the
#: longest files (measured: ~40% of the suite's time), so that the cheap ones are what is left
#: at the end and no multi-second test runs alone on one worker after the other has finished.
#: Files not listed keep their order, after these.
FRONT = ("test_notebooks.py", "test_velocity_weakening.py", "test_surface_waves_symbolic.py", "test_symbolic.py",
         "test_hysteresis.py", "test_asymptotics.py", "test_wellposedness.py",
         "test_fuzz.py", "test_weakening_branch.py", "test_surface_waves.py", "test_hysteresis_loop.py",
         "test_figures.py", "test_incline.py")


def pytest_collection_modifyitems(session, config, items) -> None:  # noqa: ARG001
    """Collected items reordered: :data:`FRONT`'s files first (a stable sort: each file's tests
    stay together and in order, so module-scoped fixtures are still built once)."""
    rank = {name: i for i, name in enumerate(FRONT)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(autouse=True)
def _mpmath_precision_restored():
    """mpmath's global precision put back after every test: several tests and notebooks set
    ``mp.dps`` for their references, and a later test on the same worker must not inherit it."""
    dps = mpmath.mp.dps
    yield
    mpmath.mp.dps = dps


def pytest_collection_finish(session) -> None:  # noqa: ARG001
    """Everything alive after collection moved to the collector's permanent generation."""
    gc.collect()
    gc.freeze()


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:  # noqa: ARG001
    """Print the fuzz statistics collected by ``tests/test_fuzz.py``, if it ran."""
    stats = getattr(config, "ngf_fuzz_stats", None)
    if not stats:
        return
    total = sum(sum(outcomes.values()) for outcomes in stats.values())
    terminalreporter.section(f"fuzz: {total} inputs tried (hypothesis profile {_profile()!r})")
    for target, outcomes in sorted(stats.items()):
        parts = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
        terminalreporter.write_line(f"{target:28s} {sum(outcomes.values()):6d}  ({parts})")


def _profile() -> str:
    # the profile in force (``--hypothesis-profile`` loads one after this file's HYPOTHESIS_PROFILE)
    return settings.get_current_profile_name()
