"""``ngf-spectral figures [--out DIR]``: the same main job as ``reproduce`` (an alias)."""

from __future__ import annotations

import argparse

from ngf_spectral.cli.common import add_command
from ngf_spectral.cli.reproduce_command import DESCRIPTION, UNITS_TEXT, add_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "figures", help="regenerate every figure (PNG + PDF) and print the headline numbers "
                    "(same as reproduce)", description="An alias of 'ngf-spectral reproduce'. " + DESCRIPTION,
                    examples=["ngf-spectral figures --out figures", "ngf-spectral figures --only fig2b_hstop"],
                    units=UNITS_TEXT)
    add_arguments(p)
