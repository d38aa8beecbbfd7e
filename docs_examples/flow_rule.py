"""The closed-form flow rule Fr(H/H_stop), its bound and its inverses."""
import numpy as np

from ngf_spectral import GLASS_BEADS, JopRheology, flow_rule, flow_rule_inverse
from ngf_spectral.analysis.flow_rule import (
    REL_ERROR_BOUND,
    flow_rule_dimensional,
    flow_rule_implied,
)

R = np.array([1.5, 3.0, 10.0, 100.0])
print(flow_rule(R))                        # Fr of Eq. 18, relative error <= REL_ERROR_BOUND = 1e-6
inv = flow_rule_inverse(0.1)               # R from a measured Fr, with its propagated bound
print(f"R = {inv.R:.9g} +- {inv.error_bound:.1g}")
assert abs(flow_rule(inv.R) / 0.1 - 1) < 1e-12 and REL_ERROR_BOUND == 1e-6
jop = JopRheology(GLASS_BEADS)
d = flow_rule_dimensional(jop, 25.0, np.array([10.0, 40.0]))   # Fr(theta, H), z_top = 0, paper BCs
imp = flow_rule_implied(d.Fr[0] * np.sqrt(10.0), 10.0, 25.0, jop)  # <v> in sqrt(G d) -> H_stop and A
print(f"implied H_stop = {imp.hstop_over_d:.6g} d, A = {imp.A:.6g} +- {imp.A_error_bound:.1g}")
assert abs(imp.A - GLASS_BEADS.A) < 10 * imp.A_error_bound
