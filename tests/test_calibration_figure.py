"""plot_calibration draws into the caller's axes (ax=), as every figure function does.

The fitted curve it draws is held against Eq. 11 written out here for Jop's law at the fitted
A, and the data points and residuals against the data given and the fit's own.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ngf_spectral import GLASS_BEADS  # noqa: E402
from ngf_spectral.analysis.calibrate import calibrate, hstop_data  # noqa: E402
from ngf_spectral.plotting.calibration_figure import plot_calibration  # noqa: E402

M = GLASS_BEADS


def eq11(theta_deg: np.ndarray, A: float) -> np.ndarray:
    """Eq. 11 for Jop's law, k I_loc = (mu2 - mu_s)(mu - mu_s)/(mu2 - mu): (pi A/2)/sqrt(k I_loc)."""
    mu = np.tan(np.radians(theta_deg))
    return 0.5 * math.pi * A * np.sqrt((M.mu2 - mu) / ((M.mu2 - M.mu_s) * (mu - M.mu_s)))


def test_plot_calibration_into_given_axes(tmp_path: Path) -> None:
    th = np.array([21.5, 22.5, 24.0, 26.0, 28.0, 30.0])
    H = eq11(th, 0.6) * (1.0 + 0.01 * np.array([1, -1, 1, -1, 1, -1]))
    fit = calibrate(hstop_data(th, H), fit=["A"])
    fig, (mine, data_ax, resid_ax) = plt.subplots(3, 1)
    before = plt.get_fignums()
    assert plot_calibration(fit, ax=[data_ax, resid_ax]) is fig and plt.get_fignums() == before
    assert not mine.lines and data_ax.get_yscale() == "log"
    points, curve = data_ax.lines[0], data_ax.lines[1]
    np.testing.assert_array_equal(points.get_xdata(), th)
    np.testing.assert_array_equal(points.get_ydata(), H)
    x = np.asarray(curve.get_xdata(), dtype=float)
    np.testing.assert_allclose(curve.get_ydata(), eq11(x, fit.parameters["A"]), rtol=1e-12)
    assert fit.parameters["A"] == pytest.approx(0.6, rel=0.02)
    np.testing.assert_array_equal(resid_ax.lines[-1].get_ydata(), fit.residuals)
    fig.savefig(tmp_path / "into_axes.png")
    plt.close(fig)
    with pytest.raises(ValueError, match="needs 2 matplotlib Axes"):
        plot_calibration(fit, ax=[data_ax])
    own = plot_calibration(fit)  # no ax: a new pyplot figure of its own, two panels
    assert len(own.axes) == 2 and own.number in plt.get_fignums()
    plt.close(own)
