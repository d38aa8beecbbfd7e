"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    RHEOLOGY_NAMES,
    Material,
    Rheology,
    make_rheology,
)


def add_material_arguments(p: argparse.ArgumentParser) -> None:
    """Material overrides (defaults: glass beads) and the rheology choice."""
    p.add_argument("--rheology", choices=RHEOLOGY_NAMES, default="jop", help="local rheology (default jop)")
    p.add_argument("--mu-s", type=float, default=None, help=f"static friction (default {GLASS_BEADS.mu_s})")
    p.add_argument("--mu2", type=float, default=None, help=f"limiting friction (default {GLASS_BEADS.mu2})")
    p.add_argument("--b", type=float, default=None, help=f"rheology slope b (default {GLASS_BEADS.b})")
    p.add_argument("--A", type=float, default=None, help=f"nonlocal amplitude (default {GLASS_BEADS.A})")
    p.add_argument("--phi", type=float, default=None, help=f"packing fraction (default {GLASS_BEADS.phi})")
    p.add_argument("--beta", type=float, default=None,
                   help="consistent rheology: Froude slope for the exact B (default 0.136)")
    p.add_argument("--B-const", type=float, default=None, dest="B_const",
                   help="consistent rheology: use this constant B instead of the exact one")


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
    return GLASS_BEADS.replace(**changes)


def rheology_from_args(args: argparse.Namespace) -> Rheology:
    return make_rheology(args.rheology, material_from_args(args), beta=args.beta, B=args.B_const)


def json_number(x: float) -> float | str:
    """JSON has no inf: write it as the string "inf" (documented in the README)."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def print_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2)
    sys.stdout.write("\n")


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


def write_output(path: str, write: Any) -> None:
    """Call ``write(fh)`` on ``path`` opened for text; an OSError becomes a one-line ValueError."""
    try:
        with open(path, "w", encoding="utf-8", newline="") as fh:
            write(fh)
    except OSError as exc:
        raise ValueError(f"cannot write {path!r}: {exc.strerror or exc}") from None


def write_rows_csv(path: str, rows: Sequence[dict[str, Any]], metadata: dict[str, Any] | None = None) -> None:
    """Rows of dicts as CSV (union of keys as header); ``# key: value`` metadata lines follow the
    header, as in :func:`ngf_spectral.export.to_csv`."""
    import csv

    names: list[str] = []
    for r in rows:
        names.extend(k for k in r if k not in names)

    def write(fh: Any) -> None:
        w = csv.DictWriter(fh, fieldnames=names, lineterminator="\n")
        w.writeheader()
        for k, v in (metadata or {}).items():
            fh.write(f"# {k}: {v}\n")
        w.writerows([{k: _csv_cell(r.get(k)) for k in names} for r in rows])

    write_output(path, write)


def _csv_cell(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list | dict):
        return json.dumps(v)
    return "" if v is None else v


def material_parameters(args: argparse.Namespace) -> dict[str, Any]:
    """Every material/rheology input of a command, for the record (JSON and CSV outputs)."""
    from ngf_spectral._version import __version__
    from ngf_spectral.io.export import describe_material

    out: dict[str, Any] = {"version": __version__}
    out.update(describe_material(rheology_from_args(args)))
    return out
