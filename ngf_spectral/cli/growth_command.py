"""``ngf-spectral growth``: growth rates of the static or the flowing state."""

from __future__ import annotations

import argparse
from typing import Any

from ngf_spectral.cli.common import (
    add_command,
    add_layer_arguments,
    add_output_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    flat_scalars,
    material_parameters,
    print_json,
    print_table,
    record,
    rheology_from_args,
    rows_csv,
    write_output,
)
from ngf_spectral.model.problem import parse_bc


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
        units="growth_rates (sigma) in 1/t0, kx in 1/d, H in grain diameters d, theta in degrees",
    )
    add_layer_arguments(p)
    p.add_argument("--kx", type=float, default=0.0, help="wavenumber along the slope, in 1/d (default 0)")
    p.add_argument("--modes", type=int, default=3, help="number of growth rates (default 3)")
    p.add_argument("--state", choices=("static", "flowing"), default="static",
                   help="linearise about g = 0 (default) or about the steady flowing state")
    add_z_top_argument(p)
    add_output_arguments(p, json_help="print one JSON record instead of the table",
                         csv_help="also write one row per mode (with all parameters) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis.incline import incline_problem, solve_incline
    from ngf_spectral.solvers.eigen import spectrum

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", [args.theta])
    rheology = rheology_from_args(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    if args.state == "static":
        problem = incline_problem(rheology, args.theta, args.H, z_top=args.z_top, surface=surface, base=base)
        spec = spectrum(problem, modes=args.modes, kx=args.kx)
        flowing = None
    else:
        flow = solve_incline(rheology.material, args.theta, args.H, rheology=rheology, z_top=args.z_top,
                             surface=surface, base=base)
        state = flow.state
        if not flow.flowing and flow.coexisting_Fr is not None:
            # bistable (velocity-weakening law, H_stop < H <= H_start): rest is stable and so is the
            # flowing state beside it -- the flowing state asked for is that one
            from ngf_spectral.analysis.hysteresis import coexisting_flow
            from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

            assert isinstance(rheology, VelocityWeakeningRheology)  # only these report a coexisting flow
            state = coexisting_flow(rheology, args.theta, args.H, z_top=args.z_top, surface=surface, base=base)
        elif not flow.flowing:
            name = "H_start" if rheology.name == "weakening" else "H_stop"
            raise ValueError(f"--H {args.H:g} is not above {name} = {flow.hstop_over_d:.6g} d and no stable "
                             "flowing state exists at this H (use --state static)")
        assert state is not None
        # The range is the steady solver's, H/H_stop <= 1e5 (solve_incline refuses beyond it): the
        # spectrum reuses the state's a-priori mesh, N = 357 at 1e5, about 2 s (measured, 2 cores).
        spec = spectrum(state, modes=args.modes, kx=args.kx)
        flowing = True
    out: dict[str, Any] = spec.as_dict()
    out.update(state=args.state, theta_deg=args.theta, H_over_d=args.H, kx=args.kx,
               rheology=rheology.name, surface=surface.name, base=base.name)
    if flowing:
        out["z_top"] = args.z_top
    params = material_parameters(args)
    out.update({k: v for k, v in params.items() if k not in out})
    inputs = {"state": args.state, "theta_deg": args.theta, "H_over_d": args.H, "kx": args.kx,
              "modes": args.modes, **{k: v for k, v in params.items() if k != "version"},
              "z_top": args.z_top, "surface": surface.name, "base": base.name}
    rec = record("Spectrum", out, inputs, {"growth_rates": "1/t0", "growth_rate_errors": "1/t0"},
                 result=spec)  # incline: t0
    modes = list(zip(spec.growth_rates, spec.growth_rate_errors, spec.error_estimate, strict=True))
    if args.csv:
        scalars = {k: v for k, v in flat_scalars(rec).items() if k != "kind"}
        rows = [{**scalars, "mode": i + 1, "sigma": float(s), "sigma_error": float(a), "error_estimate": float(e)}
                for i, (s, a, e) in enumerate(modes)]
        write_output(args.csv, lambda fh: rows_csv(fh, rows))
    if args.json:
        print_json(rec)
    elif args.csv != "-":
        print(f"growth rates (1/t0) of the {args.state} state, theta = {args.theta:g} deg, H = {args.H:g} d, "
              f"N = {spec.N}")
        print_table(["mode", "sigma", "sigma_error", "error_estimate"],
                    [[i + 1, float(s), float(a), float(e)] for i, (s, a, e) in enumerate(modes)])
    return 0
