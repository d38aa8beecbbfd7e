"""Constants shared by the asymptotic analyses of Eq. 18."""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["OMEGA", "SQRT3", "C_BASE", "frozen_forms", "beta_eff_from_coefficients"]

#: omega = pi/2: the critical wavenumber of Eq. 18 (H_stop = pi/(2 sqrt a), Eq. 11)
OMEGA = 0.5 * math.pi
SQRT3 = math.sqrt(3.0)
#: tanh c = 1/sqrt(3): the base-layer solution is 1 - Y0 = (3/2) sech^2(X/2 + c)
C_BASE = math.atanh(1.0 / SQRT3)


def frozen_forms(d: Mapping[str, str]) -> Mapping[str, str]:
    """A read-only copy of a table of closed forms."""
    return MappingProxyType(dict(d))


def beta_eff_from_coefficients(a: float, b: float, mu: float) -> float:
    """``beta_eff = (pi/5) mu sqrt(a)/b``: the tall-layer Froude slope of the steady coefficients (a, b)."""
    return 0.2 * math.pi * mu * math.sqrt(a) / b
