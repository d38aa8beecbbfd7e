"""``ngf-spectral froude``: Fr(H/H_stop) of the scaled consistent problem (Eq. 18)."""

from __future__ import annotations

import argparse

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.incline import froude_curve
from ngf_spectral.cli.common import print_json, print_table, write_rows_csv
from ngf_spectral.model.rheology import BETA_GLASS_BEADS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("froude", help="Froude number against R = H/H_stop of Eq. 18 (consistent rheology)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--R", type=float, nargs="+", help="values of R >= 1")
    g.add_argument("--R-range", type=float, nargs=2, metavar=("RMIN", "RMAX"), dest="R_range",
                   help="equally spaced R from RMIN to RMAX (with --points)")
    p.add_argument("--points", type=int, default=50, help="number of points in --R-range (default 50)")
    p.add_argument("--beta", type=float, default=BETA_GLASS_BEADS, help="Froude slope beta (default 0.136)")
    p.add_argument("--tol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--json", action="store_true", help="print a JSON array")
    p.add_argument("--csv", metavar="FILE", help="write the curve to a CSV file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.R is not None:
        R = np.array(args.R, dtype=float)
    else:
        lo, hi = args.R_range
        check.in_range("RMIN", lo, 1.0)
        check.in_range("RMAX", hi, lo, lo_open=True)
        pts = check.integer("points", args.points, 2, 100000)
        R = np.linspace(lo, hi, pts)
    curve = froude_curve(R, beta=args.beta, tol=args.tol)
    records = curve.as_records()
    if args.csv:
        write_rows_csv(args.csv, records, metadata={"kind": "FroudeCurve (Eq. 18)", "version": __version__,
                                                    "beta": args.beta, "tol": args.tol})
    if args.json:
        print_json(records)
    elif not args.csv:
        print_table(["R", "Fr", "g_surface", "N", "error_estimate"],
                    [[r["R"], r["Fr"], r["g_surface"], r["N"], r["error_estimate"]] for r in records])
    return 0
