"""Command-line interface: ``ngf-spectral SUBCOMMAND ...``.

Each subcommand lives in its own module under :mod:`ngf_spectral.commands`
and exposes ``register(subparsers)``; this module only assembles them and
turns input errors into a one-line message and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ngf_spectral._version import __version__
from ngf_spectral.cli.commands import COMMANDS
from ngf_spectral.errors import NgfError


class _Parser(argparse.ArgumentParser):
    """argparse parser whose usage errors raise instead of exiting, so that
    ``main`` can report them in one line with status 2 (also when embedded)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ngf-spectral",
        description="Nonlocal granular fluidity on inclines (Kamrin & Henann 2015): "
        "stopping heights, growth rates, steady flows, Froude numbers.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input or failure)."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args) or 0)
    except _UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except (ValueError, NgfError) as exc:
        print(f"ngf-spectral: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if isinstance(exc.code, int) else 0
