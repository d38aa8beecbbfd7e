"""``ngf-spectral reproduce``: the main job -- the paper's headline numbers."""

from __future__ import annotations

import argparse

from ..rheology import GLASS_BEADS, JopRheology, hstop_empirical
from ._common import print_table

PAPER_ANGLES_DEG = (22.5, 24.0, 25.5, 27.0, 28.5, 30.0)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="print the paper's headline numbers for glass beads")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    jop = JopRheology(GLASS_BEADS)
    print("H_stop for glass beads (mu_s=0.382, mu2=0.643, b=0.938, A=0.48, phi=0.6)")
    rows = [[t, float(jop.hstop(t)), float(hstop_empirical(t))] for t in PAPER_ANGLES_DEG]
    print_table(["theta_deg", "H_stop/d Eq.11", "H_stop/d Eq.14"], rows)
    return 0
