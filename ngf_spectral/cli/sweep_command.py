"""``ngf-spectral sweep``: steady states over a grid of angles, thicknesses, materials and BCs."""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
from typing import Any

from ngf_spectral import validation as check
from ngf_spectral.cli.common import (
    Z_TOP_DEFAULT,
    add_command,
    add_output_arguments,
    build_rheology,
    check_consistent_only,
    check_degrees,
    check_outputs,
    check_rheology_name,
    print_json,
    print_table,
    progress_enabled,
    record,
    rheology_params,
    write_output,
)
from ngf_spectral.model.problem import parse_bc
from ngf_spectral.model.rheology import GLASS_BEADS

#: material flags: (dest, keyword of incline_point)
_MATERIAL = (("mu_s", "mu_s"), ("mu2", "mu2"), ("b", "b"), ("A", "A"), ("phi", "phi"))


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "sweep",
        help="steady states over a grid (every combination of the values given), in parallel",
        description="Solve the steady incline problem (as 'ngf-spectral incline') at every combination "
        "of the values given (flags taking several values span grid axes), on a process pool by "
        "default. Points fail independently: a failure (e.g. no steady state at theta >= theta_2) is "
        "recorded with its reason, the rest go on. Each worker's BLAS runs one thread (several "
        "threads per worker on a small machine made sweeps slower than serial). Many thicknesses at "
        "a single angle are faster with one continuation (Python: incline_curve). A progress bar "
        "shows on a terminal (with the optional tqdm: pip install \".[progress]\").",
        examples=["ngf-spectral sweep --theta 22.5 25.5 28.5 --H 10 20 40 --A 0.4 0.48 --csv sweep.csv",
                  "ngf-spectral sweep --theta 24 --H 10 --rheology consistent --beta 0.12 0.136 --json",
                  "ngf-spectral sweep --theta 26 --H 10 20 --rheology mymodule:PowerLaw --rheology-param n=0.5,0.7"],
        units="as 'incline': lengths in grain diameters d, velocities in sqrt(G d), Fr dimensionless, "
              "seconds of wall time per point",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG", help="angles in degrees")
    p.add_argument("--H", type=float, nargs="+", required=True, metavar="H_OVER_D", help="thicknesses in d")
    p.add_argument("--rheology", nargs="+", default=["jop"], metavar="NAME",
                   help="rheologies: jop (default), linear, consistent, or your own Rheology subclass as "
                        "package.module:ClassName (importable; see README, 'Your own rheology')")
    p.add_argument("--rheology-param", action="append", default=None, metavar="NAME=VALUE[,VALUE...]",
                   dest="rheology_param",
                   help="a parameter of your own rheology class (repeat for several); several values, comma "
                        "separated, span a grid axis, e.g. --rheology-param n=0.5,0.7")
    for dest, _ in _MATERIAL:
        flag = "--mu-s" if dest == "mu_s" else f"--{dest}"
        p.add_argument(flag, type=float, nargs="+", default=None, dest=dest,
                       help=f"values of {dest} (default {getattr(GLASS_BEADS, dest)})")
    p.add_argument("--beta", type=float, nargs="+", default=None,
                   help="consistent rheology: Froude slope(s) for the exact B (default 0.136)")
    p.add_argument("--B-const", type=float, nargs="+", default=None, dest="B_const",
                   help="consistent rheology: constant B value(s) instead of the exact one")
    p.add_argument("--z-top", type=float, nargs="+", default=[Z_TOP_DEFAULT], dest="z_top", metavar="Z_TOP",
                   help=f"surface pressure regularisation(s) in d (default {Z_TOP_DEFAULT:g}, the paper's; "
                        "0 = the exact problem)")
    p.add_argument("--surface", nargs="+", default=["neumann"], metavar="BC", help="surface BC(s)")
    p.add_argument("--base", nargs="+", default=["dirichlet"], metavar="BC", help="base BC(s)")
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--executor", choices=("process", "thread", "serial"), default="process",
                   help="process pool (default), thread pool, or serial in-process")
    p.add_argument("--workers", type=int, default=None,
                   help=f"number of workers (default min(2, cpu count) = {max(1, min(2, os.cpu_count() or 1))})")
    p.add_argument("--profiles", action="store_true", help="keep z, g, shear rate, velocity per point (JSON)")
    add_output_arguments(p, json_help="print the full JSON record instead of a table",
                         csv_help="write one row per point (inputs, status, results) to FILE")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr (it shows only on a terminal)")
    p.set_defaults(func=run)


