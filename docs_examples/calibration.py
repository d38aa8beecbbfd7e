"""Calibrating the nonlocal amplitude A from H_stop(theta) data."""
from pathlib import Path

import numpy as np

from ngf_spectral import GLASS_BEADS
from ngf_spectral.analysis.calibrate import calibrate, theta_stop
from ngf_spectral.plotting.calibration_figure import plot_calibration

# Synthetic measurements: 12 layers, the angle at which each starts to flow, 0.2 deg noise.
rng = np.random.default_rng(2015)
H = np.linspace(1.5, 20.0, 12)
theta = theta_stop(H, GLASS_BEADS) + rng.normal(0.0, 0.2, H.size)
rows = "".join(f"{t:.4f},{h:.4f}\n" for t, h in zip(theta, H, strict=True))
Path("hstop.csv").write_text("# glass beads, synthetic\ntheta_deg,hstop_over_d\n" + rows)

fit = calibrate("hstop.csv", fit=["A"])  # residuals in theta at given H (the default)
print(fit.summary())
A, se = fit.parameters["A"], fit.standard_errors["A"]
assert abs(A - 0.48) < 3 * se
plot_calibration(fit).savefig("fit.png")

# mu_s and mu2 too (they start from, and otherwise stay at, the material given):
fit3 = calibrate("hstop.csv", fit=["A", "mu_s", "mu2"], material=GLASS_BEADS)
print(fit3.summary())
