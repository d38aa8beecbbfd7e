"""Your own rheology through the same door: a power law mu_loc(I) = mu_s + c I^n."""
import math

import numpy as np

from ngf_spectral import GLASS_BEADS, Rheology, incline_problem, solve_incline, spectrum


class PowerLaw(Rheology):
    """I_loc = ((mu - mu_s)/c)^(1/n), rate k = c; steady flow for every mu > mu_s."""

    def __init__(self, material, c=0.9, n=0.5):
        super().__init__(material)
        self.c, self.n = float(c), float(n)

    def parameters(self):  # its own parameters: rebuilt, exported and fitted by name
        return {"c": self.c, "n": self.n}

    @property
    def mu_max(self):
        return math.inf

    def I_loc(self, mu):
        m = self._check_mu(mu)
        return ((m - self.material.mu_s) / self.c) ** (1.0 / self.n)

    def k(self, mu):
        return np.full_like(self._check_mu(mu), self.c)


rh = PowerLaw(GLASS_BEADS)                       # the default source k I_loc comes from Rheology
hs = rh.hstop(26.0)                               # Eq. 11 for this rheology
mu = math.tan(math.radians(26.0))
assert math.isclose(hs, 0.5 * math.pi * 0.48 / math.sqrt(0.9 * ((mu - 0.382) / 0.9) ** 2), rel_tol=1e-14)
flow = solve_incline(rh, 26.0, 4 * hs)            # the rheology object carries its material
print(f"power law: H_stop = {hs:.6g} d, Fr(4 H_stop) = {flow.Fr:.6g}, N = {flow.N}")
sigma = spectrum(flow, modes=1).leading
assert flow.flowing and sigma < 0                 # the flowing state is stable
print(rh.with_parameters(n=0.7, A=0.6))           # a changed copy: PowerLaw(Material(..., A=0.6, ...), c=0.9, n=0.7)
try:
    solve_incline(GLASS_BEADS.replace(A=0.9), 26.0, 10.0, rheology=rh)
except ValueError as exc:
    print(exc)  # material = ... conflicts with rheology.material = ...: give the rheology object alone
assert incline_problem(rh, 26.0, 10.0).a > 0
