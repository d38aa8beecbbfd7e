"""What the subcommands share: argument groups, the output convention, warnings.

Every subcommand module imports only this module, :mod:`argparse` and the
model layer at import time; solvers, scipy and matplotlib are imported inside
``run`` so that ``ngf-spectral --help`` and ``hstop`` answer in a fraction of a
second.

The JSON convention (README, "Command line") lives in :func:`record`: every
record carries its results at the top level, and beside them ``kind``,
``version``, ``parameters`` (every input) and ``units`` (a mapping from each
dimensional key to its unit).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import IO, Any

from ngf_spectral import validation as check
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    RHEOLOGY_NAMES,
    Material,
    Rheology,
    make_rheology,
)

#: The default surface pressure regularisation of every command, in d (the paper's).
Z_TOP_DEFAULT = 0.5

#: --beta: Fr is exactly proportional to beta; outside this range the scaled solve under- or
#: overflows (1e308 gave a division by zero), and beta is about 0.1 for real materials.
BETA_RANGE = (1e-10, 1e10)

#: Below this angle (degrees) an input is almost certainly in radians by mistake.
RADIANS_SUSPECT_DEG = check.RADIANS_SUSPECT_DEG



# -- parsers ------------------------------------------------------------------------
def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    *,
    help: str,
    description: str,
    examples: Sequence[str],
    units: str,
) -> argparse.ArgumentParser:
    """A subcommand parser whose ``--help`` has a description, examples and the output units."""
    import textwrap

    # raw formatting keeps the example lines as they are; the prose is wrapped here
    epilog = ("examples:\n" + "".join(f"  $ {e}\n" for e in examples) + "\n"
              + textwrap.fill(f"units: {units}", width=88, subsequent_indent="  ") + "\n")
    # allow_abbrev=False: "--h 5" was read as an abbreviation of --help (help, exit 0)
    return sub.add_parser(name, help=help, description=textwrap.fill(description, width=88),  # type: ignore[no-any-return]
                          epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter,
                          allow_abbrev=False)


class StoreOnce(argparse.Action):
    """``store`` for a scalar flag that refuses a second occurrence ("--H 5 --H 6" kept 6 silently)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        seen = namespace.__dict__.setdefault("_flags_given", set())
        if self.dest in seen:
            parser.error(f"{option_string} given more than once (it takes one value)")
        seen.add(self.dest)
        setattr(namespace, self.dest, values)


