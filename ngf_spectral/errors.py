"""Exceptions of ngf_spectral.

Two tiers, as in scipy and Dedalus: bad input raises ``ValueError`` (from
:mod:`ngf_spectral._validate`) naming the parameter, the value and the valid
range; a method that cannot deliver what was asked raises a subclass of
:class:`NgfError` that carries its diagnostics.
"""

from __future__ import annotations

from typing import Any

__all__ = ["NgfError", "ConvergenceError", "NoSteadyStateError"]


class NgfError(RuntimeError):
    """Base class of the toolkit's algorithmic (not input) errors."""


class ConvergenceError(NgfError):
    """A solver could not meet its tolerance.

    Attributes
    ----------
    diagnostics : dict
        Whatever the solver knew when it gave up: the best iterate, the
        resolution ``N``, the residual history, and a ``suggestion``.
    """

    def __init__(self, message: str, **diagnostics: Any) -> None:
        suggestion = diagnostics.get("suggestion")
        full = message if suggestion is None else f"{message} (suggestion: {suggestion})"
        super().__init__(full)
        self.diagnostics: dict[str, Any] = diagnostics


class NoSteadyStateError(NgfError):
    """The physical problem has no steady state (e.g. theta >= theta_2 for the
    Jop and consistent rheologies: the layer accelerates without bound)."""


class AngleUnitWarning(UserWarning):
    """An angle below 2 degrees: almost certainly radians passed as degrees (the one rule of
    :func:`ngf_spectral.validation.angle_deg`, the CLI's too)."""
