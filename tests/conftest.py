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

import os

# The toolkit's linear algebra is many small dense solves; with OpenBLAS's
# threads on a shared 2-core machine they ran 5-50x slower (measured), so the
# suite uses one thread unless told otherwise. Must precede numpy's import.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from hypothesis import HealthCheck, Phase, settings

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


#: The test files whose tests are the longest (measured, issue 23: ~40% of the suite's time), run
#: first: pytest-xdist hands out tests in collection order and never moves a handed-out test, so a
#: multi-second test collected last kept one worker busy after the other had finished.  Files not
#: listed keep their order, after these.
LONGEST_FIRST = ("test_notebooks.py", "test_hysteresis.py", "test_fuzz.py", "test_weakening_branch.py",
                 "test_surface_waves.py", "test_hysteresis_loop.py", "test_figures.py", "test_incline.py")


def pytest_collection_modifyitems(session, config, items) -> None:  # noqa: ARG001
    """Collected items reordered: :data:`LONGEST_FIRST`'s files first (a stable sort: each file's
    tests stay together and in order, so module-scoped fixtures are still built once)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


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
    return os.environ.get("HYPOTHESIS_PROFILE", "ci")
