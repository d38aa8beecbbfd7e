"""Take-away results: every result object as a plain dict, JSON and CSV columns.

Three functions cover every result of the toolkit --
:class:`~ngf_spectral.analysis.incline.InclineFlow` (and lists of them, e.g. from
``incline_curve``), :class:`~ngf_spectral.analysis.incline.FroudeCurve`,
:class:`~ngf_spectral.solvers.eigen.Spectrum`, :class:`~ngf_spectral.solvers.bvp.SteadyState`,
:class:`~ngf_spectral.analysis.calibrate.CalibrationResult`,
:class:`~ngf_spectral.io.sweep.SweepResult`, and any other frozen result
dataclass (generic rule: scalars as fields, equal-length 1-D arrays as columns):

``to_record(result)`` (also ``to_dict``, its former name)
    A plain, JSON-safe dict in the one layout of :func:`make_record` (the CLI's
    JSON records use it too): ``kind`` (the class name), the scalar results,
    ``report`` (the common report: N, converged, message, relative error
    estimate), ``version`` (the toolkit version that produced the result),
    ``parameters`` (everything needed to recompute it that the result knows;
    pass ``parameters=`` -- a :class:`~ngf_spectral.model.rheology.Material`, a
    :class:`~ngf_spectral.model.rheology.Rheology` or a mapping -- to add what it
    does not, e.g. the material of an ``InclineFlow``), ``units``, and the
    profiles under ``profiles`` (lists).  Each result type says what goes where
    in its ``record_parts()``.
``to_json(result, path=None)``
    ``json.dumps`` of that dict (also written to ``path`` if given: a file
    path -- not a file descriptor, not a directory).
``to_csv(result, path_or_buffer)``
    The profiles as columns (``z, g, shear_rate, velocity`` for a flow; ``R,
    Fr, ...`` for a Froude curve; one row per point for sweeps and
    calibrations): the header row first, then ``# key: value`` comment lines
    holding ``kind``, ``version``, the parameters and the scalar results,
    then the rows.  Read it back with ``pandas.read_csv(path, comment="#")``,
    or -- numeric columns only -- ``numpy.genfromtxt(path, delimiter=",",
    names=True)``; text cells containing a comma, a quote or a ``#`` (sweep
    error messages, file names) are quoted, which the csv module and pandas
    understand and numpy does not.
    ``metadata=False`` omits the comment lines.

Files are written atomically (:func:`atomic_open`): to a temporary file in
the same directory, renamed over ``path`` only once complete, so that an
interrupted run never leaves a half-written file where a good one was.

JSON has no infinity or NaN: ``inf`` is written as the string ``"inf"`` (the
CLI's convention, e.g. H_stop at or below theta_1) and NaN as ``null``.  Units
are those of the toolkit (lengths in d, g and shear rate in sqrt(G/d),
velocity in sqrt(G d), growth rates in 1/t0).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import secrets
import stat
from collections.abc import Iterator, Mapping, Sequence
from typing import IO, Any

import numpy as np

from ngf_spectral._version import __version__
from ngf_spectral.io.units import SI_UNITS
from ngf_spectral.model.rheology import (
    Material,
    Rheology,
    describe_rheology,
    rheology_from_description,
)
from ngf_spectral.results import Report, dataclass_parts

__all__ = ["to_record", "make_record", "to_dict", "to_json", "write_table", "write_record_csv", "column_units", "record_rows", "to_csv", "columns", "jsonable", "describe_material", "flat_row", "rows_to_columns",
           "UNITS", "atomic_open", "check_path", "rheology_from_record"]

#: Units of every quantity that appears in a record (exports and the CLI's JSON): the one table.
UNITS: dict[str, str] = {
    "theta_deg": "degrees", "H_over_d": "d", "z_top": "d", "hstop_over_d": "d", "hstop_eigen_over_d": "d",
    "z": "d", "g": "sqrt(G/d)", "shear_rate": "sqrt(G/d)", "velocity": "sqrt(G d)",
    "surface_velocity": "sqrt(G d)", "Fr": "1 (<v>/sqrt(G H))", "static_growth_rate": "1/t0",
    "growth_rates": "kappa/length^2 (1/t0 for incline problems)", "dg_dz": "sqrt(G/d)/d",
    "growth_rate_errors": "kappa/length^2 (1/t0 for incline problems)", "sigma": "1/t0",
    "sigma_error": "1/t0", "kx": "1/d", "R": "1 (H/H_stop)", "g_surface": "1 (Eq. 18 scaling)",
    "rho_s": "kg/m^3", "d": "m", "ell": "d",
    "onset_slope": "1 (dFr/dR at R = 1)", "onset_slope_H": "1/d (dFr/dH at H_stop)",
    "tall_layer_offset": "1 (c0 in Fr = beta R - c0 + ...)", "beta": "1", "beta_eff": "1",
    "hstart_over_d": "d", "hstart_error": "d", "hstop_error": "d", "theta_stop_inf_deg": "degrees",
    "theta_start_inf_deg": "degrees", "theta_maxwell_deg": "degrees", "delta_mu": "1",
    "width": "1 (I_w b/delta_mu)",
    "error_estimate": "1 (relative error of the headline quantity)",
    "error_estimates": "1 (relative error of the headline quantity)",
    "hstop_error_estimate": "1 (relative error of hstop_over_d)",
    "theta_stop_deg": "degrees", "tol": "1 (relative)", "mode": "1 (index, 1 = leading)",
    **SI_UNITS,
}

PathOrBuffer = str | os.PathLike[str] | IO[str]


# -- files ------------------------------------------------------------------------
def check_path(name: str, path: Any) -> str:
    """``path`` as a string if it names a file that can be written; else ValueError.

    An int is refused although ``open`` takes it as a file descriptor: ``to_json(r, 2)`` (a slip for
    ``indent=2``) would write to stderr and close it.
    """
    if isinstance(path, bool | int) or not isinstance(path, str | os.PathLike):
        hint = f" (did you mean indent={path}?)" if isinstance(path, int) and not isinstance(path, bool) else ""
        raise ValueError(f"{name} = {path!r} is not a file path: give a str or os.PathLike{hint}")
    text = os.fspath(path)
    if isinstance(text, bytes) or not text:
        raise ValueError(f"{name} = {path!r} is not a file path: give a non-empty str or os.PathLike")
    if os.path.isdir(text):
        raise ValueError(f"{name} = {text!r} is a directory: give a file name inside it")
    return text


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], *, name: str = "path") -> Iterator[IO[str]]:
    """Open ``path`` for writing text; the content appears at ``path`` only when the block ends
    without an exception (temporary file in the same directory + :func:`os.replace`).

    Raises ValueError for a path that is not a file path (see :func:`check_path`) and OSError when
    the directory cannot be written (it is not created).
    """
    target = check_path(name, path)
    if os.path.exists(target) and not stat.S_ISREG(os.stat(target).st_mode):
        # a device, a FIFO, /dev/stdout: there is no file to replace -- write through
        with open(target, "w", encoding="utf-8", newline="") as fh:
            yield fh
        return
    folder, base = os.path.split(os.path.abspath(target))
    tmp = os.path.join(folder, f".{base}.{secrets.token_hex(4)}.tmp")
    # os.open with mode 0o666 honours the umask, as open(path, "w") would for a new file
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with open(fd, "w", encoding="utf-8", newline="") as fh:
            yield fh
        if os.path.exists(target):
            with contextlib.suppress(OSError):  # keep the mode of the file it replaces
                os.chmod(tmp, os.stat(target).st_mode & 0o7777)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


# -- JSON safety ---------------------------------------------------------------
def jsonable(obj: Any) -> Any:
    """``obj`` with numpy types, tuples and non-finite floats made JSON-safe.

    ``inf`` -> ``"inf"``, ``-inf`` -> ``"-inf"``, NaN -> ``None``; numpy
    arrays -> (nested) lists; mappings -> dicts with string keys; results ->
    :func:`to_record`.
    """
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, np.ndarray):
        return [jsonable(x) for x in obj.tolist()] if obj.ndim else jsonable(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(x) for x in obj]
    if isinstance(obj, complex | np.complexfloating):
        return {"real": jsonable(obj.real), "imag": jsonable(obj.imag)}
    if isinstance(obj, Material | Rheology):
        return describe_material(obj)
    if _is_result(obj):
        return to_record(obj)
    return str(obj)


def describe_material(obj: Material | Rheology) -> dict[str, Any]:
    """The parameters of a material (and, for a rheology, its name and constants:
    :func:`~ngf_spectral.model.rheology.describe_rheology`, which refuses a user's class whose
    constants it cannot capture)."""
    if isinstance(obj, Rheology):
        return describe_rheology(obj)
    if isinstance(obj, Material):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    raise ValueError(f"expected a Material or a Rheology, got {obj!r}")


def rheology_from_record(record: Mapping[str, Any]) -> Rheology:
    """The rheology a record describes (the inverse of :func:`describe_material`).

    Takes ``record["parameters"]`` if present (the layout of :func:`to_record`),
    else the record itself; a user's rheology is imported from its
    ``rheology_class`` and rebuilt with its recorded constants -- a record without them is
    refused, never rebuilt with the class's defaults.
    """
    params = record.get("parameters", record)
    return rheology_from_description(params)


def _extra_parameters(parameters: Material | Rheology | Mapping[str, Any] | None) -> dict[str, Any]:
    if parameters is None:
        return {}
    if isinstance(parameters, Material | Rheology):
        return describe_material(parameters)
    if isinstance(parameters, Mapping):
        return {str(k): v for k, v in parameters.items()}
    raise ValueError(f"parameters must be a Material, a Rheology or a mapping, got {parameters!r}")


def _is_result(obj: Any) -> bool:
    return hasattr(obj, "record_parts") or dataclasses.is_dataclass(obj) and not isinstance(obj, type)


def _record_parts(result: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """A result's own split, or the generic one of any (user's) dataclass."""
    if hasattr(result, "record_parts"):
        return result.record_parts()  # type: ignore[no-any-return]
    return dataclass_parts(result)


# -- the one record layout -------------------------------------------------------------
def make_record(kind: str, results: Mapping[str, Any], parameters: Mapping[str, Any], *,
                report: Report | None = None, units: Mapping[str, str] | None = None,
                profiles: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One record in the toolkit's one layout (every export, JSON and CSV, the CLI's too).

    Keys, in order: ``kind``; the results (at the top level, where scripts read
    them); ``report`` (the common report, :class:`~ngf_spectral.results.Report`, when
    given); ``version``; ``parameters`` (the inputs); ``units`` (from :data:`UNITS`,
    for every key of the results, parameters and profiles that has one, then
    ``units``); ``profiles`` (equal-length columns, when given).  Not yet JSON-safe:
    :func:`jsonable` does that.
    """
    out: dict[str, Any] = {"kind": kind, **results}
    if report is not None:
        out["report"] = dataclasses.asdict(report)
    out["version"] = __version__
    out["parameters"] = dict(parameters)
    keys = [*results, *parameters, *(profiles or {})]
    unit_map = {k: UNITS[k] for k in keys if k in UNITS}
    unit_map.update(units or {})
    out["units"] = unit_map
    if profiles:
        out["profiles"] = {k: np.asarray(v) for k, v in profiles.items()}
    return out


