"""Results are immutable in fact: no array handed out is writable, lists are tuples.

The motivating bug: ``flow.g[0] = 123`` used to write into ``flow.state.u``,
silently corrupting the state that ``spectrum(problem, flow.state)`` linearises about.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pytest

from ngf_spectral import (
    GLASS_BEADS,
    JopRheology,
    froude_curve,
    incline_problem,
    solve_incline,
    spectrum,
)
from ngf_spectral.results import FrozenResult, deep_readonly


def reachable(obj: object, depth: int = 0):
    """Every ndarray, mapping and list reachable through dataclass fields, tuples and mappings
    (also used by tests/test_result_contract.py)."""
    if depth > 5:
        return
    if isinstance(obj, np.ndarray | Mapping | list):
        yield obj
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from reachable(getattr(obj, f.name), depth + 1)
    elif isinstance(obj, tuple | list):
        for v in obj:
            yield from reachable(v, depth + 1)
    elif isinstance(obj, Mapping):
        for v in obj.values():
            yield from reachable(v, depth + 1)


def _arrays(obj: object):
    return (p for p in reachable(obj) if isinstance(p, np.ndarray))


@pytest.fixture(scope="module")
def results() -> dict[str, object]:
    flow = solve_incline(GLASS_BEADS, 24.0, 10.0)
    static = solve_incline(GLASS_BEADS, 24.0, 2.0)
    return {
        "flow": flow,
        "static": static,
        "froude": froude_curve([1.5, 3.0]),
        "spectrum": spectrum(incline_problem(JopRheology(GLASS_BEADS), 24.0, 5.0), modes=3),
    }


@pytest.mark.parametrize("name", ["flow", "static", "froude", "spectrum"])
def test_no_handed_out_array_is_writable(results: dict[str, object], name: str) -> None:
    arrays = list(_arrays(results[name]))
    assert arrays, f"{name} hands out no arrays at all (the test would be empty)"
    for a in arrays:
        assert not a.flags.writeable
        if a.size:
            with pytest.raises(ValueError, match="read-only"):
                a.flat[0] = 123.0


def test_the_flowing_state_cannot_be_corrupted_through_the_profile(results: dict[str, object]) -> None:
    flow = results["flow"]
    with pytest.raises(ValueError, match="read-only"):
        flow.g[0] = 123.0  # type: ignore[attr-defined]
    # and the state it was computed from is the one a stability analysis uses
    sp = spectrum(flow.state.problem, flow.state, modes=1)  # type: ignore[attr-defined]
    assert sp.leading < 0


def test_histories_are_tuples(results: dict[str, object]) -> None:
    state = results["flow"].state  # type: ignore[attr-defined]
    report = state.newton
    assert isinstance(state.resolution_history, tuple)
    assert isinstance(report.step_history, tuple) and isinstance(report.damping_history, tuple)


def test_deep_readonly_leaves_the_caller_array_writable() -> None:
    a = np.arange(3.0)
    frozen = deep_readonly({"x": [a]})
    assert a.flags.writeable and not frozen["x"][0].flags.writeable
    with pytest.raises(TypeError):
        frozen["y"] = 1  # type: ignore[index]


def _all_subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out.append(sub)
        out.extend(_all_subclasses(sub))
    return out


def test_every_result_type_is_frozen() -> None:
    import importlib
    import pkgutil

    import ngf_spectral
    from ngf_spectral.results import Result

    # every module of the package imported, so that every result type is defined whatever ran
    # before (alone, this test found 37 classes: only those its own imports had loaded)
    for info in pkgutil.walk_packages(ngf_spectral.__path__, "ngf_spectral."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)

    classes = [c for c in _all_subclasses(FrozenResult) if c is not Result]
    assert len(classes) > 40
    for cls in classes:
        assert dataclasses.is_dataclass(cls), cls.__name__
        assert cls.__dataclass_params__.frozen, cls.__name__  # type: ignore[attr-defined]
