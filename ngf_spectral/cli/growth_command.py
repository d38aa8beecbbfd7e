"""``ngf-spectral growth``: growth rates of the static or the flowing state."""

from __future__ import annotations

import argparse
from typing import Any

from ngf_spectral.cli.common import (
    add_command,
    add_layer_arguments,
    add_output_arguments,
    add_si_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    emit_table,
    incline_from_args,
    record,
    si_from_args,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "growth",
        help="leading growth rates (units 1/t0) of the linearised dynamics",
        description="The leading growth rates sigma of small perturbations ~ exp(sigma t + i kx x) of a "
        "layer, from the Chebyshev eigenproblem of the linearised fluidity dynamics (Eqs. 7, 10): about "
        "the static state g = 0 (default; sigma_1 > 0 exactly when H > H_stop) or about the steady "
        "flowing state (--state flowing, which must exist: H > H_stop). Each rate carries an error "
        "estimate (agreement between two resolutions).",
        examples=["ngf-spectral growth --theta 24 --H 5 --modes 3",
                  "ngf-spectral growth --theta 24 --H 5 --state flowing --json"],
        units="growth_rates (sigma) and growth_rate_errors in 1/t0 (growth_rates_per_s in 1/s with --d-mm and "
              "--t0-s), kx in 1/d, H in grain diameters d, theta in degrees; error_estimate relative",
    )
    add_layer_arguments(p)
    p.add_argument("--kx", type=float, default=0.0, help="wavenumber along the slope, in 1/d (default 0)")
    p.add_argument("--modes", type=int, default=3, help="number of growth rates (default 3)")
    p.add_argument("--state", choices=("static", "flowing"), default="static",
                   help="linearise about g = 0 (default) or about the steady flowing state")
    add_z_top_argument(p)
    add_si_arguments(p, rates=True)
    add_output_arguments(p, json_help="print one JSON record instead of the table",
                         csv_help="also write one row per mode (parameters and units as # comments) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ngf_spectral.analysis.stability import NoFlowingStateError, growth_spectrum

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", [args.theta])
    incline = incline_from_args(args)
    si = si_from_args(args)
    try:
        spec = growth_spectrum(incline, args.theta, args.H, state=args.state, modes=args.modes, kx=args.kx)
    except NoFlowingStateError as exc:
        raise ValueError(f"--H {args.H:g} is not above {exc.threshold} = {exc.hstop_over_d:.6g} d and no stable "
                         "flowing state exists at this H (use --state static)") from None
    assert spec.question is not None  # growth_spectrum says what was asked
    params = {"state": args.state, "theta_deg": args.theta, "H_over_d": args.H, "kx": args.kx,
              "modes": args.modes, **incline.describe(), "tol": spec.question["tol"]}  # the question: recomputes
    # one row per mode: the rate, its absolute error and its relative estimate (as in Python)
    cols: dict[str, Any] = {"mode": np.arange(1, spec.growth_rates.size + 1), "growth_rates": spec.growth_rates,
                            "growth_rate_errors": spec.growth_rate_errors, "error_estimate": spec.error_estimate}
    if si is not None:
        params.update(G=si.G, t0_s=si.t0_s)
        if si.t0_s is not None:
            cols["growth_rates_per_s"] = si.rate_per_s(spec.growth_rates)
    rec = record("Spectrum", {"N": spec.N}, params, {"growth_rates": "1/t0", "growth_rate_errors": "1/t0"},
                 result=spec, profiles=cols)  # incline: t0
    if not args.json and args.csv != "-":
        print(f"growth rates (1/t0) of the {args.state} state, theta = {args.theta:g} deg, H = {args.H:g} d, "
              f"N = {spec.N}")
    shown = ["mode", "growth_rates", "growth_rate_errors", "error_estimate"]
    emit_table(args, rec, shown + (["growth_rates_per_s"] if "growth_rates_per_s" in cols else []))
    return 0
