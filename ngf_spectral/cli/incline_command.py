"""``ngf-spectral incline``: the steady state of one layer."""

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
    incline_from_args,
    print_json,
    si_from_args,
    warn,
    write_output,
)
from ngf_spectral.io.units import SI_UNITS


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
              "sqrt(G/d), growth rates in 1/t0, Fr dimensionless; with --d-mm also hstop_mm, H_mm (mm), "
              "surface_velocity_m_s, mean_velocity_m_s (m/s) and flux_m2_s (m^2/s per unit width)",
    )
    add_layer_arguments(p)
    add_z_top_argument(p)
    add_si_arguments(p)
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    add_output_arguments(p, json_help="print one JSON record (every input under parameters)",
                         csv_help="also write the profiles z, g, shear_rate, velocity to FILE "
                                  "(parameters as # comments)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.io.export import to_csv, to_record

    check_outputs(args, {"--csv": args.csv})
    check_degrees("--theta", [args.theta])
    incline = incline_from_args(args)
    si = si_from_args(args)
    flow = solve_incline(incline, args.theta, args.H, tol=args.tol)
    if not flow.converged:
        warn(flow.shortfall)
    # the record is to_record(flow)'s (the incline, theta, H and tol under parameters: it recomputes);
    # the profiles go to --csv
    rec = to_record(flow, profiles=False)
    if si is not None:
        rec.update(si_values(si, flow))
        rec["parameters"]["G"] = si.G
        rec["units"].update({k: SI_UNITS[k] for k in ("hstop_mm", "H_mm", "surface_velocity_m_s",
                                                      "mean_velocity_m_s", "flux_m2_s", "G")})
    if args.csv:
        write_output(args.csv, lambda fh: to_csv(flow, fh))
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
        if si is not None:
            print(f"  H_stop            = {rec['hstop_mm']:.12g} mm")
            print(f"  <v>               = {rec['mean_velocity_m_s']:.12g} m/s")
            print(f"  v_surface         = {rec['surface_velocity_m_s']:.12g} m/s")
            print(f"  flux q = <v> H    = {rec['flux_m2_s']:.12g} m^2/s")
        print(f"  N = {flow.N}, error estimate = {flow.error_estimate:.2e}")
    return 0


def si_values(si: Any, flow: Any) -> dict[str, Any]:
    """The flow's SI values (:class:`~ngf_spectral.io.units.SIUnits`)."""
    return {"hstop_mm": si.length_mm(flow.hstop_over_d), "H_mm": si.length_mm(flow.H_over_d),
            "surface_velocity_m_s": si.velocity_m_s(flow.surface_velocity),
            "mean_velocity_m_s": si.mean_velocity_m_s(flow.Fr, flow.H_over_d),
            "flux_m2_s": si.flux_m2_s(flow.Fr, flow.H_over_d)}
