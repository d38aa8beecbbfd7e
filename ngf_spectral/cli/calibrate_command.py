"""``ngf-spectral calibrate DATA.csv``: fit A (and optionally mu_s, mu2) to H_stop(theta) data."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ngf_spectral.cli.common import (
    RADIANS_SUSPECT_DEG,
    add_bc_arguments,
    add_command,
    add_material_arguments,
    add_output_arguments,
    check_outputs,
    material_from_args,
    print_json,
    rheology_from_args,
    warn,
    write_output,
)
from ngf_spectral.io.export import UNITS

#: the parameters --fit accepts (ngf_spectral.analysis.calibrate.FITTABLE, without its import cost)
FITTABLE = ("A", "mu_s", "mu2")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "calibrate",
        help="fit the nonlocal amplitude A (and optionally mu_s, mu2) to measured H_stop(theta) data",
        description="Least-squares fit of NGF parameters to H_stop(theta) data (CSV with the columns "
        "theta_deg, hstop_over_d; '#' starts a comment). Residuals in theta at given H by default "
        "(well posed near theta_1, where H_stop diverges), or in ln H with --space H. Parameters not "
        "fitted keep the material values given (default glass beads), which also start the fit. "
        "Standard errors from the Jacobian, cov = s^2 (J^T J)^-1. An output file that is the data "
        "file is refused.",
        examples=["ngf-spectral calibrate hstop.csv",
                  "ngf-spectral calibrate hstop.csv --fit A mu_s mu2 --plot fit.png --report fit.json --csv fit.csv"],
        units="theta_deg in degrees, hstop_over_d in grain diameters d; A, mu_s, mu2 dimensionless; "
              "residuals in degrees (or in ln H with --space H)",
    )
    p.add_argument("data", metavar="DATA.csv", help="CSV file with columns theta_deg, hstop_over_d")
    p.add_argument("--fit", nargs="+", default=["A"], metavar="PARAM",
                   help="parameters to fit: any of A, mu_s, mu2 (default: A); with your own --rheology "
                        "package.module:Class also its own parameters (e.g. c n)")
    p.add_argument("--space", choices=("theta", "H"), default="theta",
                   help="residuals in theta at given H (default) or in ln H at given theta")
    p.add_argument("--sigma", type=float, default=None,
                   help="known measurement error (degrees, or relative with --space H); default: from the residuals")
    add_material_arguments(p)
    add_bc_arguments(p)
    p.add_argument("--plot", metavar="FILE", help="save the fit plot (data, fitted curve, residuals) to FILE")
    p.add_argument("--report", metavar="FILE", help="write the full JSON report to FILE")
    add_output_arguments(p, json_help="print the JSON report instead of the summary",
                         csv_help="write one row per data point (data, fit, residual) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis.calibrate import calibrate, read_hstop_csv
    from ngf_spectral.io.export import to_csv, to_record

    check_outputs(args, {"--csv": args.csv, "--report": args.report, "--plot": args.plot}, inputs=[args.data])
    data = read_hstop_csv(args.data)
    theta = [float(t) for t in data.theta_deg]
    if theta and max(theta) < RADIANS_SUSPECT_DEG:
        warn(f"every angle in {args.data!r} is below {RADIANS_SUSPECT_DEG:g} deg (largest {max(theta):g}): "
             "the theta_deg column must be in degrees; if it is in radians, multiply it by 180/pi")
    rheology: Any = args.rheology
    if ":" in args.rheology:  # a user's class: built (and its parameters checked) as everywhere on the CLI
        rheology = rheology_from_args(args)
        allowed = (*FITTABLE, *rheology.parameters())
    else:
        allowed = FITTABLE
    bad = [f for f in args.fit if f not in allowed]
    if bad:
        raise ValueError(f"--fit {bad[0]!r} is not one of {', '.join(allowed)}")
    result = calibrate(data, fit=args.fit, material=material_from_args(args), rheology=rheology,
                       surface=args.surface, base=args.base, space=args.space, sigma=args.sigma)
    report = to_record(result)
    units = report.setdefault("units", {})
    for k in ("theta_deg", "hstop_over_d"):
        units.setdefault(k, UNITS[k])
    if args.report:
        write_output(args.report, lambda fh: fh.write(json.dumps(report, indent=2, allow_nan=False) + "\n"),
                     "--report")
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(result, fh))
    if args.plot:
        from ngf_spectral.plotting.calibration_figure import plot_calibration
        from ngf_spectral.plotting.style import close_figure

        fig = plot_calibration(result)
        try:
            fig.savefig(args.plot, dpi=120)
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot save --plot {args.plot!r}: {exc}") from None
        finally:
            close_figure(fig)
    if args.json:
        print_json(report)
    elif args.csv != "-":
        print(result.summary())
    return 0
