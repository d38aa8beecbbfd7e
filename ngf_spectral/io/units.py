"""SI values of the toolkit's scaled quantities, once the grain size d (and G, t0) have values.

The steady problem is solved in units of d for lengths, ``sqrt(G d)`` for velocities and
``t0`` for time (docs/design.md, section 1): rho_s, G and t0 drop out.  A user with a real
material wants millimetres and metres per second; :class:`SIUnits` converts, and names each
SI quantity the one way every command and record uses (:data:`SI_UNITS`):

==========================  =================================  ========
key                         from                               unit
==========================  =================================  ========
``hstop_mm``                ``hstop_over_d * d``               mm
``H_mm``                    ``H_over_d * d``                   mm
``surface_velocity_m_s``    ``surface_velocity * sqrt(G d)``   m/s
``mean_velocity_m_s``       ``Fr * sqrt(G H)``                 m/s
``flux_m2_s``               ``Fr * sqrt(G H) * H`` (per width)  m^2/s
``growth_rates_per_s``      ``growth_rates / t0``              1/s
==========================  =================================  ========

Growth rates need ``t0`` in seconds, which the model does not fix (it is a microscopic time,
of order ``sqrt(d/G)``); they are converted only when it is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check

__all__ = ["SIUnits", "SI_UNITS", "STANDARD_GRAVITY"]

#: m/s^2, the default G.
STANDARD_GRAVITY = 9.81

#: Unit of every SI key a record may carry (merged into io.export.UNITS).
SI_UNITS: dict[str, str] = {
    "hstop_mm": "mm", "hstart_mm": "mm", "H_mm": "mm", "surface_velocity_m_s": "m/s", "mean_velocity_m_s": "m/s",
    "flux_m2_s": "m^2/s (per unit width)", "growth_rates_per_s": "1/s", "d_m": "m", "G": "m/s^2", "t0_s": "s",
}


@dataclass(frozen=True)
class SIUnits:
    """Conversions to SI for grains of diameter ``d_m`` (m) under gravity ``G`` (m/s^2), time scale ``t0_s`` (s)."""

    d_m: float
    G: float = STANDARD_GRAVITY
    t0_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "d_m", check.positive("d", self.d_m))
        object.__setattr__(self, "G", check.positive("G", self.G))
        if self.t0_s is not None:
            object.__setattr__(self, "t0_s", check.positive("t0", self.t0_s))

    def describe(self) -> dict[str, Any]:
        """The inputs of the conversion, for a record's parameters."""
        return {"d_m": self.d_m, "G": self.G, "t0_s": self.t0_s}

    def length_mm(self, over_d: Any) -> Any:
        """A length in d, in millimetres (inf stays inf)."""
        return _same_kind(np.asarray(over_d, dtype=float) * self.d_m * 1e3)

    def velocity_m_s(self, over_sqrt_gd: Any) -> Any:
        """A velocity in ``sqrt(G d)``, in m/s."""
        return _same_kind(np.asarray(over_sqrt_gd, dtype=float) * math.sqrt(self.G * self.d_m))

    def mean_velocity_m_s(self, Fr: Any, H_over_d: Any) -> Any:
        """``<v> = Fr sqrt(G H)`` in m/s (Eq. 20)."""
        H = np.asarray(H_over_d, dtype=float) * self.d_m
        return _same_kind(np.asarray(Fr, dtype=float) * np.sqrt(self.G * H))

    def flux_m2_s(self, Fr: Any, H_over_d: Any) -> Any:
        """Volume flux per unit width ``q = <v> H = Fr sqrt(G H) H`` in m^2/s."""
        H = np.asarray(H_over_d, dtype=float) * self.d_m
        return _same_kind(np.asarray(Fr, dtype=float) * np.sqrt(self.G * H) * H)

    def rate_per_s(self, over_t0: Any) -> Any:
        """A growth rate in 1/t0, in 1/s; None when ``t0_s`` has no value."""
        if self.t0_s is None:
            return None
        return _same_kind(np.asarray(over_t0, dtype=float) / self.t0_s)


def _same_kind(x: np.ndarray) -> Any:
    return float(x) if x.ndim == 0 else x
