"""``ngf-spectral froude``: Fr(H/H_stop) of the scaled consistent problem (Eq. 18)."""

from __future__ import annotations

import argparse

from ngf_spectral import validation as check
from ngf_spectral.cli.common import (
    BETA_RANGE,
    add_command,
    add_output_arguments,
    check_outputs,
    emit_table,
    record,
    warn,
)
from ngf_spectral.model.rheology import BETA_GLASS_BEADS

#: Most R of one run: each is a steady solve of about 1 ms (5000 from 1 to 1e5 took 5 s, 10^4 9 s
#: on 2 shared cores); 10^5, the former limit, ran for over a minute without a word.
POINTS_MAX = 5000


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "froude",
        help="Froude number against R = H/H_stop of Eq. 18 (consistent rheology)",
        description="The Froude number Fr = <v>/sqrt(G H) against R = H/H_stop for the consistent "
        "rheology with the exact B, where every angle collapses onto one curve: the scaled boundary-"
        "value problem Eq. 18, solved along R by continuation from the onset R = 1 (Fr = 0). "
        "Fr(R) approaches beta R - 0.2744... for tall layers (see 'ngf-spectral asymptotics').",
        examples=["ngf-spectral froude --R 1.5 2 5 100",
                  "ngf-spectral froude --R-range 1 200 --points 200 --csv fr.csv"],
        units="R = H/H_stop and Fr are dimensionless; g_surface is the scaled fluidity at the surface of Eq. 18",
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--R", type=float, nargs="+", help="values of R >= 1")
    g.add_argument("--R-range", type=float, nargs=2, metavar=("RMIN", "RMAX"), dest="R_range",
                   help="equally spaced R from RMIN to RMAX (with --points)")
    p.add_argument("--points", type=int, default=50, help=f"number of points in --R-range, at most {POINTS_MAX} (default 50)")
    p.add_argument("--beta", type=float, default=BETA_GLASS_BEADS,
                   help=f"Froude slope beta (default 0.136), in [{BETA_RANGE[0]:g}, {BETA_RANGE[1]:g}]")
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    add_output_arguments(p, json_help="print one JSON record (the curve as columns under profiles) instead of the table",
                         csv_help="also write the curve (parameters and units as # comments) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ngf_spectral.analysis.froude import froude_curve

    check_outputs(args, {"--csv": args.csv})
    beta = check.in_range("--beta", args.beta, *BETA_RANGE)
    if args.R is not None:
        if len(args.R) > POINTS_MAX:
            raise ValueError(f"--R has {len(args.R)} values, more than {POINTS_MAX} (each is a steady solve, "
                             "about 1 ms: split the curve into several runs)")
        R = np.array([check.in_range("--R", r, 1.0, check.R_MAX) for r in args.R], dtype=float)
    else:
        lo, hi = args.R_range
        check.in_range("--R-range RMIN", lo, 1.0, check.R_MAX)
        check.in_range("--R-range RMAX", hi, lo, check.R_MAX, lo_open=True)
        pts = check.integer("--points", args.points, 2, POINTS_MAX)
        R = np.linspace(lo, hi, pts)
    curve = froude_curve(R, beta=beta, tol=args.tol)
    if not curve.converged:
        warn(curve.message)
    params, scalars, cols = curve.record_parts()  # to_record(curve)'s layout
    emit_table(args, record("FroudeCurve", scalars, params, result=curve, profiles=cols),
               ["R", "Fr", "g_surface", "N", "error_estimate"])
    return 0
