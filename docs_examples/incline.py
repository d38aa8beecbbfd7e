"""One Incline for every question about a layer; a record that computes its result again."""
import json

import numpy as np

from ngf_spectral import GLASS_BEADS, Incline, JopRheology, recompute, solve_incline
from ngf_spectral.io.export import to_json

incline = Incline(JopRheology(GLASS_BEADS), z_top=0.5, base="robin:1")  # rheology (with its material), z_top, BCs
hs = incline.hstop(np.array([20.0, 24.0, 28.0]))  # vectorised: inf below theta_1, the Robin root above
theta = incline.theta_stop(10.0)  # the angle at which a 10 d layer starts to flow
assert hs.hstop_over_d[0] == np.inf and abs(incline.hstop(theta).hstop_over_d - 10.0) < 1e-9
print(hs.hstop_over_d, f"theta_stop(10 d) = {theta:.6f} deg", incline.static_rate(24.0, 5.0))

flow = solve_incline(incline, 24.0, 20.0, tol=1e-9)
record = json.loads(to_json(flow))  # material, rheology, z_top, BCs, theta, H and tol under "parameters"
again = recompute(record)  # solved again from the record alone
assert again.Fr == record["Fr"] and record["parameters"]["tol"] == 1e-9
