"""The local term of the steady fluidity equation, as an object a solver can take.

Every steady problem of the toolkit is ``g_zz + f(g, s) = 0`` on ``[0, H]`` with
``s = sqrt(z + z_top)`` (so the pressure is ``P ~ s^2``, Eq. 9) and the
dynamics ``g_t = kappa (g_zz + f(g, s))``.  For the paper's rheologies (Eqs. 7,
17 with Eq. 9, and the scaled Eq. 18) the local term is the quadratic ::

    f(g, s) = a g - b g^2 / s,

which :class:`~ngf_spectral.model.problem.FluidityProblem` encodes by its
``a`` and ``b`` alone (``local = None``).  A rheology whose dynamics is not of
that form -- e.g. the velocity-weakening law of
:mod:`ngf_spectral.model.velocity_weakening` -- gives the problem a
:class:`LocalTerm` instead; the steady solver, the spectrum of a flowing state,
continuation and the method of lines then use ``f`` and ``df/dg`` from it.

Units are the solver's: lengths in grain diameters ``d`` (or in ``H`` for the
scaled problem), ``g`` in ``sqrt(G/d)``, ``f`` in ``g / length^2``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check

__all__ = ["LocalTerm", "QuadraticLocalTerm"]


class LocalTerm(ABC):
    """``f(g, s)`` and its derivatives in ``g``, vectorised over numpy arrays.

    Subclasses define :meth:`value` and :meth:`dg` (both elementwise in
    ``g`` and ``s``, which broadcast); :meth:`dgg` has a finite-difference
    default (it only enters Jacobians of extended systems, where it sets the
    convergence rate of Newton, never the answer).  ``f(0, s) = 0`` is
    required: ``g = 0`` (rest) solves every problem.  Instances must be
    immutable, comparable and picklable (problems compare and hash them):
    frozen dataclasses are the natural form.
    """

    @abstractmethod
    def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``f(g, s)``."""

    @abstractmethod
    def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``df/dg (g, s)``."""

    def dgg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``d^2 f/dg^2 (g, s)``; default: central difference of :meth:`dg`."""
        g = np.asarray(g, dtype=float)
        h = 1e-6 * np.maximum(np.abs(g), 1e-3 * np.maximum(float(np.max(np.abs(g), initial=0.0)), 1e-8))
        return (self.dg(g + h, s) - self.dg(g - h, s)) / (2.0 * h)


@dataclass(frozen=True)
class QuadraticLocalTerm(LocalTerm):
    """The paper's local term ``a g - b g^2/s`` (Eqs. 7, 17, 18 with Eq. 9) as a :class:`LocalTerm`.

    A problem with ``local = QuadraticLocalTerm(a, b)`` is the same problem as
    ``local = None`` with the same ``a`` and ``b``; the tests use it to check
    that the general-local-term branches of the solvers reproduce the
    built-in ones.
    """

    a: float
    b: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", check.real_number("a", self.a))
        object.__setattr__(self, "b", check.nonnegative("b", self.b))

    def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a * g - self.b * g * g / s

    def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a - 2.0 * self.b * g / s

    def dgg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return np.broadcast_to(-2.0 * self.b / np.asarray(s, dtype=float), np.broadcast(g, s).shape).copy()
