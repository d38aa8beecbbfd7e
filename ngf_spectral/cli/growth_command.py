"""``ngf-spectral growth``: growth rates of the static or the flowing state."""

from __future__ import annotations

import argparse

from ngf_spectral.analysis.incline import incline_problem, solve_incline
from ngf_spectral.cli.common import (
    add_layer_arguments,
    material_parameters,
    print_json,
    print_table,
    rheology_from_args,
    write_rows_csv,
)
from ngf_spectral.model.problem import parse_bc
from ngf_spectral.solvers.eigen import spectrum


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("growth", help="leading growth rates (units 1/t0) of the linearised dynamics")
    add_layer_arguments(p)
    p.add_argument("--kx", type=float, default=0.0, help="wavenumber along the slope, in 1/d (default 0)")
    p.add_argument("--modes", type=int, default=3, help="number of growth rates (default 3)")
    p.add_argument("--state", choices=("static", "flowing"), default="static",
                   help="linearise about g = 0 (default) or about the steady flowing state")
    p.add_argument("--z-top", type=float, default=0.5, dest="z_top",
                   help="surface pressure regularisation in d (flowing state; default 0.5)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--csv", metavar="FILE", help="also write one row per mode (with all parameters) to a CSV file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rheology = rheology_from_args(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    if args.state == "static":
        problem = incline_problem(rheology, args.theta, args.H, z_top=args.z_top, surface=surface, base=base)
        spec = spectrum(problem, modes=args.modes, kx=args.kx)
        flowing = None
    else:
        flow = solve_incline(rheology.material, args.theta, args.H, rheology=rheology, z_top=args.z_top,
                             surface=surface, base=base)
        if not flow.flowing:
            raise ValueError(f"H = {args.H:g} d is not above H_stop = {flow.hstop_over_d:.6g} d: "
                             "there is no flowing state (use --state static)")
        assert flow.state is not None
        spec = spectrum(flow.state.problem, flow.state, modes=args.modes, kx=args.kx)
        flowing = True
    out = spec.as_dict()
    out.update(state=args.state, theta_deg=args.theta, H_over_d=args.H, kx=args.kx, units="1/t0",
               rheology=rheology.name, surface=surface.name, base=base.name)
    if flowing:
        out["z_top"] = args.z_top
    params = material_parameters(args)
    out.update({k: v for k, v in params.items() if k not in out})
    if args.csv:
        scalars = {k: v for k, v in out.items() if not isinstance(v, list | dict)}
        write_rows_csv(args.csv, [{**scalars, "mode": i + 1, "sigma": float(s), "error_estimate": float(e)}
                                  for i, (s, e) in enumerate(zip(spec.growth_rates, spec.error_estimate,
                                                                 strict=True))])
    if args.json:
        print_json(out)
    else:
        print(f"growth rates (1/t0) of the {args.state} state, theta = {args.theta:g} deg, H = {args.H:g} d, "
              f"N = {spec.N}")
        print_table(["mode", "sigma", "error_estimate"],
                    [[i + 1, float(s), float(e)] for i, (s, e) in
                     enumerate(zip(spec.growth_rates, spec.error_estimate, strict=True))])
    return 0
