"""``ngf-spectral sweep``: steady states over a grid of angles, thicknesses, materials and BCs."""

from __future__ import annotations

import argparse
import concurrent.futures as cf
from typing import Any

from ngf_spectral import validation as check
from ngf_spectral.cli.common import print_json, print_table, write_output
from ngf_spectral.io.export import to_csv, to_dict
from ngf_spectral.io.sweep import SerialExecutor, default_workers, grid, incline_point, sweep
from ngf_spectral.model.problem import parse_bc
from ngf_spectral.model.rheology import GLASS_BEADS, RHEOLOGY_NAMES, make_rheology

#: material flags: (dest, keyword of incline_point)
_MATERIAL = (("mu_s", "mu_s"), ("mu2", "mu2"), ("b", "b"), ("A", "A"), ("phi", "phi"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="steady states over a grid (every combination of the values given), in parallel",
        description="Solve the steady incline problem at every combination of the values given "
        "(flags taking several values span grid axes). Points fail independently: a failure "
        "(e.g. no steady state at theta >= theta_2) is recorded with its reason, the rest go on. "
        "Many thicknesses at a single angle are faster with one continuation (Python: incline_curve).",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG", help="angles in degrees")
    p.add_argument("--H", type=float, nargs="+", required=True, metavar="H_OVER_D", help="thicknesses in d")
    p.add_argument("--rheology", nargs="+", choices=RHEOLOGY_NAMES, default=["jop"], help="rheologies")
    for dest, _ in _MATERIAL:
        flag = "--mu-s" if dest == "mu_s" else f"--{dest}"
        p.add_argument(flag, type=float, nargs="+", default=None, dest=dest,
                       help=f"values of {dest} (default {getattr(GLASS_BEADS, dest)})")
    p.add_argument("--z-top", type=float, nargs="+", default=[0.5], dest="z_top",
                   help="surface pressure regularisation(s) in d (default 0.5)")
    p.add_argument("--surface", nargs="+", default=["neumann"], metavar="BC", help="surface BC(s)")
    p.add_argument("--base", nargs="+", default=["dirichlet"], metavar="BC", help="base BC(s)")
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--executor", choices=("process", "thread", "serial"), default="process",
                   help="process pool (default), thread pool, or serial in-process")
    p.add_argument("--workers", type=int, default=None,
                   help=f"number of workers (default min(2, cpu count) = {default_workers()})")
    p.add_argument("--profiles", action="store_true", help="keep z, g, shear rate, velocity per point (JSON)")
    p.add_argument("--json", action="store_true", help="print the full JSON record instead of a table")
    p.add_argument("--csv", metavar="FILE", help="write one row per point (inputs, status, results) to FILE")
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    p.set_defaults(func=run)


def _points(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The grid, validated up front (bad input is an error; physical outcomes are per point)."""
    axes: dict[str, Any] = {
        "theta_deg": [check.angle_deg("theta", t) for t in args.theta],
        "H_over_d": [check.in_range("H", h, *check.H_OVER_D_RANGE) for h in args.H],
        "rheology": args.rheology,
    }
    for dest, key in _MATERIAL:
        values = getattr(args, dest)
        if values is not None:
            axes[key] = values
    axes["z_top"] = [check.in_range("z_top", z, 0.0, check.Z_TOP_MAX) for z in args.z_top]
    axes["surface"] = [parse_bc(s).name for s in args.surface]
    axes["base"] = [parse_bc(b).name for b in args.base]
    pts = grid(**axes)
    tol = check.tolerance("tol", args.tol)
    seen = set()
    for pt in pts:  # every material combination must be valid
        key = tuple(pt.get(k) for _, k in _MATERIAL) + (pt["rheology"],)
        if key not in seen:
            seen.add(key)
            changes = {k: pt[k] for _, k in _MATERIAL if k in pt}
            make_rheology(pt["rheology"], GLASS_BEADS.replace(**changes))
        pt["tol"] = tol
        if args.profiles:
            pt["profiles"] = True
    return pts


def _executor(args: argparse.Namespace) -> cf.Executor:
    workers = default_workers() if args.workers is None else check.integer("workers", args.workers, 1, 256)
    if args.executor == "serial":
        return SerialExecutor()
    if args.executor == "thread":
        return cf.ThreadPoolExecutor(max_workers=workers)
    return cf.ProcessPoolExecutor(max_workers=workers)


def run(args: argparse.Namespace) -> int:
    points = _points(args)
    with _executor(args) as executor:
        result = sweep(incline_point, points, executor=executor, quiet=args.quiet)
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(result, fh))
    if args.json:
        print_json(to_dict(result))
        return 0
    # the grid axes: theta, H, and whatever else varies between points
    varying = [k for k in points[0] if k not in ("theta_deg", "H_over_d")
               and len({repr(p.get(k)) for p in points}) > 1]
    axes = ["theta_deg", "H_over_d", *varying]
    rows = []
    for o in result.outcomes:
        r = o.result or {}
        rows.append([o.parameters[k] for k in axes] + [o.status, r.get("flowing", ""), r.get("hstop_over_d", ""),
                     r.get("Fr", ""), r.get("surface_velocity", ""), r.get("N", ""), o.error_type or ""])
    print_table([*axes, "status", "flowing", "hstop_over_d", "Fr", "surface_velocity", "N", "error"], rows)
    print(f"{len(result)} points, {result.n_failed} failed, {result.elapsed:.2f} s on {result.executor}")
    return 0
