"""``ngf-spectral incline``: the steady state of one layer."""

from __future__ import annotations

import argparse

from ngf_spectral.cli.common import (
    add_command,
    add_layer_arguments,
    add_output_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    print_json,
    record,
    rheology_from_args,
    warn,
    write_output,
)
from ngf_spectral.model.problem import parse_bc


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "incline",
        help="steady flow (or rest) of a layer: Fr, surface velocity, H_stop",
        description="The steady state of a layer of thickness H on a slope at theta: for H > H_stop the "
        "flowing state (fluidity g, shear rate and velocity profiles, Froude number Fr = <v>/sqrt(G H)), "
        "reached by continuation from the bifurcation at H_stop (Eqs. 7, 9, 17, 19, 20); for "
        "H <= H_stop the static layer (flowing = false, Fr = 0). At or above theta_2 the Jop and "
        "consistent rheologies have no steady state (an error: the layer accelerates).",
        examples=["ngf-spectral incline --theta 24 --H 20",
                  "ngf-spectral incline --theta 24 --H 20 --z-top 0 --json",
                  "ngf-spectral incline --theta 24 --H 20 --csv profile.csv"],
        units="lengths (H, H_stop, z) in grain diameters d, velocities in sqrt(G d), g and shear rate in "
              "sqrt(G/d), growth rates in 1/t0, Fr dimensionless",
    )
    add_layer_arguments(p)
    add_z_top_argument(p)
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    add_output_arguments(p, json_help="print one JSON record (every input under parameters)",
                         csv_help="also write the profiles z, g, shear_rate, velocity to FILE "
                                  "(parameters as # comments)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.io.export import describe_material, to_csv

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", [args.theta])
    rheology = rheology_from_args(args)
    flow = solve_incline(rheology.material, args.theta, args.H, rheology=rheology, z_top=args.z_top,
                         surface=parse_bc(args.surface), base=parse_bc(args.base), tol=args.tol)
    if not flow.converged:
        warn(flow.shortfall)
    out = flow.as_dict()
    out.pop("version", None)  # record() puts it beside parameters, as in every command
    params = {**describe_material(rheology), "theta_deg": flow.theta_deg, "H_over_d": flow.H_over_d,
              "z_top": flow.z_top, "surface": flow.surface, "base": flow.base, "tol": args.tol}
    rec = record("InclineFlow", out, params, result=flow)
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(flow, fh, parameters=params))
    if args.json:
        print_json(rec)
    elif args.csv != "-":
        # a velocity-weakening law's threshold of rest is H_start (its H_stop is the fold, below it)
        name = "H_start" if flow.rheology == "weakening" else "H_stop"
        state = "flowing" if flow.flowing else f"static (H <= {name})"
        print(f"theta = {flow.theta_deg:g} deg, H = {flow.H_over_d:g} d, {flow.rheology} rheology: {state}")
        print(f"  {name + '/d':18s}= {flow.hstop_over_d:.12g}")
        if flow.coexisting_Fr is not None:
            print(f"  coexisting stable flow: Fr = {flow.coexisting_Fr:.12g} (bistable: the state depends on "
                  "the history; hysteresis gives H_stop)")
        print(f"  Fr = <v>/sqrt(GH) = {flow.Fr:.12g}")
        print(f"  v_surface/sqrt(Gd)= {flow.surface_velocity:.12g}")
        print(f"  N = {flow.N}, error estimate = {flow.error_estimate:.2e}")
    return 0