def store_once_everywhere(parser: argparse.ArgumentParser) -> None:
    """Every single-valued ``store`` option of ``parser`` and its subcommands refuses repeats."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in set(action.choices.values()):
                store_once_everywhere(sub)
        elif type(action) is argparse._StoreAction and action.option_strings and action.nargs is None:
            action.__class__ = StoreOnce  # type: ignore[assignment]


def add_output_arguments(p: argparse.ArgumentParser, *, json_help: str, csv_help: str) -> None:
    """``--json`` (records on stdout) and ``--csv FILE`` (``-``: standard output)."""
    p.add_argument("--json", action="store_true", help=json_help)
    p.add_argument("--csv", metavar="FILE", help=csv_help + " ('-' writes it to standard output instead "
                   "of the table)")


def add_material_arguments(p: argparse.ArgumentParser) -> None:
    """Material overrides (defaults: glass beads) and the rheology choice."""
    p.add_argument("--rheology", default="jop", metavar="NAME",
                   help="local rheology: jop (default), linear, consistent, or your own Rheology subclass as "
                        "package.module:ClassName (importable; see README, 'Your own rheology')")
    p.add_argument("--rheology-param", action="append", default=None, metavar="NAME=VALUE", dest="rheology_param",
                   help="a parameter of your own rheology class (repeat for several), e.g. --rheology-param n=0.5")
    p.add_argument("--mu-s", type=float, default=None, help=f"static friction (default {GLASS_BEADS.mu_s})")
    p.add_argument("--mu2", type=float, default=None, help=f"limiting friction (default {GLASS_BEADS.mu2})")
    p.add_argument("--b", type=float, default=None, help=f"rheology slope b (default {GLASS_BEADS.b})")
    p.add_argument("--I0", type=float, default=None, dest="I0",
                   help=f"Jop's I0 instead of --b: b = (mu2 - mu_s)/I0 (default {GLASS_BEADS.I0:.4g})")
    p.add_argument("--A", type=float, default=None, help=f"nonlocal amplitude (default {GLASS_BEADS.A})")
    p.add_argument("--phi", type=float, default=None, help=f"packing fraction (default {GLASS_BEADS.phi})")
    p.add_argument("--beta", type=float, default=None,
                   help="consistent rheology: Froude slope for the exact B (default 0.136)")
    p.add_argument("--B-const", type=float, default=None, dest="B_const",
                   help="consistent rheology: use this constant B instead of the exact one")


def add_z_top_argument(p: argparse.ArgumentParser, default: float | None = Z_TOP_DEFAULT, extra: str = "") -> None:
    p.add_argument("--z-top", type=float, default=default, dest="z_top", metavar="Z_TOP",
                   help=f"surface pressure regularisation in d (default {Z_TOP_DEFAULT:g}, the paper's; "
                        f"0 = the exact problem){extra}")


def add_layer_arguments(p: argparse.ArgumentParser) -> None:
    """One layer: its angle, thickness, material and fluidity BCs."""
    p.add_argument("--theta", type=float, required=True, metavar="DEG", help="inclination in degrees")
    p.add_argument("--H", type=float, required=True, metavar="H_OVER_D", help="layer thickness in d")
    add_material_arguments(p)
    add_bc_arguments(p)


def add_bc_arguments(p: argparse.ArgumentParser) -> None:
    """Fluidity boundary conditions (default: the paper's)."""
    p.add_argument("--surface", default="neumann", metavar="BC",
                   help="fluidity BC at the free surface: neumann (default), dirichlet, robin:ELL (ELL in d)")
    p.add_argument("--base", default="dirichlet", metavar="BC",
                   help="fluidity BC at the base: dirichlet (default), neumann, robin:ELL (ELL in d)")


def material_from_args(args: argparse.Namespace) -> Material:
    changes = {
        name: getattr(args, attr)
        for name, attr in (("mu_s", "mu_s"), ("mu2", "mu2"), ("b", "b"), ("A", "A"), ("phi", "phi"))
        if getattr(args, attr, None) is not None
    }
    if getattr(args, "d_mm", None) is not None:
        if not (isinstance(args.d_mm, float) and math.isfinite(args.d_mm) and args.d_mm > 0):
            raise ValueError(f"--d-mm {args.d_mm!r} is outside the valid range (0, inf)")
        changes["d"] = args.d_mm * 1e-3
    I0 = getattr(args, "I0", None)
    if I0 is None:
        return GLASS_BEADS.replace(**changes)
    if "b" in changes:
        raise ValueError(f"give --b or --I0, not both (--b {changes['b']:g} and --I0 {I0:g}; b = (mu2 - mu_s)/I0)")
    base = GLASS_BEADS.replace(**changes)  # mu_s, mu2 validated first, so a bad one is named
    try:
        return Material.from_I0(base.mu_s, base.mu2, I0, base.A, phi=base.phi, rho_s=base.rho_s, d=base.d)
    except ValueError as exc:
        raise ValueError(f"--I0: {exc}") from None


def add_si_arguments(p: argparse.ArgumentParser, *, rates: bool = False) -> None:
    """``--d-mm`` (and ``--G``, ``--t0-s`` for growth rates): SI values beside the scaled ones."""
    p.add_argument("--d-mm", type=float, default=None, dest="d_mm", metavar="D",
                   help="grain diameter in mm (sets the material's d): also report SI values -- H_stop in mm, "
                        "velocities in m/s, flux per width in m^2/s" + (", growth rates in 1/s with --t0-s" if rates
                                                                        else ""))
    p.add_argument("--G", type=float, default=None, metavar="G",
                   help="gravity in m/s^2 for the SI values (default 9.81; needs --d-mm)")
    if rates:
        p.add_argument("--t0-s", type=float, default=None, dest="t0_s", metavar="T0",
                       help="the microscopic time t0 in seconds: growth rates also in 1/s (needs --d-mm)")


def si_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~ngf_spectral.io.units.SIUnits` of ``--d-mm`` / ``--G`` / ``--t0-s``, or None without ``--d-mm``."""
    G, t0 = getattr(args, "G", None), getattr(args, "t0_s", None)
    if getattr(args, "d_mm", None) is None:
        if G is not None or t0 is not None:
            raise ValueError(f"{'--G' if G is not None else '--t0-s'} gives SI values only with --d-mm (the grain "
                             "diameter in mm)")
        return None
    from ngf_spectral.io.units import STANDARD_GRAVITY, SIUnits

    for flag, v in (("--G", G), ("--t0-s", t0)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"{flag} {v!r} is outside the valid range (0, inf)")
    return SIUnits(material_from_args(args).d, STANDARD_GRAVITY if G is None else G, t0)


def incline_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~ngf_spectral.analysis.spec.Incline` of the command's flags: the rheology (with the
    ``--rheology-param`` constants as given, so that the record holds them), ``--z-top`` (where the
    command has it) and the BCs."""
    from ngf_spectral.analysis.spec import Z_TOP_DEFAULT, Incline
    from ngf_spectral.model.problem import parse_bc

    rheology = rheology_from_args(args)
    given = rheology_params(getattr(args, "rheology_param", None))
    constants = {**rheology.parameters(), **given} if given else None
    z_top = getattr(args, "z_top", None)
    return Incline(rheology, Z_TOP_DEFAULT if z_top is None else z_top, parse_bc(args.surface),
                   parse_bc(args.base), constants=constants)


def emit_table(args: argparse.Namespace, rec: Mapping[str, Any], shown: Sequence[str]) -> None:
    """A tabular command's output, one shape for all: ``--json`` the record (the layout of
    :func:`ngf_spectral.io.export.make_record`, the table under ``profiles`` as columns);
    ``--csv`` those columns with the scalars, parameters and units as ``# key: value``
    lines; otherwise a table of the ``shown`` columns."""
    from ngf_spectral.io.export import jsonable

    if args.csv:
        from ngf_spectral.io.export import write_record_csv

        write_output(args.csv, lambda fh: write_record_csv(fh, rec))
    if args.json:
        print_json(rec)
    elif args.csv != "-":
        cols = jsonable(rec["profiles"])
        n = len(next(iter(cols.values()))) if cols else 0
        # a column of the table, or an input shown on every row (e.g. the rheology's name)
        print_table(list(shown), [[cols[c][i] if c in cols else rec["parameters"][c] for c in shown]
                                  for i in range(n)])


def rheology_from_args(args: argparse.Namespace) -> Rheology:
    check_consistent_only(args.rheology, args.beta, args.B_const)
    own = rheology_params(getattr(args, "rheology_param", None))
    check_rheology_name(args.rheology, own)
    return build_rheology(args.rheology, material_from_args(args), beta=args.beta, B=args.B_const, parameters=own)


def check_rheology_name(name: str, own: Mapping[str, Any]) -> None:
    """``--rheology NAME``: a built-in name, or ``package.module:ClassName`` (then a module in the
    working directory is importable by name); ``--rheology-param`` (``own``) only with a class."""
    if own and ":" not in name:
        raise ValueError(f"--rheology-param applies to your own rheology class (--rheology package.module:Class), "
                         f"not to --rheology {name}")
    if ":" not in name and name not in RHEOLOGY_NAMES:
        raise ValueError(f"--rheology {name!r} is not one of {', '.join(RHEOLOGY_NAMES)} "
                         "or package.module:ClassName")
    if ":" in name and os.getcwd() not in sys.path:
        # as uvicorn and gunicorn do: a module in the working directory is importable by name
        sys.path.insert(0, os.getcwd())


def build_rheology(name: str, material: Material, *, beta: float | None, B: float | None,
                   parameters: Mapping[str, float] | None) -> Rheology:
    """:func:`make_rheology`, with an error about the user's class naming the ``--rheology`` flag."""
    try:
        return make_rheology(name, material, beta=beta, B=B, parameters=parameters or None)
    except ValueError as exc:
        if str(exc).startswith("rheology = "):  # about the user's class: name the flag
            raise ValueError(f"--rheology: {exc}") from None
        raise


