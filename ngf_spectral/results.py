"""What every result object promises: it is immutable in fact, not only in name.

Results are frozen dataclasses, but a frozen dataclass still hands out
writable NumPy arrays, lists and dicts: ``flow.g[0] = 123`` would write into
the state that a later stability analysis linearises about.  Deriving from
:class:`FrozenResult` makes every field deeply read-only when the result is
built: arrays become read-only views (also of the arrays inside lists and
mappings), lists become tuples, dicts become read-only mappings.  Nothing is
copied, so building a result stays free; the solver that made the arrays
never writes them again after handing them out.

Every top-level result also derives from :class:`Result`, which states the one
report all results carry (see :data:`ERROR_ESTIMATE_MEANING`): ``N``,
``converged``, ``message`` and ``error_estimate``, summarised by
:meth:`Result.report`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["FrozenResult", "Result", "Report", "ERROR_ESTIMATE_MEANING", "report_of", "dataclass_parts", "readonly", "deep_readonly", "relative_error"]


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

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """``(parameters, scalars, profile columns)``: what :func:`ngf_spectral.io.export.to_record`
        writes of this result (:func:`dataclass_parts`; a result type with a layout of its
        own overrides it)."""
        return dataclass_parts(self)


def dataclass_parts(obj: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """The generic record split of a dataclass instance: the scalar fields (and plain lists of
    numbers) as scalars, the largest group of equal-length 1-D numeric arrays as the profile
    columns (other arrays go with the scalars); nested results, meshes and mappings are left out."""
    scalars: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if f.name == "version":
            continue
        if isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "biuf":
            arrays[f.name] = v
        elif not isinstance(v, Mapping) and _plain(v):  # mappings (tables of curves) stay out
            scalars[f.name] = v
    sizes = [a.size for a in arrays.values()]
    size = max(set(sizes), key=lambda n: (sizes.count(n), n)) if sizes else 0
    profiles = {k: a for k, a in arrays.items() if a.size == size}
    scalars.update({k: a for k, a in arrays.items() if a.size != size})
    return {}, scalars, profiles


def _plain(v: Any) -> bool:
    """A value a record can hold as it is: numbers, strings, None, and arrays, lists or
    mappings of them (not results, meshes or functions)."""
    if v is None or isinstance(v, bool | int | float | complex | str | np.number | np.bool_):
        return True
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "biufcUS"
    if isinstance(v, list | tuple):
        return all(_plain(x) for x in v)
    if isinstance(v, Mapping):
        return all(isinstance(k, str | int | float) and _plain(x) for k, x in v.items())
    return False


#: The one meaning of ``error_estimate`` on every result of the toolkit.
ERROR_ESTIMATE_MEANING = (
    "estimated relative error |dq|/|q| of the result's headline quantity q (each class names q); "
    "for an array of q, one estimate per element; for a profile q(z), relative to max |q|; "
    "0 where q is exact (Fr(R = 1) = 0 of Eq. 18, H_stop = inf below theta_1)"
)


def relative_error(absolute: Any, value: Any) -> Any:
    """``|absolute| / |value|`` elementwise, the one conversion to the meaning of ``error_estimate``.

    An exact value (``absolute == 0``) has relative error 0, also when the value is 0 or
    infinite; a nonzero error on a zero value is infinite (nothing of it is known
    relatively).  Scalars give a float, arrays an array.
    """
    a = np.abs(np.asarray(absolute, dtype=float))
    v = np.abs(np.asarray(value, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(a == 0.0, 0.0, np.where(v == 0.0, np.inf, a / np.where(v == 0.0, 1.0, v)))
    rel = np.where(np.isnan(rel), np.inf, rel)  # inf/inf: an infinite error says nothing either
    return float(rel) if rel.ndim == 0 else rel


@dataclass(frozen=True)
class Report:
    """The common report of a result, reduced to scalars.

    Attributes
    ----------
    N : int
        Largest polynomial degree (or number of unknowns) behind the result; 0 when
        it came from a closed form.
    converged : bool
        Every solve behind the result met its tolerance.
    message : str
        What was done, or why it did not converge.
    error_estimate : float
        Largest estimated relative error of the headline quantity (see
        :data:`ERROR_ESTIMATE_MEANING`).
    """

    N: int
    converged: bool
    message: str
    error_estimate: float


class Result(FrozenResult):
    """Mixin for top-level results: deeply read-only, and carrying the one report.

    Every subclass has the attributes (fields or properties)

    - ``N`` : int, or an int array aligned with an array result -- the resolution used;
    - ``converged`` : bool -- every solve behind the result met its tolerance;
    - ``message`` : str -- what was done, or what failed;
    - ``error_estimate`` : float, or an array aligned with an array result -- the
      estimated *relative* error of the headline quantity (:data:`ERROR_ESTIMATE_MEANING`).

    ``tests/test_result_contract.py`` checks that every result type has them.
    """

    def report(self) -> Report:
        """The four report fields reduced to scalars (largest N, largest error)."""
        return report_of(self)


def report_of(result: Any) -> Report:
    """The :class:`Report` of anything carrying the four report attributes (a :class:`Result`,
    a continuation branch, a mapping with those keys, an exported record).

    NaN errors (a quantity that does not exist, e.g. the flowing rate below H_stop) are
    left out of the maximum.
    """
    if isinstance(result, Mapping) and isinstance(result.get("report"), Mapping):
        result = result["report"]  # an exported record carries its report under "report"
    get = result.__getitem__ if isinstance(result, Mapping) else (lambda k: getattr(result, k))
    n = np.asarray(get("N"), dtype=float)
    err = np.atleast_1d(np.asarray(get("error_estimate"), dtype=float))
    err = err[~np.isnan(err)]
    return Report(N=int(np.nanmax(n)) if n.size else 0, converged=bool(get("converged")),
                  message=str(get("message")), error_estimate=float(err.max()) if err.size else 0.0)
