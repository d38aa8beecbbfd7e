"""What every result object promises: it is immutable in fact, not only in name.

Results are frozen dataclasses, but a frozen dataclass still hands out
writable NumPy arrays, lists and dicts: ``flow.g[0] = 123`` would write into
the state that a later stability analysis linearises about.  Deriving from
:class:`FrozenResult` makes every field deeply read-only when the result is
built: arrays become read-only views (also of the arrays inside lists and
mappings), lists become tuples, dicts become read-only mappings.  Nothing is
copied, so building a result stays free; the solver that made the arrays
never writes them again after handing them out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["FrozenResult", "readonly", "deep_readonly"]


def readonly(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (the array itself if it is read-only already)."""
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


def deep_readonly(value: Any) -> Any:
    """``value`` with every array read-only, lists as tuples and dicts as read-only mappings."""
    if isinstance(value, np.ndarray):
        return readonly(value)
    if isinstance(value, list | tuple) and not hasattr(value, "_fields"):  # named tuples keep their type
        return tuple(deep_readonly(v) for v in value)
    if isinstance(value, dict | MappingProxyType):
        return MappingProxyType({k: deep_readonly(v) for k, v in value.items()})
    if isinstance(value, Mapping):
        return value
    return value


class FrozenResult:
    """Mixin for frozen result dataclasses: every field deeply read-only (see the module docstring).

    A subclass with a ``__post_init__`` of its own calls ``super().__post_init__()`` last.
    """

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            frozen = deep_readonly(value)
            if frozen is not value:
                object.__setattr__(self, f.name, frozen)