def to_record(
    result: Any,
    *,
    profiles: bool = True,
    parameters: Material | Rheology | Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A plain, JSON-safe dict of ``result`` (the layout of :func:`make_record`).

    Parameters
    ----------
    result : result object, or a list of them
        Anything with ``record_parts()`` (every result of the toolkit).
    profiles : bool
        Include the profile columns (``profiles`` key); off gives the scalar summary.
    parameters : Material, Rheology or mapping, optional
        Inputs the result does not record itself (e.g. the material of an
        ``InclineFlow``), merged into ``parameters``.

    Raises
    ------
    ValueError
        ``result`` is not a result object.
    """
    extra = _extra_parameters(parameters)
    if isinstance(result, list | tuple):
        return {"kind": "list", "version": __version__,
                "items": [to_record(r, profiles=profiles, parameters=parameters) for r in result]}
    if not _is_result(result):
        raise ValueError(f"cannot export an object of type {type(result).__name__}")
    params, scalars, cols = _record_parts(result)
    report = result.report() if hasattr(result, "report") and callable(result.report) else None
    out = make_record(type(result).__name__, scalars, {**params, **extra}, report=report,
                      profiles=cols if profiles and cols else None)
    out["version"] = str(getattr(result, "version", __version__))
    return jsonable(out)


#: The former name of :func:`to_record`.
to_dict = to_record


def to_json(
    result: Any,
    path: str | os.PathLike[str] | None = None,
    *,
    profiles: bool = True,
    parameters: Material | Rheology | Mapping[str, Any] | None = None,
    indent: int | None = 2,
) -> str:
    """``to_record(result)`` as strict JSON (no NaN/Infinity tokens); also written to ``path``."""
    if path is not None:
        check_path("path", path)  # before the work, and never an int taken as a file descriptor
    text = json.dumps(to_record(result, profiles=profiles, parameters=parameters), indent=indent,
                      allow_nan=False)
    if path is not None:
        with atomic_open(path) as fh:
            fh.write(text + "\n")
    return text


def columns(result: Any, *, parameters: Material | Rheology | Mapping[str, Any] | None = None
            ) -> dict[str, np.ndarray]:
    """The CSV columns of ``result`` (equal-length arrays, in order).

    A list of results gives one row per result (its parameters and scalars).
    """
    if isinstance(result, list | tuple):
        rows = [flat_row(to_record(r, profiles=False, parameters=parameters)) for r in result]
        return rows_to_columns(rows)
    if not _is_result(result):
        raise ValueError(f"cannot export an object of type {type(result).__name__}")
    _, _, cols = _record_parts(result)
    return {k: np.asarray(v) for k, v in cols.items()}


def to_csv(
    result: Any,
    path_or_buffer: PathOrBuffer,
    *,
    parameters: Material | Rheology | Mapping[str, Any] | None = None,
    metadata: bool = True,
) -> None:
    """Write ``result``'s columns as CSV (header row, full precision), with
    ``# key: value`` metadata lines first unless ``metadata=False``.

    A list of InclineFlow becomes one row per flow (the scalar summary).
    """
    if not hasattr(path_or_buffer, "write"):
        check_path("path_or_buffer", path_or_buffer)
    cols = columns(result, parameters=parameters)
    if not cols:
        raise ValueError(f"{type(result).__name__} has no columns to write")
    meta: dict[str, Any] = {}
    if metadata:
        summary = to_record(result, profiles=False, parameters=parameters)
        if isinstance(result, list | tuple):
            summary = {"kind": f"list of {type(result[0]).__name__}" if result else "list",
                       "version": summary["version"]}
        meta = {k: v for k, v in flat_row(summary).items() if k not in cols}
        meta.update(column_units(cols))
    if hasattr(path_or_buffer, "write"):
        write_table(path_or_buffer, cols, meta)  # type: ignore[arg-type]
    else:
        with atomic_open(path_or_buffer, name="path_or_buffer") as fh:  # type: ignore[arg-type]
            write_table(fh, cols, meta)


def column_units(cols: Mapping[str, Any]) -> dict[str, str]:
    """``unit.COLUMN: unit`` metadata lines for the columns of a CSV that have a unit (:data:`UNITS`)."""
    return {f"unit.{k}": UNITS[k] for k in cols if k in UNITS}


def write_record_csv(fh: IO[str], record: Mapping[str, Any]) -> None:
    """A record's ``profiles`` as CSV columns, with its kind, scalars, version, parameters and the
    columns' units as ``# key: value`` lines (the CSV of every tabular CLI command)."""
    cols = {k: list(v) for k, v in jsonable(record.get("profiles") or {}).items()}
    meta = {k: v for k, v in flat_row({k: v for k, v in record.items() if k != "report"}).items() if k not in cols}
    meta.update({f"unit.{k}": u for k, u in (record.get("units") or {}).items() if k in cols})
    write_table(fh, cols, meta)


def write_table(fh: IO[str], columns: Mapping[str, Sequence[Any] | np.ndarray],
                metadata: Mapping[str, Any] | None = None) -> None:
    """The one CSV writer: the header row, then ``# key: value`` metadata lines, then the rows.

    The header comes first (``numpy.genfromtxt(names=True)`` takes the names from line
    1); the metadata are comment lines, skipped by numpy and by ``pandas.read_csv(...,
    comment="#")``.  Cells are RFC 4180: quoted when they hold a comma, a quote, a line
    break or surrounding blanks -- and also a ``#``, which pandas would otherwise take
    for the start of a comment and cut the row there.  Floats are written with ``repr``
    (full precision); a line break inside a metadata value becomes a blank, so that the
    comment stays one line.
    """
    names = list(columns)
    n = len(next(iter(columns.values()))) if names else 0
    fh.write(",".join(_field(k) for k in names) + "\n")
    for key, value in (metadata or {}).items():
        text = _cell(value).replace("\r\n", " ").replace("\n", " ").replace("\r", " ")
        fh.write(f"# {key}: {text}\n")
    for i in range(n):
        fh.write(",".join(_field(_cell(columns[k][i])) for k in names) + "\n")


def _field(text: str) -> str:
    """One CSV field: quoted (with doubled quotes) when plain text would be misread."""
    if any(c in text for c in ',"\r\n#') or text != text.strip():
        return '"' + text.replace('"', '""') + '"'
    return text


def _cell(v: Any) -> str:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return repr(v)
    if v is None:
        return ""
    if isinstance(v, list | dict):
        return json.dumps(v)
    return str(v)


def flat_row(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested dicts (``parameters``, ``units`` skipped) into one level."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if k in ("profiles", "units"):
            continue
        if isinstance(v, Mapping):
            out.update(flat_row(v, "" if k == "parameters" else f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def record_rows(record: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of a tabular record (the CLI's ``hstop``, ``thetastop``, ``froude``, ``growth``,
    ``flowrule``, ``hysteresis``, ``wellposed``, ``waves`` JSON): one flat dict per row of ``profiles``, holding that row's
    cells, the record's scalars and its parameters (for scripts that read row by row)."""
    cols = record.get("profiles") or {}
    scalars = {k: v for k, v in record.items() if k not in ("profiles", "units", "parameters", "report")
               and not isinstance(v, Mapping)}
    params = dict(record.get("parameters") or {})
    n = len(next(iter(cols.values()))) if cols else 0
    return [{**params, **scalars, **{k: v[i] for k, v in cols.items()}} for i in range(n)]


def rows_to_columns(rows: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Table of flat rows as columns (object arrays, in first-seen key order; missing cells None)."""
    names: list[str] = []
    for r in rows:
        names.extend(k for k in r if k not in names)
    return {k: np.array([r.get(k) for r in rows], dtype=object) for k in names}
