"""The local term of the steady fluidity equation: the one equation object every solver reads.

Every steady problem of the toolkit is ``g_zz + f(g, s) = 0`` on ``[0, H]`` with
``s = sqrt(z + z_top)`` (so the pressure is ``P ~ s^2``, Eq. 9) and the
dynamics ``g_t = kappa (g_zz + f(g, s))``.  For the paper's rheologies (Eqs. 7,
17 with Eq. 9, and the scaled Eq. 18) the local term is the quadratic ::

    f(g, s) = a g - b g^2 / s,

:class:`QuadraticLocalTerm`, which every
:class:`~ngf_spectral.model.problem.FluidityProblem` carries by default
(``problem.local_term``; ``local = None`` means exactly this).  A rheology
whose dynamics is not of that form -- e.g. the velocity-weakening law of
:mod:`ngf_spectral.model.velocity_weakening` -- gives the problem another
:class:`LocalTerm`.  The steady residual and its Jacobian, the batched chord
steps of a sweep, the spectrum of a flowing state, the method of lines and the
fold's extended system all read ``f``, ``df/dg`` and ``d^2f/dg^2`` from it, and
from nowhere else.

The solvers evaluate the term at collocation points of a depth map
``z(y)`` and need it multiplied by the metric ``z_y`` (the collocated flux
equation is ``w_y = -z_y f``).  :class:`WeightedPoints` carries ``s`` with the
weights ``z_y`` and ``z_y/s``; the second is a polynomial on the ``sqrt`` map
although ``1/s`` is singular at ``z = 0`` for ``z_top = 0``, so the quadratic
uses it instead of dividing by ``s`` (the general default multiplies ``z_y``
into ``f(g, s)``, which is finite at every collocation point, all interior).

Units are the solver's: lengths in grain diameters ``d`` (or in ``H`` for the
scaled problem), ``g`` in ``sqrt(G/d)``, ``f`` in ``g / length^2``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check

__all__ = ["LocalTerm", "QuadraticLocalTerm", "WeightedPoints", "batch_weighted_value"]


@dataclass(frozen=True, eq=False)
class WeightedPoints:
    """Where a local term is evaluated: ``s = sqrt(z + z_top)`` with the metric weights of a map.

    Attributes
    ----------
    s : ndarray
        ``sqrt(z + z_top)`` at the points.
    zy : ndarray
        ``z_y``, the metric of the map at the points.
    zy_rsq : ndarray
        ``z_y / s`` (finite where ``s -> 0`` on the ``sqrt`` map).
    """

    s: np.ndarray
    zy: np.ndarray
    zy_rsq: np.ndarray


class LocalTerm(ABC):
    """``f(g, s)`` and its derivatives in ``g``, vectorised over numpy arrays.

    Subclasses define :meth:`value` and :meth:`dg` (both elementwise in
    ``g`` and ``s``, which broadcast); :meth:`dgg` has a finite-difference
    default (it only enters Jacobians of extended systems, where it sets the
    convergence rate of Newton, never the answer).  ``f(0, s) = 0`` is
    required: ``g = 0`` (rest) solves every problem.  Instances must be
    immutable, comparable and picklable (problems compare and hash them):
    frozen dataclasses are the natural form.

    The ``weighted_*`` methods are what the collocated solvers call: the same
    quantities times the metric ``z_y`` of :class:`WeightedPoints` (a subclass
    may override them to use the weight ``z_y/s`` where ``1/s`` is singular, as
    :class:`QuadraticLocalTerm` does).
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

    # -- what the collocated solvers read ------------------------------------------
    def weighted_value(self, g: np.ndarray, at: WeightedPoints, scale: float = 1.0) -> np.ndarray:
        """``scale z_y f(g, s)`` (``scale``: e.g. the flux scale H of the collocated rows)."""
        return scale * at.zy * self.value(g, at.s)

    def weighted_dg(self, g: np.ndarray, at: WeightedPoints) -> np.ndarray:
        """``z_y df/dg (g, s)``."""
        return at.zy * np.asarray(self.dg(g, at.s), dtype=float)

    def weighted_dg_at_rest(self, at: WeightedPoints) -> np.ndarray:
        """``z_y df/dg (0, s)``: the coefficient of the static layer's linearisation (Eq. 10)."""
        return at.zy * np.asarray(self.dg(np.zeros(at.s.shape), at.s), dtype=float)

    def weighted_dgg(self, g: np.ndarray, at: WeightedPoints) -> np.ndarray:
        """``z_y d^2f/dg^2 (g, s)`` (the fold's extended system)."""
        return at.zy * np.asarray(self.dgg(g, at.s), dtype=float)

    def rate_beyond_linear(self, g: np.ndarray, at: WeightedPoints, kappa: float, a: float) -> np.ndarray:
        """``kappa (f(g, s) - a g)``: the dynamics' local rate beyond the linear part ``kappa a g``
        that the method of lines keeps in its matrix."""
        return kappa * (self.value(g, at.s) - a * g)

    def rate_beyond_linear_dg(self, g: np.ndarray, at: WeightedPoints, kappa: float, a: float) -> np.ndarray:
        """``d/dg`` of :meth:`rate_beyond_linear`: ``kappa (df/dg - a)``."""
        return kappa * (self.dg(g, at.s) - a)


