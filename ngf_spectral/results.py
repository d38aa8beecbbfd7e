"""What every result object promises: it is immutable in fact, not only in name.

Results are frozen dataclasses, but a frozen dataclass still hands out
writable NumPy arrays, lists and dicts: ``flow.g[0] = 123`` would write into
the state that a later stability analysis linearises about.  Deriving from
:class:`FrozenResult` makes every field deeply read-only when the result is
built: arrays become read-only views (also of the arrays inside lists and
mappings), lists become tuples, dicts become read-only mappings.  Nothing is
copied, so building a result stays free; the solver that made the arrays
never writes them again after handing them out.

Every top-level result also derives from :class:`Result`, which declares the one
report all results carry (see :data:`ERROR_ESTIMATE_MEANING`): ``N``,
``converged``, ``message`` and ``error_estimate`` (keyword-only fields, declared
there and nowhere else), summarised by :meth:`Result.report`.  The base also gives
every result

- a short repr (the report, the scalars, the shapes of the arrays, the names of the
  parts: a few lines, not kilobytes of numbers);
- value equality (:func:`values_equal`): same type, every field equal by value, arrays
  by shape and element with NaN equal to NaN (a quantity that does not exist, such as
  Fr below H_stop, is the same answer twice); results are therefore unhashable;
- pickling and deep copies that keep the result read-only (``__getstate__`` /
  ``__setstate__``; NumPy unpickles arrays writeable, and a read-only mapping cannot be
  pickled at all), so a result can come back from a process pool or a dask worker.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

__all__ = ["FrozenResult", "Result", "ReadOnlyAttributes", "Report", "REPORT_FIELDS", "ERROR_ESTIMATE_MEANING", "report_of",
           "dataclass_parts", "readonly", "deep_readonly", "thawed", "values_equal", "summary", "relative_error",
           "UNSET"]

#: The report every :class:`Result` carries, in this order.
REPORT_FIELDS = ("N", "converged", "message", "error_estimate")


def readonly(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (the array itself if it is read-only already)."""
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


#: Types :func:`deep_readonly` returns as they are (immutable, nothing inside to freeze): checked
#: first by exact type, since most fields of a result are such scalars (issue 23: the walk over
#: every field of every result was ~14 % of a small solve).
_IMMUTABLE_SCALARS: frozenset[type] = frozenset({float, int, bool, str, complex, type(None), np.float64, np.int64, np.bool_})


#: What :func:`deep_readonly` looks inside (anything else it returns as it is).
_CONTAINER_KINDS = (np.ndarray, list, tuple, dict, MappingProxyType)
#: Field types :meth:`FrozenResult.__post_init__` passes over by type, without a call: the immutable
#: scalars, and the types met that are none of the containers (a problem, a mesh, a nested result,
#: added as met).
_PASSED_KINDS: set[type] = set(_IMMUTABLE_SCALARS)


def deep_readonly(value: Any) -> Any:
    """``value`` with every array read-only, lists as tuples and dicts as read-only mappings."""
    kind = type(value)
    if kind in _IMMUTABLE_SCALARS:
        return value
    if isinstance(value, np.ndarray):
        return readonly(value)
    if (kind is list or kind is tuple) and all(type(v) in _IMMUTABLE_SCALARS for v in value):
        return value if kind is tuple else tuple(value)  # a history of numbers: nothing inside to freeze
    if (kind is list or kind is tuple) and all(type(v) is tuple and all(type(w) in _IMMUTABLE_SCALARS for w in v)
                                               for v in value):
        return value if kind is tuple else tuple(value)  # records of numbers (a resolution history)
    if isinstance(value, list | tuple) and not hasattr(value, "_fields"):  # named tuples keep their type
        items = tuple(deep_readonly(v) for v in value)
        # a tuple frozen already (a field of a result being replaced) is kept, not rebuilt
        if kind is tuple and all(a is b for a, b in zip(items, value, strict=True)):
            return value
        return items
    if isinstance(value, dict | MappingProxyType):
        return MappingProxyType({k: deep_readonly(v) for k, v in value.items()})
    return value  # anything else (a result, a mesh, a problem) freezes itself


def thawed(value: Any) -> Any:
    """``value`` with the read-only mappings of :func:`deep_readonly` as dicts again (the
    picklable form; :func:`deep_readonly` undoes it).  Arrays and tuples stay as they are."""
    if isinstance(value, MappingProxyType):
        return {k: thawed(v) for k, v in value.items()}
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(thawed(v) for v in value)
    return value


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _field_names(cls: type) -> tuple[str, ...]:
    """The dataclass field names of ``cls``, once per class (``dataclasses.fields`` builds a
    tuple of Field objects on every call)."""
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
    return names