def _points(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The grid, validated up front (bad input is an error; physical outcomes are per point)."""
    from ngf_spectral.io.sweep import grid

    axes: dict[str, Any] = {
        # named by their flags: "H = -1.0" and "theta = 95.0" named neither flag nor parameter
        "theta_deg": [check.angle_deg("--theta", t) for t in args.theta],
        "H_over_d": [check.in_range("--H", h, *check.H_OVER_D_RANGE) for h in args.H],
        "rheology": args.rheology,
    }
    for dest, key in _MATERIAL:
        values = getattr(args, dest)
        if values is not None:
            axes[key] = values
    own = _own_parameter_axes(args.rheology_param)
    for rh in args.rheology:
        check_consistent_only(rh, args.beta, args.B_const)
        check_rheology_name(rh, own)
    clash = sorted(set(own) & ({k for _, k in _MATERIAL} | {"theta_deg", "H_over_d", "rheology", "beta", "B",
                                                               "z_top", "surface", "base", "tol", "profiles"}))
    if clash:
        raise ValueError(f"--rheology-param {clash[0]}: the sweep has an input of that name already (a material "
                         "parameter has its own flag, e.g. --A; a rheology parameter needs a name of its own)")
    axes.update(own)
    if args.beta is not None:
        axes["beta"] = args.beta
    if args.B_const is not None:
        axes["B"] = args.B_const
    axes["z_top"] = [check.in_range("--z-top", z, 0.0, check.Z_TOP_MAX) for z in args.z_top]
    axes["surface"] = [parse_bc(s).name for s in args.surface]
    axes["base"] = [parse_bc(b).name for b in args.base]
    pts = grid(**axes)
    tol = check.tolerance("tol", args.tol)
    seen: set[tuple[Any, ...]] = set()
    for pt in pts:  # every material combination must be valid
        combo = (tuple(pt.get(k) for _, k in _MATERIAL) + (pt["rheology"], pt.get("beta"), pt.get("B"))
                 + tuple(pt[k] for k in own))
        if combo not in seen:
            seen.add(combo)
            changes = {k: pt[k] for _, k in _MATERIAL if k in pt}
            build_rheology(pt["rheology"], GLASS_BEADS.replace(**changes), beta=pt.get("beta"), B=pt.get("B"),
                           parameters={k: pt[k] for k in own})
        pt["tol"] = tol
        if args.profiles:
            pt["profiles"] = True
    return pts


def _own_parameter_axes(items: list[str] | None) -> dict[str, list[float]]:
    """``--rheology-param NAME=VALUE[,VALUE...]`` (repeatable, one name once) as grid axes."""
    axes: dict[str, list[float]] = {}
    for item in items or []:
        name, _, values = item.partition("=")
        parsed = [rheology_params([f"{name}={v}"]) for v in values.split(",")] if values else [rheology_params([item])]
        key = next(iter(parsed[0]))
        if key in axes:
            raise ValueError(f"--rheology-param {key} is given twice: give its values once, comma separated "
                             f"(--rheology-param {key}=V1,V2)")
        axes[key] = [p[key] for p in parsed]
    return axes


def _executor(args: argparse.Namespace) -> cf.Executor:
    from ngf_spectral.io.sweep import SerialExecutor, default_workers

    workers = default_workers() if args.workers is None else check.integer("workers", args.workers, 1, 256)
    if args.executor == "serial":
        return SerialExecutor()
    if args.executor == "thread":
        return cf.ThreadPoolExecutor(max_workers=workers)
    return cf.ProcessPoolExecutor(max_workers=workers)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.io.export import to_csv, to_record
    from ngf_spectral.io.sweep import incline_point, shutdown_now, sweep

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", args.theta)
    points = _points(args)
    executor = _executor(args)
    try:
        result = sweep(incline_point, points, executor=executor, quiet=not progress_enabled(args))
    except KeyboardInterrupt:
        shutdown_now(executor)  # Ctrl-C: do not wait for the points in flight
        raise
    executor.shutdown(wait=True)
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(result, fh))
    if args.json:
        d = to_record(result)
        d.pop("kind", None)
        units = d.pop("units", {})
        print_json(record("SweepResult", d, d.pop("parameters", {}), units))
        return 0
    if args.csv == "-":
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
