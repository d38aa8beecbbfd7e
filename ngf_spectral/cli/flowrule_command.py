"""``ngf-spectral flowrule``: the closed-form flow rule Fr(H/H_stop), its inverse and its dimensional form."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.cli.common import (
    add_command,
    add_material_arguments,
    add_output_arguments,
    add_si_arguments,
    check_outputs,
    emit_table,
    print_json,
    record,
    rheology_from_args,
    rows_csv,
    si_from_args,
    write_output,
)
from ngf_spectral.model.rheology import BETA_GLASS_BEADS


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "flowrule",
        help="closed-form flow rule Fr(H/H_stop) with its error bound (--R), inverse (--Fr), dimensional (--theta/--H)",
        description="Fr_rule(R) = beta (R - 1) P(u)/S(u), u = R^(-1/2): relative error <= 1e-6 "
                    "against Eq. 18 for every R >= 1.  --R evaluates it, --Fr inverts it, --theta with --H "
                    "gives the dimensional rule beta_eff(theta) F(H/H_stop) (z_top = 0, paper BCs); adding "
                    "--v-mean gives the H_stop and nonlocal amplitude A that a measured mean velocity implies.",
        examples=["ngf-spectral flowrule --R 1.5 3 10 --json", "ngf-spectral flowrule --Fr 0.1 0.5",
                  "ngf-spectral flowrule --theta 25 --H 10 20 40",
                  "ngf-spectral flowrule --theta 25 --H 20 --v-mean 3.0"],
        units="R = H/H_stop, Fr_rule and the relative bound dimensionless (error_bound absolute, in Fr or R); "
              "H and H_stop in grain diameters d; v_mean in sqrt(G d); angles in degrees",
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--R", type=float, nargs="+", help="values of R = H/H_stop >= 1")
    g.add_argument("--Fr", type=float, nargs="+", help="Froude numbers >= 0 to invert (gives R)")
    g.add_argument("--theta", type=float, metavar="DEG", help="inclination in degrees (with --H)")
    p.add_argument("--H", type=float, nargs="+", metavar="H_OVER_D", help="layer thicknesses in d (with --theta)")
    p.add_argument("--v-mean", type=float, default=None, dest="v_mean", metavar="V",
                   help="measured mean velocity in sqrt(g d) (with --theta and one --H): the implied H_stop and A")
    add_material_arguments(p)
    add_si_arguments(p)
    add_output_arguments(p, json_help="print one JSON record instead of the table",
                         csv_help="also write the table's rows to FILE")
    p.set_defaults(func=run)


def _beta(args: argparse.Namespace) -> float:
    return BETA_GLASS_BEADS if args.beta is None else args.beta


def run(args: argparse.Namespace) -> int:
    # the rule's module loads scipy: imported when the command runs, not when the CLI starts
    from ngf_spectral.analysis.flow_rule import (
        REL_ERROR_BOUND,
        flow_rule,
        flow_rule_dimensional,
        flow_rule_error_bound,
        flow_rule_implied,
        flow_rule_inverse,
    )
    from ngf_spectral.io.export import describe_material

    if args.theta is None and args.H is not None:
        raise ValueError("--H needs --theta (the dimensional rule)")
    if args.v_mean is not None and (args.theta is None or args.H is None or len(args.H) != 1):
        raise ValueError("--v-mean needs --theta and exactly one --H")
    check_outputs(args, {"--csv": args.csv})
    out: dict[str, Any] = {"rel_error_bound": REL_ERROR_BOUND}
    if args.beta is not None:
        check.positive("--beta", args.beta)
    if args.R is not None:
        beta = _beta(args)
        R = np.array([check.in_range("--R", r, 1.0, math.inf, hi_open=True) for r in args.R])
        fr = np.atleast_1d(flow_rule(R, beta))
        eb = np.atleast_1d(flow_rule_error_bound(R, beta))
        params = {"beta": beta}
        header, cols = ["R", "Fr_rule", "error_bound"], [R, fr, eb]
    elif args.Fr is not None:
        beta = _beta(args)
        Fr = [check.in_range("--Fr", f, 0.0, math.inf, hi_open=True) for f in args.Fr]
        inv = flow_rule_inverse(np.array(Fr), beta)
        Rv, eb = np.atleast_1d(inv.R), np.atleast_1d(inv.error_bound)
        out.update(converged=inv.converged)
        params = {"beta": beta}
        header, cols = ["Fr", "R", "error_bound"], [np.array(args.Fr), Rv, eb]
    else:
        if args.H is None:
            raise ValueError("--theta needs --H (layer thicknesses in d)")
        rheology = rheology_from_args(args)
        params = {}
        lo, hi = rheology.theta_range_deg
        check.in_range("--theta", args.theta, lo, hi, lo_open=True, hi_open=True)
        for h in args.H:
            check.positive("--H", h)
        if args.v_mean is not None:
            check.positive("--v-mean", args.v_mean)
            imp = flow_rule_implied(args.v_mean, args.H[0], args.theta, rheology)
            out.update(theta_deg=imp.theta_deg, H_over_d=imp.H_over_d, v_mean=imp.v_mean, Fr=imp.Fr, R=imp.R,
                       hstop_over_d=imp.hstop_over_d, A=imp.A, R_error_bound=imp.R_error_bound,
                       hstop_error_bound=imp.hstop_error_bound, A_error_bound=imp.A_error_bound,
                       converged=imp.converged, z_top=0.0)
            if args.csv:
                write_output(args.csv, lambda fh: rows_csv(fh, [out]))
            if args.json:
                print_json(record("FlowRuleImplied", out, describe_material(rheology)))
            elif args.csv != "-":
                print(f"Fr = {imp.Fr:.10g}: R = {imp.R:.10g} +- {imp.R_error_bound:.2g}, "
                      f"H_stop/d = {imp.hstop_over_d:.10g} +- {imp.hstop_error_bound:.2g}, "
                      f"A = {imp.A:.10g} +- {imp.A_error_bound:.2g} ({rheology.name} rheology, z_top = 0)")
            return 0
        d = flow_rule_dimensional(rheology, args.theta, np.array(args.H, dtype=float))
        R, fr, eb = (np.atleast_1d(x) for x in (d.R, d.Fr, d.error_bound))
        out.update(hstop_over_d=d.hstop_over_d, beta_eff=d.beta_eff)
        params.update(describe_material(rheology), theta_deg=d.theta_deg, z_top=0.0)
        header, cols = ["H_over_d", "R", "Fr_rule", "error_bound"], [np.array(args.H), R, fr, eb]
        si = si_from_args(args)
        if si is not None:
            header += ["mean_velocity_m_s", "flux_m2_s"]
            cols += [si.mean_velocity_m_s(fr, cols[0]), si.flux_m2_s(fr, cols[0])]
            params["G"] = si.G
    # one shape for every tabular command: the table as columns under profiles
    columns = {h: np.asarray(c, dtype=float) for h, c in zip(header, cols, strict=True)}
    rec = record("FlowRule", out, params, {"error_bound": "absolute, in the units of the result"}, profiles=columns)
    emit_table(args, rec, header)
    if args.theta is not None and not args.json and args.csv != "-":
        # the other commands default to z_top = d/2, which differs by ~z_top/H: say which this is
        print("z_top = 0 (the closed-form rule's; incline, froude and the others default to 0.5 d)")
    return 0