class FrozenResult:
    """Mixin for frozen result dataclasses (declared ``@dataclass(frozen=True, eq=False)``): every
    field deeply read-only (see the module docstring), also after pickling and deep copying, and
    ``==`` by value (:func:`values_equal`).

    A subclass with a ``__post_init__`` of its own calls ``super().__post_init__()`` last.
    """

    def __post_init__(self) -> None:
        fields_now = self.__dict__  # (the fields of a dataclass without slots, read without getattr)
        names = _field_names(type(self))
        try:
            # the fields that may need freezing, in one pass over the names: most are scalars or
            # parts that freeze themselves, passed over by type (issue 23: this loop, one call per
            # field, was ~5 us of every result built in a 0.4 ms solve)
            pending = [name for name in names if type(fields_now[name]) not in _PASSED_KINDS]
        except KeyError:  # a field a subclass has not set (init=False): getattr's own error, or its value
            pending = [name for name in names if type(getattr(self, name)) not in _PASSED_KINDS]
        for name in pending:
            value = fields_now[name] if name in fields_now else getattr(self, name)
            kind = type(value)
            if kind is np.ndarray:  # the most common: deep_readonly's readonly, inline
                if value.flags.writeable:
                    view = value.view()
                    view.flags.writeable = False
                    object.__setattr__(self, name, view)
                continue
            if not issubclass(kind, _CONTAINER_KINDS):
                _PASSED_KINDS.add(kind)  # deep_readonly returns it as it is (it freezes itself)
                continue
            frozen = deep_readonly(value)
            if frozen is not value:
                object.__setattr__(self, name, frozen)

    # pickle and copy.deepcopy go through these two: a read-only mapping cannot be pickled, and
    # NumPy unpickles (and deep-copies) every array writeable, so the state is thawed on the way
    # out and frozen again on the way in.
    def __getstate__(self) -> dict[str, Any]:
        return {f.name: thawed(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def __setstate__(self, state: Mapping[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, deep_readonly(value))

    # value equality (:func:`values_equal`); a subclass is declared with eq=False to keep it
    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return values_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # value equality over arrays: not hashable

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """``(parameters, scalars, profile columns)``: what :func:`ngf_spectral.io.export.to_record`
        writes of this result (:func:`dataclass_parts`; a result type with a layout of its
        own overrides it)."""
        return dataclass_parts(self)


class ReadOnlyAttributes:
    """Mixin for the plain (non-dataclass) objects a result holds -- a mesh, its grid, its basis:
    the constructor sets the attributes through :meth:`_set_attributes`, and assignment is refused
    afterwards, so that ``flow.state.mesh.N = 3`` cannot contradict the state built on it.
    Cached properties (caches, written to ``__dict__`` directly) are unaffected; a pickled or
    copied one keeps its arrays read-only."""

    def _set_attributes(self, **values: Any) -> None:
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"a {type(self).__name__} is read-only: cannot set {name!r} (build another one)")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a {type(self).__name__} is read-only: cannot delete {name!r}")

    def __setstate__(self, state: Mapping[str, Any]) -> None:
        # pickle and deepcopy restore the attributes here; NumPy hands the arrays back writable
        self._set_attributes(**{k: readonly(v) if isinstance(v, np.ndarray) else v for k, v in state.items()})


def dataclass_parts(obj: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """The generic record split of a dataclass instance: the scalar fields (and plain lists of
    numbers) as scalars, the largest group of equal-length 1-D numeric arrays as the profile
    columns (other arrays go with the scalars); nested results, meshes and mappings are left out."""
    scalars: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    for name in _record_field_names(obj):
        v = getattr(obj, name)
        if name == "version":
            continue
        if isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "biuf":
            arrays[name] = v
        elif not isinstance(v, Mapping) and _plain(v):  # mappings (tables of curves) stay out
            scalars[name] = v
    sizes = [a.size for a in arrays.values()]
    size = max(set(sizes), key=lambda n: (sizes.count(n), n)) if sizes else 0
    profiles = {k: a for k, a in arrays.items() if a.size == size}
    scalars.update({k: a for k, a in arrays.items() if a.size != size})
    return {}, scalars, profiles


def _record_field_names(obj: Any) -> list[str]:
    """The fields a record lists, in order: a :class:`Result`'s own fields, with the report
    fields its type names in ``record_report`` inserted where that says (the records keep the
    layout they had when the report fields were declared class by class); other dataclasses:
    all fields."""
    names = [f.name for f in dataclasses.fields(obj)]
    if not isinstance(obj, Result):
        return names
    own = [n for n in names if n not in REPORT_FIELDS and n != "status"]
    for name, after in type(obj).record_report.items():
        own.insert(own.index(after) + 1 if after else 0, name)
    return own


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


class _Unset:
    """The default of a report field: "not given" (a result type derives it, or it is missing)."""

    def __repr__(self) -> str:
        return "<unset>"

    def __reduce__(self) -> str:
        return "UNSET"


#: Marks a report field the constructor was not given.
UNSET: Any = _Unset()


@dataclass(frozen=True, kw_only=True, repr=False, eq=False)
class Result(FrozenResult):
    """Base of every top-level result: deeply read-only, and carrying the one report.

    The report fields are declared here, once, as keyword-only fields:

    - ``N`` : int, or an int array aligned with an array result -- the resolution used
      (0 for a closed form);
    - ``converged`` : bool -- every solve behind the result met its tolerance;
    - ``message`` : str -- what was done, or what failed;
    - ``error_estimate`` : float, or an array aligned with an array result -- the
      estimated *relative* error of the headline quantity (:data:`ERROR_ESTIMATE_MEANING`);
    - ``status`` : str or None -- optional short outcome tag (e.g. ``"at_rest"``) for code
      that branches on the outcome; None when ``converged`` and ``message`` say it all.

    A result type whose report follows from its other fields (a message written from them, the
    worst error of its parts) computes those in :meth:`_derive_report`; they are recomputed on
    every construction, ``dataclasses.replace`` included, so they cannot go stale.  A report
    field neither given nor derived is an error (``TypeError``).

    A subclass is declared ``@dataclass(frozen=True, repr=False, eq=False)`` so that it keeps
    the base's repr and value equality; ``tests/test_result_contract.py`` checks that every
    result type does, pickles, deep-copies and stays read-only.
    """

    N: Any = UNSET
    converged: bool = UNSET
    message: str = UNSET
    error_estimate: Any = UNSET
    status: str | None = None

    #: The report fields a type's record lists among its scalars, each after the named field
    #: (None: first): the layout the records had before the report was declared here.
    record_report: ClassVar[Mapping[str, str | None]] = MappingProxyType({})
    #: Values of report fields a type lets its constructor leave out (e.g. ``N = 0`` for a closed form).
    report_defaults: ClassVar[Mapping[str, Any]] = MappingProxyType({})

    def __post_init__(self) -> None:
        fields_now = self.__dict__  # (a dataclass without slots: its fields, read and set here directly)
        for name, value in self.report_defaults.items():
            if fields_now[name] is UNSET:
                fields_now[name] = value
        fields_now.update(self._derive_report())
        if (fields_now["N"] is UNSET or fields_now["converged"] is UNSET or fields_now["message"] is UNSET
                or fields_now["error_estimate"] is UNSET):
            missing = [n for n in REPORT_FIELDS if fields_now[n] is UNSET]
            raise TypeError(f"{type(self).__name__} needs the report field(s) {', '.join(missing)}")
        super().__post_init__()

    def _derive_report(self) -> dict[str, Any]:
        """The report fields this type computes from its other fields (none by default)."""
        return {}

    def report(self) -> Report:
        """The four report fields reduced to scalars (largest N, largest error)."""
        return report_of(self)

    def __repr__(self) -> str:
        return summary(self)


_WIDTH = 100  # characters per line of a repr
_REPR_CHARS = 1000  # the most a repr prints


def _short(value: Any, width: int = 40) -> str:
    """One scalar, briefly: floats to 6 significant digits, long strings cut."""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, np.integer):
        return str(int(value))
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _described(value: Any) -> tuple[str, str]:
    """``(kind, text)`` of one field for the repr: a scalar's value, an array's shape, a part's type."""
    if value is None or isinstance(value, bool | int | float | complex | str | np.number | np.bool_):
        return "scalar", _short(value)
    if isinstance(value, np.ndarray):
        if value.size == 1 and value.ndim == 0:
            return "scalar", _short(value.item())
        return "array", f"{value.dtype}{list(value.shape)}"
    if isinstance(value, tuple | list) and len(value) <= 4 and all(
            isinstance(v, bool | int | float | str | np.number) for v in value):
        return "scalar", "(" + ", ".join(_short(v, 20) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, tuple | list):
        kinds = sorted({type(v).__name__ for v in value})
        return "part", f"{type(value).__name__} of {len(value)} {'/'.join(kinds[:2])}"
    if isinstance(value, Mapping):
        return "part", f"mapping of {len(value)}"
    return "part", type(value).__name__


def _wrapped(label: str, items: list[str], lines: int) -> list[str]:
    """``items`` after ``label`` on at most ``lines`` lines of the repr width ("..." when cut)."""
    out: list[str] = []
    line = f"  {label}: "
    for i, item in enumerate(items):
        piece = item + (", " if i < len(items) - 1 else "")
        if len(line) + len(piece) > _WIDTH and line.strip() != f"{label}:":
            if len(out) == lines - 1:
                out.append(line + f"... ({len(items) - i} more)")
                return out
            out.append(line.rstrip())
            line = "    "
        line += piece
    out.append(line.rstrip(", "))
    return out


def _report_text(value: Any, name: str) -> str:
    """A report field for the first line of a repr: an array one by its worst entry."""
    if isinstance(value, np.ndarray) and value.size != 1:
        if value.size == 0:
            return f"{name}=[]"
        worst = np.nanmax(value) if np.issubdtype(value.dtype, np.number) and not np.all(np.isnan(value)) else value.flat[0]
        return f"{name}={_short(worst)} (max of {list(value.shape)})"
    if isinstance(value, tuple) and value and all(isinstance(v, float | int) for v in value):
        return f"{name}={_short(max(value))} (max of {len(value)})"
    return f"{name}={_short(value)}"


def summary(result: Result) -> str:
    """The repr of every result: the report on the first lines, then the scalars, the array
    shapes and the names of the parts; at most 10 lines and 1000 characters."""
    head = ", ".join(_report_text(getattr(result, n), n) for n in ("converged", "N", "error_estimate"))
    lines = [f"{type(result).__name__}({head}"]
    if result.status is not None:
        lines[0] += f", status={result.status!r}"
    message = str(result.message)
    lines.append("  message: " + (message if len(message) <= 2 * _WIDTH else message[: 2 * _WIDTH - 3] + "..."))
    groups: dict[str, list[str]] = {"scalar": [], "array": [], "part": []}
    for f in dataclasses.fields(result):
        if f.name in REPORT_FIELDS or f.name in ("status", "version"):
            continue
        kind, text = _described(getattr(result, f.name))
        groups[kind].append(f"{f.name}={text}" if kind == "scalar" else f"{f.name} {text}")
    for kind, label, n in (("scalar", "scalars", 3), ("array", "arrays", 2), ("part", "parts", 2)):
        if groups[kind]:
            lines += _wrapped(label, groups[kind], n)
    text = "\n".join(lines) + ")"
    return text if len(text) <= _REPR_CHARS else text[: _REPR_CHARS - 4] + "...)"


def _cached_names(cls: type) -> frozenset[str]:
    """Names of the cached properties of ``cls`` (caches, not state: left out of equality)."""
    return frozenset(n for c in cls.__mro__ for n, v in vars(c).items() if isinstance(v, functools.cached_property))


def values_equal(a: Any, b: Any) -> bool:
    """Value equality of results and what they hold (the ``==`` of every :class:`Result`).

    Dataclasses (results, their parts, problems) are equal when of the same type with equal
    fields; arrays when of the same shape with equal elements, NaN equal to NaN; floats the
    same way (NaN marks a quantity that does not exist, e.g. Fr below H_stop); sequences and
    mappings element by element; an object without an ``==`` of its own (a mesh) by its
    attributes, cached properties left out; anything else by its ``==``.
    """
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape:
            return False
        if a.dtype.kind in "fc" and b.dtype.kind in "fc":
            return bool(np.array_equal(a, b, equal_nan=True))
        if a.dtype.kind == "O" or b.dtype.kind == "O":
            return all(values_equal(x, y) for x, y in zip(a.flat, b.flat, strict=True))
        return bool(np.array_equal(a, b))
    if isinstance(a, float | np.floating) and isinstance(b, float | np.floating):
        return bool(a == b) or (math.isnan(a) and math.isnan(b))
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(values_equal(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, Mapping):
        return (isinstance(b, Mapping) and set(a.keys()) == set(b.keys())
                and all(values_equal(a[k], b[k]) for k in a))
    if isinstance(a, tuple | list):
        return (isinstance(b, tuple | list) and len(a) == len(b)
                and all(values_equal(x, y) for x, y in zip(a, b, strict=True)))
    if type(a).__eq__ is object.__eq__ and hasattr(a, "__dict__"):
        if type(a) is not type(b):
            return False
        skip = _cached_names(type(a))
        mine = {k: v for k, v in vars(a).items() if k not in skip}
        theirs = {k: v for k, v in vars(b).items() if k not in skip}
        return values_equal(mine, theirs)
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # an == that returns an array, or refuses
        return False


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
