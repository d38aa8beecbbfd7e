"""Results to take away: plain dict, JSON and CSV, with the version and every parameter."""
import numpy as np

from ngf_spectral import GLASS_BEADS, solve_incline
from ngf_spectral.io.export import to_csv, to_json, to_record

flow = solve_incline(GLASS_BEADS, 24.0, 12.0)
record = to_record(flow, parameters=GLASS_BEADS)  # kind, results, report, version, parameters, units, profiles
print(record["version"], record["parameters"]["A"], record["Fr"], record["report"]["error_estimate"])
to_json(flow, "flow.json", parameters=GLASS_BEADS)
to_csv(flow, "flow.csv", parameters=GLASS_BEADS)  # columns z, g, shear_rate, velocity

cols = np.genfromtxt("flow.csv", delimiter=",", names=True)  # '# key: value' lines are skipped
assert (cols["velocity"] == flow.velocity).all()  # written at full precision
