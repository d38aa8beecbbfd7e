"""Subcommands of the CLI, one module each (each exposes ``register(subparsers)``).

To add a subcommand, write a module here and append it to ``COMMANDS``.
"""

from ngf_spectral.cli import (
    asymptotics_command,
    calibrate_command,
    figures_command,
    flowrule_command,
    froude_command,
    growth_command,
    hstop_command,
    hysteresis_command,
    incline_command,
    reproduce_command,
    sweep_command,
    waves_command,
    wellposed_command,
)

COMMANDS = (
    hstop_command,
    growth_command,
    incline_command,
    froude_command,
    reproduce_command,
    asymptotics_command,
    calibrate_command,
    sweep_command,
    figures_command,
    flowrule_command,
    hysteresis_command,
    waves_command,
    wellposed_command,
)
