"""A rheology of a user's own, defined outside the package: a power law.

``mu_loc(I) = mu_s + c I^n``, so ``I_loc(mu) = ((mu - mu_s)/c)^(1/n)``, with
rate ``k = c`` (the linear rheology, Eq. 2 and Eq. 6, is ``n = 1``, ``c = b``).
No upper friction limit: steady flow for every ``mu > mu_s``.  Written the way
a user would: ``I_loc``, ``k``, ``mu_max`` and its own parameters; the source
``k I_loc`` is the base class's default, plus its continuation below mu_s
so that layers below theta_1 can be analysed too.
"""

from __future__ import annotations

import math

import numpy as np

from ngf_spectral import Material, Rheology


class PowerLawRheology(Rheology):
    name = "power_law"

    def __init__(self, material: Material, c: float = 0.9, n: float = 0.5) -> None:
        super().__init__(material)
        if not (c > 0 and n > 0):
            raise ValueError(f"c = {c!r} and n = {n!r} must be positive")
        self.c, self.n = float(c), float(n)

    def parameters(self) -> dict[str, float]:
        return {"c": self.c, "n": self.n}

    @property
    def mu_max(self) -> float:
        return math.inf

    def I_loc(self, mu):  # type: ignore[no-untyped-def]
        m = self._check_mu(mu)
        out = ((m - self.material.mu_s) / self.c) ** (1.0 / self.n)
        return float(out) if out.ndim == 0 else out

    def k(self, mu):  # type: ignore[no-untyped-def]
        m = self._check_mu(mu)
        out = np.full_like(m, self.c)
        return float(out) if out.ndim == 0 else out

    def source(self, mu):  # type: ignore[no-untyped-def]
        m = np.asarray(mu, dtype=float)
        if np.all(m > self.material.mu_s):
            return super().source(mu)
        # odd continuation below mu_s: negative, so rest is stable there
        d = m - self.material.mu_s
        out = self.c * np.sign(d) * (np.abs(d) / self.c) ** (1.0 / self.n)
        return float(out) if out.ndim == 0 else out


def hstop_closed_form(material: Material, c: float, n: float, theta_deg: float) -> float:
    """Eq. 11 for the power law: ``(pi A / 2) / sqrt(c ((tan theta - mu_s)/c)^(1/n))``."""
    mu = math.tan(math.radians(theta_deg))
    return 0.5 * math.pi * material.A / math.sqrt(c * ((mu - material.mu_s) / c) ** (1.0 / n))
