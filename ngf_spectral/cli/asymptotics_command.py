"""``ngf-spectral asymptotics``: onset and tall-layer coefficients, Eq. 18 or an incline."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ngf_spectral import validation as check
from ngf_spectral.cli.common import (
    BETA_RANGE,
    Z_TOP_DEFAULT,
    add_bc_arguments,
    add_command,
    add_material_arguments,
    add_output_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    describe_inputs,
    json_number,
    print_json,
    record,
    rheology_from_args,
    rows_csv,
    write_output,
)
from ngf_spectral.model.problem import parse_bc
from ngf_spectral.model.rheology import BETA_GLASS_BEADS

_TALL_KEYS = ("c1", "c3_2", "c2", "c3", "c4", "c5", "c6")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "asymptotics",
        help="onset slope dFr/dR and tall-layer expansion Fr = beta R - c0 + ... (Eq. 18, or an incline)",
        description="Asymptotic laws of the Froude number, derived in derivations/03_asymptotics.py. "
                    "Without --theta: the scaled consistent problem, Eq. 18 (use --beta), which has "
                    "z_top = 0 and the paper's BCs. With --theta (and --rheology, default jop): the "
                    "dimensional incline at that angle, with z_top = 0.5 d by default like every command; "
                    "the onset slope holds for any BCs and z_top, the tall-layer coefficients are "
                    "(beta_eff/beta) times those of Eq. 18 and are given for z_top = 0 and the paper's "
                    "BCs only, where that mapping is exact.",
        examples=["ngf-spectral asymptotics --json",
                  "ngf-spectral asymptotics --theta 25 --z-top 0",
                  "ngf-spectral asymptotics --theta 25 --surface robin:1"],
        units="all coefficients dimensionless (Fr and R = H/H_stop are); onset_slope_H in 1/d, "
              "hstop_over_d in grain diameters d, theta in degrees",
    )
    p.add_argument("--theta", type=float, default=None, metavar="DEG",
                   help="inclination in degrees: the dimensional incline problem")
    add_material_arguments(p)
    add_bc_arguments(p)
    # None = not given: Eq. 18 is the exact problem (z_top = 0); with --theta the default applies
    add_z_top_argument(p, default=None, extra="; Eq. 18 (no --theta) has z_top = 0")
    add_output_arguments(p, json_help="print one JSON record instead of the summary",
                         csv_help="also write the scalar results as quantity,value rows to FILE")
    # --rheology only makes sense with --theta: tell "not given" from the default
    p.set_defaults(func=run, rheology=None)


def _tall(beta: float, scale: float = 1.0) -> dict[str, Any]:
    from ngf_spectral.analysis.asymptotics import tall_layer_expansion

    t = tall_layer_expansion(beta)
    return {
        "tall_layer_offset": scale * t.c0,
        "tall_layer_coefficients": {k: scale * getattr(t, k) for k in _TALL_KEYS},
        "tall_layer_exponents": list(t.exponents),
        "tall_layer_remainder_order": t.remainder_order,
        "surface_layer_order": t.surface_order,
        "g_surface_coefficient": scale * t.g_surface_coefficient,
        "tall_layer_closed_forms": dict(t.closed_forms),
        "tall_layer_error_estimates": dict(t.error_estimates),  # relative: the scale cancels
        "surface_layer": {"h0": t.surface.h0, "D": t.surface.D, "N": t.surface.N,
                          "error_estimate": t.surface.error_estimate},
        "base_layer": {"B": list(t.base.B), "N": t.base.N, "error_estimate": list(t.base.error_estimate)},
    }


def _eq18(beta: float) -> dict[str, Any]:
    from ngf_spectral.analysis.asymptotics import onset_expansion

    on = onset_expansion(beta)
    out: dict[str, Any] = {
        "problem": "eq18", "beta": beta,
        "onset_slope": on.slope, "onset_second": on.second,
        "onset_amplitude": on.amplitude, "onset_amplitude_second": on.amplitude_second,
        "onset_profile_rate": on.profile_rate, "J3": on.J3,
        "onset_closed_forms": dict(on.closed_forms), "onset_digits": on.digits,
        "onset_error_estimate": on.error_estimate,
    }
    out.update(_tall(beta))
    out["closed_forms"] = {"onset_slope": on.closed_forms["slope"],
                           "tall_layer_offset": out["tall_layer_closed_forms"]["c0"],
                           **{k: v for k, v in out["tall_layer_closed_forms"].items() if k != "c0"}}
    return out


def _incline(args: argparse.Namespace) -> dict[str, Any]:
    from ngf_spectral.analysis.asymptotics import (
        beta_eff,
        onset_slope_jop,
        surface_shear_rate_limit,
    )

    if args.z_top is None:
        args.z_top = Z_TOP_DEFAULT
    if args.rheology is None:
        args.rheology = "jop"
    rh = rheology_from_args(args)
    surface, base = parse_bc(args.surface), parse_bc(args.base)
    on = onset_slope_jop(rh.material, args.theta, args.z_top, surface=surface, base=base, rheology=rh)
    paper = surface.name == "neumann" and base.name == "dirichlet"
    exact = paper and args.z_top == 0.0
    beff = beta_eff(rh, args.theta) if paper else None
    out: dict[str, Any] = {
        "problem": "incline", "rheology": rh.name, "theta_deg": args.theta, "z_top": args.z_top,
        "surface": surface.name, "base": base.name, "hstop_over_d": on.hstop_over_d,
        "onset_slope": on.slope_R, "onset_slope_H": on.slope_H, "onset_second": on.second_R,
        "onset_amplitude": on.amplitude, "onset_digits": on.digits, "onset_error_estimate": on.error_estimate,
        "beta_eff": beff, "maps_onto_eq18": exact,
        "closed_forms": {"onset_slope": on.closed_form,
                         "beta_eff": "(pi/5) mu sqrt(a)/b = (2/5) I_loc(mu) sqrt(phi cos theta) H_stop/d"},
    }
    if exact:
        assert beff is not None
        out.update(_tall(BETA_GLASS_BEADS, float(beff) / BETA_GLASS_BEADS))
        out["surface_shear_rate_limit"] = surface_shear_rate_limit(rh, args.theta)
    else:
        out["tall_layer_offset"] = None
        out["note"] = "tall-layer coefficients are derived for z_top = 0 and the paper's BCs only"
    return out


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested results as dotted scalar keys (the CSV rows); ``units`` left out."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if k == "units" and not prefix:
            continue
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, f"{key}."))
        elif isinstance(v, list):
            out.update(_flatten({str(i): x for i, x in enumerate(v)}, f"{key}."))
        else:
            out[key] = v
    return out


def _clean(x: Any) -> Any:
    if isinstance(x, float):
        return json_number(x) if math.isfinite(x) or math.isinf(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def run(args: argparse.Namespace) -> int:
    check_outputs(args, {"--csv": args.csv})
    if args.theta is None:
        if args.rheology is not None:
            raise ValueError("--rheology needs --theta (without it the command reports Eq. 18)")
        if args.z_top not in (None, 0.0) or args.surface != "neumann" or args.base != "dirichlet":
            raise ValueError("--z-top, --surface and --base need --theta (Eq. 18 has z_top = 0 and the "
                             "paper's BCs)")
        beta = check.in_range("--beta", args.beta if args.beta is not None else BETA_GLASS_BEADS, *BETA_RANGE)
        out = _eq18(beta)
        params: dict[str, Any] = {"problem": "eq18", "beta": beta}
    else:
        check_degrees("--theta", [args.theta])
        out = _incline(args)
        params = {"problem": "incline", "theta_deg": args.theta, **describe_inputs(args),
                  "z_top": args.z_top, "surface": out["surface"], "base": out["base"]}
    out = _clean(record("Asymptotics", out, params))
    if args.csv:
        rows = [{"quantity": k, "value": v} for k, v in _flatten(out).items()]
        write_output(args.csv, lambda fh: rows_csv(fh, rows))
    if args.json:
        print_json(out)
        return 0
    if args.csv == "-":
        return 0
    if out["problem"] == "eq18":
        print(f"Eq. 18, beta = {out['beta']:g}")
    else:
        print(f"{out['rheology']} rheology, theta = {out['theta_deg']:g} deg, z_top = {out['z_top']:g} d, "
              f"BCs {out['surface']}/{out['base']}: H_stop/d = {out['hstop_over_d']:.12g}")
        if out["beta_eff"] is not None:
            print(f"  beta_eff                 = {out['beta_eff']:.12g}")
    print(f"  onset slope dFr/dR(1)    = {out['onset_slope']:.14g}")
    if out.get("onset_second") is not None:
        print(f"  onset second coefficient = {out['onset_second']:.14g}")
    if out.get("tall_layer_offset") is not None:
        print(f"  tall layers: Fr = beta R - c0 + ...,  c0 = {out['tall_layer_offset']:.14g}")
        for k, v in out["tall_layer_coefficients"].items():
            print(f"    {k:5s} = {v:.12g}")
    elif "note" in out:
        print(f"  ({out['note']})")
    return 0
