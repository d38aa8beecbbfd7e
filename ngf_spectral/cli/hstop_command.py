"""``ngf-spectral hstop``: the stopping height H_stop(theta)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ngf_spectral.analysis.hstop import METHOD_ROBIN, stopping_height
from ngf_spectral.cli.common import (
    add_bc_arguments,
    add_command,
    add_material_arguments,
    add_output_arguments,
    check_degrees,
    check_outputs,
    emit_records,
    json_number,
    material_parameters,
    record,
    rheology_from_args,
)
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, parse_bc


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "hstop",
        help="stopping height H_stop/d at given angles (Eq. 11, or the static layer's equation for other "
        "fluidity BCs)",
        description="The stopping height H_stop(theta): layers thinner than H_stop stop, thicker ones "
        "flow. With the paper's fluidity boundary conditions (Neumann surface, Dirichlet base) it is "
        "the closed form Eq. 11; with any Robin condition it is the thickness at which the leading "
        "growth rate of the static state g = 0 crosses zero, the closed-form root of the static layer's "
        "transcendental equation. At or below theta_1 = arctan(mu_s) no layer flows (H_stop = inf); at "
        "or above theta_2 = arctan(mu2) every layer flows (H_stop = 0). hstop_error_estimate is a "
        "relative bound (rounding of the formula and of the rheology's coefficient). --check adds the "
        "Chebyshev eigen solver's value (hstop_eigen_over_d), an independent check.",
        examples=["ngf-spectral hstop --theta 22.5 24 25.5 27 28.5 30",
                  "ngf-spectral hstop --theta 24 --base robin:1 --json"],
        units="theta_deg in degrees, hstop_over_d (and hstop_eigen_over_d) in grain diameters d; "
              "hstop_error_estimate relative",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG",
                   help="inclination angles in degrees, in (0, 90)")
    add_material_arguments(p)
    add_bc_arguments(p)
    p.add_argument("--check", action="store_true",
                   help="also solve the Chebyshev eigenproblem (hstop_eigen_over_d), an independent check")
    add_output_arguments(p, json_help="print a JSON array, one record per angle, instead of a table",
                         csv_help="also write the rows (with all parameters) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", args.theta)
    rheology = rheology_from_args(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    default_bcs = surface == NEUMANN and base == DIRICHLET
    params = material_parameters(args)
    rows: list[dict[str, Any]] = []
    for theta in args.theta:
        hs = stopping_height(rheology, theta, surface=surface, base=base)  # the one H_stop policy
        row: dict[str, Any] = {"theta_deg": theta, "rheology": rheology.name, "surface": surface.name,
                               "base": base.name, "hstop_over_d": json_number(hs.hstop_over_d),
                               "method": "closed form (Eq. 11)" if default_bcs else METHOD_ROBIN}
        if args.check:
            row["hstop_eigen_over_d"] = json_number(_eigen_hstop(rheology, theta, surface, base, hs.hstop_over_d))
        row["hstop_error_estimate"] = json_number(hs.error_estimate)
        # the material stays flat in the row, where scripts read it today, and under parameters
        row.update({k: v for k, v in params.items() if k not in row})
        inputs = {k: v for k, v in params.items() if k != "version"}
        rows.append(record("hstop", row, {"theta_deg": theta, **inputs, "surface": surface.name,
                                          "base": base.name}))
    cols = ["theta_deg", "hstop_over_d"] + (["hstop_eigen_over_d"] if "hstop_eigen_over_d" in rows[0] else [])
    cols += ["rheology"]
    # the CSV keeps its columns of before (emit_records drops the JSON-only keys)
    emit_records(args, rows, cols)
    return 0


def _eigen_hstop(rheology: Any, theta: float, surface: Any, base: Any, closed: float) -> float:
    """H_stop from the Chebyshev eigen solver (Brent on sigma_max(H) = 0); the no-flow limits are answers."""
    if math.isinf(closed) or closed == 0.0:
        return closed  # at/below theta_1 or at/above theta_2: no finite root exists
    from ngf_spectral.analysis.incline import incline_problem
    from ngf_spectral.errors import ConvergenceError
    from ngf_spectral.solvers.eigen import hstop_chebyshev

    try:
        # to the 10 digits the table prints (--base robin:1e12 printed 7.8e-8 beside the exact 2.8e-12)
        return hstop_chebyshev(incline_problem(rheology, theta, 1.0, z_top=0.0, surface=surface, base=base),
                               rtol=1e-10)
    except ConvergenceError as exc:
        raise ValueError(f"--check at --theta {theta:g}: {exc}; hstop_over_d (the closed form) is exact") from None
