"""Subcommands of the CLI, one module each (each exposes ``register(subparsers)``).

To add a subcommand, write a module here and append it to ``COMMANDS``.
"""

from . import asymptotics, calibrate, figures, froude, growth, hstop, incline, reproduce, sweep

COMMANDS = (hstop, growth, incline, froude, reproduce, asymptotics, calibrate, sweep, figures)
