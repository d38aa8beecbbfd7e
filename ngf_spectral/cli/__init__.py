"""The top layer, the command line: ``ngf-spectral SUBCOMMAND ...``.

:mod:`ngf_spectral.cli.main` assembles the subcommands (one module each,
``*_command.py``, listed in :mod:`ngf_spectral.cli.commands`) and turns input
errors into a one-line message and exit status 2.
"""

from ngf_spectral.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
