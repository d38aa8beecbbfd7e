"""``ngf-spectral hstop``: the stopping height H_stop(theta); ``ngf-spectral thetastop``: its inverse."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ngf_spectral.cli.common import (
    add_bc_arguments,
    add_command,
    add_material_arguments,
    add_output_arguments,
    add_si_arguments,
    check_degrees,
    check_outputs,
    emit_table,
    incline_from_args,
    record,
    si_from_args,
)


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
        "or above theta_2 = arctan(mu2) every layer flows (H_stop = 0). error_estimate is the relative "
        "error bound of hstop_over_d (rounding of the formula and of the rheology's coefficient). --check "
        "adds the Chebyshev eigen solver's value (hstop_eigen_over_d), an independent check. The inverse, "
        "theta_stop(H), is the thetastop command.",
        examples=["ngf-spectral hstop --theta 22.5 24 25.5 27 28.5 30",
                  "ngf-spectral hstop --theta 24 --base robin:1 --json",
                  "ngf-spectral hstop --theta 24 27 --d-mm 0.5"],
        units="theta_deg in degrees, hstop_over_d (and hstop_eigen_over_d) in grain diameters d, hstop_mm "
              "in mm (with --d-mm); error_estimate relative",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG",
                   help="inclination angles in degrees, in (0, 90)")
    add_material_arguments(p)
    add_bc_arguments(p)
    add_si_arguments(p)
    p.add_argument("--check", action="store_true",
                   help="also solve the Chebyshev eigenproblem (hstop_eigen_over_d), an independent check")
    add_output_arguments(p, json_help="print one JSON record (the angles as columns under profiles) instead "
                         "of a table", csv_help="also write the columns (parameters and units as # comments) to FILE")
    p.set_defaults(func=run)

    t = add_command(
        sub, "thetastop",
        help="the angle theta_stop(H) at which a layer of thickness H starts to flow (H_stop's inverse)",
        description="theta_stop(H): the angle at which rest g = 0 of a layer of thickness H loses "
        "stability, k I_loc(tan theta)/A^2 = lambda_1(H) (Eqs. 10-11; lambda_1 = (pi/2H)^2 for the paper's "
        "BCs, the static layer's equation for Robin BCs), solved by the rheology's own inverse source "
        "(closed form for the built-in laws). It lies in (theta_1, theta_2) and tends to theta_1 as H "
        "grows; hstop at theta_stop(H) gives H back.",
        examples=["ngf-spectral thetastop --H 5 10 20 40",
                  "ngf-spectral thetastop --H 10 --base robin:1 --json"],
        units="H_over_d in grain diameters d (H_mm in mm with --d-mm), theta_stop_deg in degrees",
    )
    t.add_argument("--H", type=float, nargs="+", required=True, metavar="H_OVER_D",
                   help="layer thicknesses in d (> 0)")
    add_material_arguments(t)
    add_bc_arguments(t)
    add_si_arguments(t)
    add_output_arguments(t, json_help="print one JSON record (the thicknesses as columns under profiles)",
                         csv_help="also write the columns (parameters and units as # comments) to FILE")
    t.set_defaults(func=run_thetastop)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", args.theta)
    incline = incline_from_args(args)
    si = si_from_args(args)
    hs = incline.hstop(np.asarray(args.theta, dtype=float))  # the one H_stop policy
    # the layout of to_record(Hstop) -- its parameters and columns -- with the command's extra columns
    params, _, parts = hs.record_parts()
    cols: dict[str, Any] = {**parts, "method": list(hs.method)}
    if args.check:
        cols["hstop_eigen_over_d"] = [_eigen_hstop(incline, float(t), float(h))
                                      for t, h in zip(hs.theta_deg, hs.hstop_over_d, strict=True)]
    if si is not None:
        cols["hstop_mm"] = si.length_mm(hs.hstop_over_d)
    out = record("Hstop", {"N": 0}, params, result=hs, profiles=cols)
    shown = ["theta_deg", "hstop_over_d"] + (["hstop_eigen_over_d"] if args.check else [])
    shown += (["hstop_mm"] if si is not None else []) + ["rheology"]
    emit_table(args, out, shown)
    return 0


def run_thetastop(args: argparse.Namespace) -> int:
    import numpy as np

    check_outputs(args, {"--csv": args.csv})
    incline = incline_from_args(args)
    si = si_from_args(args)
    H = np.asarray(args.H, dtype=float)
    if np.any(~(H > 0)) or np.any(~np.isfinite(H)):
        raise ValueError(f"--H {float(H[~((H > 0) & np.isfinite(H))][0])!r} is outside the valid range (0, inf)")
    theta = np.atleast_1d(incline.theta_stop(H))
    cols: dict[str, Any] = {"H_over_d": H, "theta_stop_deg": theta}
    if si is not None:
        cols["H_mm"] = si.length_mm(H)
    params = incline.describe()
    out = record("ThetaStop", {"N": 0, "method": "k I_loc(tan theta)/A^2 = lambda_1(H), the rheology's "
                               "inverse source (Eqs. 10-11)"}, params, profiles=cols)
    emit_table(args, out, ["H_over_d"] + (["H_mm"] if si is not None else []) + ["theta_stop_deg"])
    return 0


def _eigen_hstop(incline: Any, theta: float, closed: float) -> float:
    """H_stop from the Chebyshev eigen solver (Brent on sigma_max(H) = 0); the no-flow limits are answers."""
    if math.isinf(closed) or closed == 0.0:
        return closed  # at/below theta_1 or at/above theta_2: no finite root exists
    import dataclasses

    from ngf_spectral.errors import ConvergenceError
    from ngf_spectral.solvers.eigen import hstop_chebyshev

    try:
        # to the 10 digits the table prints (--base robin:1e12 printed 7.8e-8 beside the exact 2.8e-12)
        return hstop_chebyshev(dataclasses.replace(incline, z_top=0.0).problem(theta, 1.0), rtol=1e-10)
    except ConvergenceError as exc:
        raise ValueError(f"--check at --theta {theta:g}: {exc}; hstop_over_d (the closed form) is exact") from None