def rheology_params(items: list[str] | None) -> dict[str, float]:
    """``--rheology-param NAME=VALUE`` (repeatable) as a mapping of floats."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--rheology-param {item!r} must be NAME=VALUE")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--rheology-param {item!r}: {value!r} is not a number") from None
    return out


def check_consistent_only(rheology: str | None, beta: Any, B: Any) -> None:
    """--beta and --B-const belong to the consistent rheology: given with another one they would be
    ignored, so they are an error (a flag that does not apply is not a no-op)."""
    given = [flag for flag, v in (("--beta", beta), ("--B-const", B)) if v is not None]
    if given and rheology not in (None, "consistent"):
        verb = "applies" if len(given) == 1 else "apply"
        raise ValueError(f"{' and '.join(given)} {verb} only to --rheology consistent (got --rheology {rheology})")


def describe_inputs(args: argparse.Namespace) -> dict[str, Any]:
    """The rheology's name, every material parameter and the B choice (for ``parameters``)."""
    from ngf_spectral.io.export import describe_material

    return describe_material(rheology_from_args(args))


# -- warnings -------------------------------------------------------------------------
#: Warnings of the running command; :func:`ngf_spectral.cli.main.main` prints them on
#: stderr after a success, or appends them to the one-line error after a failure.
WARNINGS: list[str] = []


def warn(message: str) -> None:
    if message not in WARNINGS:
        WARNINGS.append(message)


