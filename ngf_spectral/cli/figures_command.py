"""``ngf-spectral figures [--out DIR]``: the same main job as ``reproduce`` (an alias)."""

from __future__ import annotations

import argparse

from ngf_spectral.cli.reproduce_command import add_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("figures", help="regenerate every figure (PNG + PDF) and print the headline numbers "
                       "(same as reproduce)")
    add_arguments(p)
