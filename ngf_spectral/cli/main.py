"""Command-line interface: ``ngf-spectral SUBCOMMAND ...``.

Each subcommand lives in its own module under :mod:`ngf_spectral.cli`
(listed in :mod:`ngf_spectral.cli.commands`) and exposes ``register(subparsers)``;
this module only assembles them and keeps the CLI's contract: a result on stdout and
exit status 0, or exactly one line on stderr and exit status 2 -- for bad input and for a
failed write (a full disk, an unwritable directory); an unexpected exception (a bug)
is one line too, with exit status 1.  A
closed pipe (``ngf-spectral hstop ... | head -1``) ends the program quietly, as it
does a well-behaved Unix tool; Ctrl-C prints one line and exits with 130.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings
from collections.abc import Sequence

from ngf_spectral._version import __version__
from ngf_spectral.blas import blas_capped
from ngf_spectral.cli import common
from ngf_spectral.cli.commands import COMMANDS
from ngf_spectral.errors import AngleUnitWarning, NgfError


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
        "stopping heights, growth rates, steady flows, Froude numbers. Angles in degrees, lengths "
        "in grain diameters d; every command prints a table, or JSON with --json, or CSV with --csv.",
        epilog="'ngf-spectral COMMAND --help' describes a command, with an example and the units.",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        module.register(sub)
    common.store_once_everywhere(parser)
    return parser


#: The library's parameter names and the CLI flags that set them: an error about ``theta_deg``
#: names ``--theta (theta_deg)`` on the command line.
FLAGS = {"theta_deg": "--theta", "theta": "--theta", "H_over_d": "--H", "H": "--H", "z_top": "--z-top", "mu_s": "--mu-s", "mu2": "--mu2",
         "b": "--b", "A": "--A", "phi": "--phi", "B": "--B-const", "tol": "--tol", "kx": "--kx",
         "modes": "--modes", "workers": "--workers", "sigma": "--sigma", "v_mean": "--v-mean",
         "delta_mu": "--delta-mu", "width": "--width", "beta": "--beta"}
_NAMED = re.compile(r"^(ngf-spectral: error: )([A-Za-z_]\w*)( = | must )")


def _with_flag(message: str) -> str:
    m = _NAMED.match(message)
    if m and m.group(2) in FLAGS:
        name, flag = m.group(2), FLAGS[m.group(2)]
        label = flag if flag == f"--{name}" else f"{flag} ({name})"
        return f"{m.group(1)}{label}{message[m.end(2):]}"
    return message


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                      file: object = None, line: str | None = None) -> None:
    """Python warnings (numpy's RuntimeWarning, ...) as one line each, with the command's own."""
    if issubclass(category, AngleUnitWarning):  # said already, with the flag's name (check_degrees)
        return
    common.warn(f"{category.__name__}: {' '.join(str(message).split())}")


def _error(message: str) -> int:
    notes = "".join(f"; note: {w}" for w in common.WARNINGS)
    text = " ".join(f"{message}{notes}".split())  # one line, whatever the message held
    print(text, file=sys.stderr)
    return 2


def _quiet_broken_pipe() -> int:
    # the reader went away (| head): no traceback, and no second error when Python flushes
    # stdout at exit -- point it at /dev/null (the recipe of the Python docs, "signal")
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
    return 141  # 128 + SIGPIPE, what a shell reports for a tool ended by the closed pipe


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input or failure)."""
    common.WARNINGS.clear()
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    try:
        # Building the parser imports every command module (scipy among them): on a loaded
        # machine that takes seconds, and a Ctrl-C then must still end in one line, status 130.
        parser = build_parser()
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        status = int(blas_capped(args.func)(args) or 0)  # one BLAS thread: faster and reproducible
        sys.stdout.flush()  # a write failure (full disk) must surface here, not at exit
        for w in common.WARNINGS:
            print(f"ngf-spectral: warning: {w}", file=sys.stderr)
        return status
    except _UsageError as exc:
        return _error(str(exc))
    except (ValueError, NgfError) as exc:
        return _error(_with_flag(f"ngf-spectral: error: {exc}"))
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if isinstance(exc.code, int) else 0
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except KeyboardInterrupt:
        _error("ngf-spectral: interrupted")
        return 130
    except OSError as exc:  # writing stdout failed: ENOSPC, EIO, ...
        return _error(f"ngf-spectral: error: cannot write the output: {exc.strerror or exc}")
    except (ArithmeticError, MemoryError, RecursionError) as exc:
        return _error(f"ngf-spectral: error: the computation failed ({type(exc).__name__}: {exc}); "
                      "the inputs are probably too extreme")
    except Exception as exc:  # noqa: BLE001 -- one line, never a traceback; status 1 marks a bug
        _error(f"ngf-spectral: internal error: {type(exc).__name__}: {exc} (please report it)")
        return 1
