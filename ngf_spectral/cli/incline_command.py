"""``ngf-spectral incline``: the steady state of one layer."""

from __future__ import annotations

import argparse

from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.cli.common import (
    add_layer_arguments,
    print_json,
    rheology_from_args,
    write_output,
)
from ngf_spectral.io.export import describe_material, to_csv
from ngf_spectral.model.problem import parse_bc


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("incline", help="steady flow (or rest) of a layer: Fr, surface velocity, H_stop")
    add_layer_arguments(p)
    p.add_argument("--z-top", type=float, default=0.5, dest="z_top",
                   help="surface pressure regularisation in d (default 0.5, the paper's; 0 = exact)")
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--json", action="store_true", help="print JSON (with every input under parameters)")
    p.add_argument("--csv", metavar="FILE",
                   help="also write the profiles z, g, shear_rate, velocity as CSV (parameters as # comments)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rheology = rheology_from_args(args)
    flow = solve_incline(rheology.material, args.theta, args.H, rheology=rheology, z_top=args.z_top,
                         surface=parse_bc(args.surface), base=parse_bc(args.base), tol=args.tol)
    out = flow.as_dict()
    out["units"] = {"H_over_d": "d", "surface_velocity": "sqrt(G d)", "static_growth_rate": "1/t0"}
    params = {**describe_material(rheology), "theta_deg": flow.theta_deg, "H_over_d": flow.H_over_d,
              "z_top": flow.z_top, "surface": flow.surface, "base": flow.base, "tol": args.tol}
    out["parameters"] = params
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(flow, fh, parameters=params))
    if args.json:
        print_json(out)
    else:
        state = "flowing" if flow.flowing else "static (H <= H_stop)"
        print(f"theta = {flow.theta_deg:g} deg, H = {flow.H_over_d:g} d, {flow.rheology} rheology: {state}")
        print(f"  H_stop/d          = {flow.hstop_over_d:.12g}")
        print(f"  Fr = <v>/sqrt(GH) = {flow.Fr:.12g}")
        print(f"  v_surface/sqrt(Gd)= {flow.surface_velocity:.12g}")
        print(f"  N = {flow.N}, error estimate = {flow.error_estimate:.2e}")
    return 0