@dataclass(frozen=True)
class QuadraticLocalTerm(LocalTerm):
    """The paper's local term ``a g - b g^2/s`` (Eqs. 7, 17, 18 with Eq. 9).

    What every problem carries unless given another term
    (:attr:`ngf_spectral.model.problem.FluidityProblem.local_term`).  Its
    weighted forms use the weight ``z_y/s`` instead of ``1/s`` (regular on the
    ``sqrt`` map at ``z_top = 0``), in the order of operations the solvers have
    always used, so that their numbers are unchanged to the bit.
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

    def _weights(self, at: WeightedPoints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a z_y, b z_y/s, 2 b z_y/s)`` at ``at``, kept for the last points asked about: a Newton
        solve evaluates the term ~10 times at one set of points (issue 23).  The products are
        the ones the expressions below formed every call (left to right), so the numbers are
        the same to the bit."""
        kept = self.__dict__.get("_kept")
        if kept is None or kept[0] is not at:
            kept = (at, self.a * at.zy, self.b * at.zy_rsq, 2.0 * self.b * at.zy_rsq)
            object.__setattr__(self, "_kept", kept)  # (not a field: eq, hash and repr ignore it)
        return kept[1], kept[2], kept[3]

    def __getstate__(self) -> dict[str, float]:
        return {"a": self.a, "b": self.b}  # the fields, not the kept weights

    def weighted_value(self, g: np.ndarray, at: WeightedPoints, scale: float = 1.0) -> np.ndarray:
        a_zy, b_zr, _ = self._weights(at)
        return scale * g * (a_zy - b_zr * g)  # scale g (a z_y - b (z_y/s) g)

    def weighted_dg(self, g: np.ndarray, at: WeightedPoints) -> np.ndarray:
        a_zy, _, b2_zr = self._weights(at)
        return a_zy - b2_zr * g  # a z_y - 2 b (z_y/s) g

    def weighted_dg_at_rest(self, at: WeightedPoints) -> np.ndarray:
        # not weighted_dg(0): b z_y/s may overflow where its product with g = 0 is 0
        return self.a * at.zy

    def weighted_dgg(self, g: np.ndarray, at: WeightedPoints) -> np.ndarray:
        return np.broadcast_to(-2.0 * self.b * at.zy_rsq, np.shape(g)).copy()

    def _rate_coefficient(self, at: WeightedPoints, kappa: float) -> np.ndarray:
        """``kappa b / s`` as ``kappa b (z_y/s) / z_y`` (regular on the sqrt map)."""
        return kappa * self.b * at.zy_rsq / at.zy

    def rate_beyond_linear(self, g: np.ndarray, at: WeightedPoints, kappa: float, a: float) -> np.ndarray:
        if a != self.a:
            return super().rate_beyond_linear(g, at, kappa, a)
        return -self._rate_coefficient(at, kappa) * g * g

    def rate_beyond_linear_dg(self, g: np.ndarray, at: WeightedPoints, kappa: float, a: float) -> np.ndarray:
        if a != self.a:
            return super().rate_beyond_linear_dg(g, at, kappa, a)
        return -2.0 * self._rate_coefficient(at, kappa) * g


def batch_weighted_value(terms: Sequence[LocalTerm], G: np.ndarray, at: WeightedPoints,
                         scale: float = 1.0) -> np.ndarray:
    """``scale z_y f_k(G[:, k], s)`` for a batch of terms, one column of ``G`` (shape (R, K)) each.

    One vectorised evaluation when every term is a :class:`QuadraticLocalTerm`
    (the chord steps of a sweep in R: only ``a`` and ``b`` differ), else column
    by column.
    """
    quadratics = [t for t in terms if type(t) is QuadraticLocalTerm and isinstance(t, QuadraticLocalTerm)]
    if len(quadratics) == len(terms):
        a = np.array([t.a for t in quadratics])
        b = np.array([t.b for t in quadratics])
        zy, zr = at.zy[:, None], at.zy_rsq[:, None]
        return scale * G * (a * zy - b * zr * G)
    return np.column_stack([t.weighted_value(G[:, k], at, scale) for k, t in enumerate(terms)])
