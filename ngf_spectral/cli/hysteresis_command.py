"""``ngf-spectral hysteresis``: H_start and H_stop of a velocity-weakening layer (issue 13)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ngf_spectral.cli.common import (
    GLASS_BEADS,
    add_bc_arguments,
    add_command,
    add_output_arguments,
    add_si_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    emit_table,
    material_from_args,
    record,
    si_from_args,
)
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import parse_bc


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "hysteresis",
        help="H_start and H_stop/d of a layer with a velocity-weakening local law (delta_mu > 0)",
        description="Hysteresis from one nonlocal model: the Jop law with a dip of depth delta_mu below "
        "mu_s (ngf_spectral.model.velocity_weakening). H_start is the thickness above which a layer at "
        "rest is linearly unstable (the paper's eigenproblem, Eq. 11 for the default BCs; inf at or below "
        "theta_1); H_stop is the thinnest layer with a flowing steady state, the fold of the flowing "
        "branch constructed from a thick layer (a homotopy from the Jop law) and solved for directly (error "
        "bound from two resolutions; inf below the Maxwell angle and theta_1, where no layer flows; "
        "'unknown', with exit status 2, at an angle whose branch could not be constructed). --delta-mu 0 is the paper's model: H_start = H_stop = Eq. 11. Each record also "
        "gives the thick-layer angles: theta_start_inf_deg = arctan mu_s and theta_maxwell_deg, below "
        "which thick flowing layers stop (a Maxwell condition on the base boundary layer; above "
        "theta_stop_inf_deg = arctan(mu_s - delta_mu)).",
        examples=["ngf-spectral hysteresis --theta 22 24 26 --delta-mu 0.02 --json",
                  "ngf-spectral hysteresis --theta 24 --delta-mu 0 --base robin:1"],
        units="theta in degrees; hstart_over_d, hstop_over_d and their errors in grain diameters d",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG",
                   help="inclination angles in degrees, in (0, 90)")
    p.add_argument("--delta-mu", type=float, default=0.02, dest="delta_mu", metavar="DMU",
                   help="depth of the friction minimum below mu_s (default 0.02; 0 = the Jop law)")
    p.add_argument("--width", type=float, default=1.0,
                   help="weakening scale I_w b/delta_mu, in [0.05, 20] (default 1)")
    p.add_argument("--mu-s", type=float, default=None, help=f"static friction (default {GLASS_BEADS.mu_s})")
    p.add_argument("--mu2", type=float, default=None, help=f"limiting friction (default {GLASS_BEADS.mu2})")
    p.add_argument("--b", type=float, default=None, help=f"rheology slope b (default {GLASS_BEADS.b})")
    p.add_argument("--A", type=float, default=None, help=f"nonlocal amplitude (default {GLASS_BEADS.A})")
    p.add_argument("--phi", type=float, default=None, help=f"packing fraction (default {GLASS_BEADS.phi})")
    add_z_top_argument(p)
    add_bc_arguments(p)
    add_si_arguments(p)
    add_output_arguments(p, json_help="print one JSON record (the angles as columns under profiles) instead of "
                         "a table", csv_help="also write the rows (parameters and units as # comments) to FILE")
    p.set_defaults(func=run)


def _rheology(args: argparse.Namespace) -> Any:
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    material = material_from_args(args)
    dm, w = args.delta_mu, args.width
    if not (isinstance(dm, float) and 0.0 <= dm < material.mu_s):
        raise ValueError(f"--delta-mu = {dm!r} is outside the valid range [0, mu_s = {material.mu_s:g})")
    if not (isinstance(w, float) and 0.05 <= w <= 20.0):
        raise ValueError(f"--width = {w!r} is outside the valid range [0.05, 20]")
    return VelocityWeakeningRheology(material, dm, w)


def run(args: argparse.Namespace) -> int:
    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", args.theta)
    for t in args.theta:
        if not (math.isfinite(t) and 0 < t < 90):
            raise ValueError(f"--theta = {t!r} is outside the valid range (0, 90)")
    if not (math.isfinite(args.z_top) and 0 <= args.z_top <= 1e3):
        raise ValueError(f"--z-top = {args.z_top!r} is outside the valid range [0, 1000]")
    rh = _rheology(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    from ngf_spectral.analysis.hysteresis import maxwell_angle, unknown_or_point
    from ngf_spectral.analysis.spec import Incline

    theta_M = maxwell_angle(rh)[0] if surface.ell != 0 and base.ell == 0 else math.nan
    si = si_from_args(args)
    params: dict[str, Any] = Incline(rh, args.z_top, surface, base).describe()
    rows: list[dict[str, Any]] = []
    unknown: list[str] = []
    for theta in args.theta:
        pt = unknown_or_point(rh, theta, z_top=args.z_top, surface=surface, base=base)
        if not pt.converged:
            # a failed search is not an answer: never a NaN (or a confident inf) in the table; the
            # other angles are still answered and the exit status says one was not
            unknown.append(f"--theta {theta:g}: H_stop not determined ({pt.message})")
        hstop: Any = pt.hstop_over_d if pt.converged else "unknown"
        rows.append({"theta_deg": theta, "hstart_over_d": pt.hstart_over_d, "hstop_over_d": hstop,
                     "hstart_error": pt.hstart_error, "hstop_error": pt.hstop_error if pt.converged else "unknown",
                     "method": pt.method, "converged": pt.converged, "N": pt.N})
        if si is not None:
            rows[-1].update(hstart_mm=si.length_mm(pt.hstart_over_d),
                            hstop_mm=si.length_mm(pt.hstop_over_d) if pt.converged else "unknown")
    scalars = {"theta_start_inf_deg": rh.theta_start_inf_deg, "theta_stop_inf_deg": rh.theta_stop_inf_deg,
               "theta_maxwell_deg": theta_M if math.isfinite(theta_M) else None}
    # one shape for every tabular command: one row per angle, as columns under profiles
    columns = {k: [r[k] for r in rows] for k in rows[0]}
    rec = record("HysteresisCurves", scalars, params, profiles=columns)
    emit_table(args, rec, ["theta_deg", "hstart_over_d", "hstop_over_d"]
               + (["hstart_mm", "hstop_mm"] if si is not None else []) + ["method"])
    if unknown:
        raise ConvergenceError("; ".join(unknown) + " (the other angles are answered above)")
    return 0
