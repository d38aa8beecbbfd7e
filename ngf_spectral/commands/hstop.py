"""``ngf-spectral hstop``: the stopping height H_stop(theta)."""

from __future__ import annotations

import argparse

from ._common import (
    add_material_arguments,
    json_number,
    print_json,
    print_table,
    rheology_from_args,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hstop", help="stopping height H_stop/d at given angles (Eq. 11)")
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG",
                   help="inclination angles in degrees, in (0, 90)")
    add_material_arguments(p)
    p.add_argument("--json", action="store_true", help="print a JSON array instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rheology = rheology_from_args(args)
    rows = []
    for theta in args.theta:
        rows.append({
            "theta_deg": theta,
            "hstop_over_d": json_number(float(rheology.hstop(theta))),
            "rheology": rheology.name,
            "method": "closed form (Eq. 11)",
        })
    if args.json:
        print_json(rows)
    else:
        print_table(["theta_deg", "hstop_over_d", "rheology"],
                    [[r["theta_deg"], r["hstop_over_d"], r["rheology"]] for r in rows])
    return 0
