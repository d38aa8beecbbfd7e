"""``ngf-spectral hstop``: the stopping height H_stop(theta)."""

from __future__ import annotations

import argparse
import math

from ngf_spectral.analysis.hstop import METHOD_ROBIN, stopping_height
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.cli.common import (
    add_bc_arguments,
    add_material_arguments,
    json_number,
    material_parameters,
    print_json,
    print_table,
    rheology_from_args,
    write_rows_csv,
)
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, parse_bc
from ngf_spectral.solvers.eigen import hstop_general


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hstop", help="stopping height H_stop/d at given angles (Eq. 11, or the static "
                       "layer's transcendental equation for other fluidity BCs)")
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG",
                   help="inclination angles in degrees, in (0, 90)")
    add_material_arguments(p)
    add_bc_arguments(p)
    p.add_argument("--json", action="store_true", help="print a JSON array instead of a table")
    p.add_argument("--csv", metavar="FILE", help="also write the rows (with all parameters) to a CSV file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rheology = rheology_from_args(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    default_bcs = surface == NEUMANN and base == DIRICHLET
    params = material_parameters(args)
    rows = []
    for theta in args.theta:
        hs = stopping_height(rheology, theta, surface=surface, base=base)  # the one H_stop policy
        row = {"theta_deg": theta, "rheology": rheology.name, "surface": surface.name, "base": base.name}
        if default_bcs:
            # the same H_stop from the static layer's equation in a = k I_loc/A^2 (a second formula)
            row.update(hstop_over_d=json_number(hs.hstop_over_d),
                       hstop_eigen_over_d=json_number(_equation_hstop(rheology, theta, hs.hstop_over_d)),
                       method="closed form (Eq. 11)")
        else:
            row.update(hstop_over_d=json_number(hs.hstop_over_d), method=METHOD_ROBIN)
        # absolute bound: rounding of the formula and of a(theta) (analysis/hstop.py)
        row.update(hstop_error_estimate=json_number(hs.error_estimate))
        row.update({k: v for k, v in params.items() if k not in row})
        rows.append(row)
    if args.csv:
        write_rows_csv(args.csv, rows)
    if args.json:
        print_json(rows)
    else:
        cols = ["theta_deg", "hstop_over_d"] + (["hstop_eigen_over_d"] if default_bcs else []) + ["rheology"]
        print_table(cols, [[r[c] for c in cols] for r in rows])
    return 0


def _equation_hstop(rheology, theta: float, closed: float) -> float:
    """H_stop from the static layer's equation; the no-flow limits are answers."""
    if math.isinf(closed) or closed == 0.0:
        return closed  # at/below theta_1 or at/above theta_2: no finite root exists
    return hstop_general(incline_problem(rheology, theta, 1.0, z_top=0.0))