def check_degrees(flag: str, values: Iterable[float], where: str = "") -> None:
    """Warn when angles look like radians: below 2 deg nothing of interest happens (theta_1 is
    about 21 deg for glass beads), and 0.4189 (24 deg in radians) silently gives H_stop = inf."""
    for v in values:
        if isinstance(v, float) and 0.0 < v < RADIANS_SUSPECT_DEG:
            warn(f"{flag} {v:g}{where} is below {RADIANS_SUSPECT_DEG:g} deg: angles are in degrees; "
                 f"if {v:g} is in radians, that is {math.degrees(v):.6g} deg")


# -- output -----------------------------------------------------------------------------
def json_number(x: float) -> float | str:
    """JSON has no inf: write it as the string "inf" (documented in the README)."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def record(kind: str, results: Mapping[str, Any], parameters: Mapping[str, Any],
           units: Mapping[str, str] | None = None, result: Any = None,
           profiles: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One JSON record: :func:`ngf_spectral.io.export.make_record`, the layout every export uses
    (with ``result``'s common report under ``report`` when a result object is given, and a
    tabular command's columns under ``profiles``)."""
    from ngf_spectral.io.export import make_record

    return make_record(kind, results, parameters, units=units, profiles=profiles,
                       report=result.report() if result is not None else None)


def print_json(obj: Any) -> None:
    """Strict JSON on stdout (numpy types, inf and NaN made JSON-safe first)."""
    from ngf_spectral.io.export import jsonable

    sys.stdout.write(json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def print_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """An aligned plain-text table on stdout."""
    cells = [[str(h) for h in header]] + [[_fmt(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    for j, row in enumerate(cells):
        print("  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)))
        if j == 0:
            print("  ".join("-" * w for w in widths))


def _fmt(c: Any) -> str:
    if isinstance(c, float):
        return f"{c:.10g}"
    return str(c)


def check_outputs(args: argparse.Namespace, outputs: Mapping[str, str | None],
                  inputs: Sequence[str] = ()) -> None:
    """Refuse, before any work, outputs that would clobber an input or each other, and ``--csv -``
    together with ``--json`` (both would write to standard output)."""
    if getattr(args, "json", False) and getattr(args, "csv", None) == "-":
        raise ValueError("--csv - and --json both write to standard output: give --csv a file name")
    seen: dict[str, str] = {}
    ins = {_real(p): p for p in inputs}
    for flag, path in outputs.items():
        if path is None or path == "-":
            continue
        real = _real(path)
        if real in ins:
            raise ValueError(f"{flag} {path!r} is the input file {ins[real]!r}: refusing to overwrite "
                             "the input; choose another output file")
        if real in seen:
            raise ValueError(f"{flag} {path!r} is also given to {seen[real]}: choose different files")
        seen[real] = flag
        if os.path.isdir(path):
            raise ValueError(f"{flag} {path!r} is a directory: give a file name")
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise ValueError(f"cannot write {flag} {path!r}: the directory {parent!r} does not exist")


def _real(path: str) -> str:
    return os.path.realpath(os.path.abspath(path))


def write_output(path: str, write: Callable[[IO[str]], Any], flag: str = "--csv") -> None:
    """Call ``write(fh)`` on ``path`` opened for text (``-``: standard output).

    Files are written to a temporary file beside ``path`` and renamed over it only when
    complete, so an interrupted run never leaves a half-written file where a good one was.
    An OSError becomes a one-line ValueError naming the flag.
    """
    if path == "-":
        write(sys.stdout)
        return
    from ngf_spectral.io.export import atomic_open

    try:
        with atomic_open(path) as fh:
            write(fh)
    except OSError as exc:
        raise ValueError(f"cannot write {flag} {path!r}: {exc.strerror or exc}") from None


def write_rows_csv(path: str, rows: Sequence[Mapping[str, Any]], metadata: Mapping[str, Any] | None = None,
                   flag: str = "--csv") -> None:
    """Rows of dicts as CSV (union of keys as header); ``# key: value`` metadata lines follow the
    header, as in :func:`ngf_spectral.io.export.to_csv`."""
    write_output(path, lambda fh: rows_csv(fh, rows, metadata), flag)


def rows_csv(fh: IO[str], rows: Sequence[Mapping[str, Any]], metadata: Mapping[str, Any] | None = None) -> None:
    """Rows of dicts (the union of their keys as the header) through the one CSV writer,
    :func:`ngf_spectral.io.export.write_table`."""
    from ngf_spectral.io.export import rows_to_columns, write_table

    write_table(fh, rows_to_columns(rows), metadata)


def progress_enabled(args: argparse.Namespace) -> bool:
    """Progress on stderr, unless --json, --csv - or --quiet: then stderr carries nothing but errors and
    warnings, and stdout only the data."""
    return not (getattr(args, "json", False) or getattr(args, "csv", None) == "-" or getattr(args, "quiet", False))


def stderr_is_terminal() -> bool:
    """A progress *bar* only on a terminal; a log file or a pipe gets plain lines (no carriage returns)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
