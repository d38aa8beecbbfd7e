"""The calibration figure: H_stop(theta) data, the fitted curve and the residuals.

(Moved from :mod:`ngf_spectral.analysis.calibrate`: nothing below plotting/ imports matplotlib.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.calibrate import CalibrationResult
from ngf_spectral.plotting.style import panels

__all__ = ["plot_calibration"]


def plot_calibration(result: CalibrationResult, *, ax: Sequence[Axes] | None = None) -> Figure:
    """Data and fitted H_stop(theta) curve (Eq. 11 or the BCs' closed form), with the residuals below.

    Drawn into ``ax`` if given -- two Axes, the fit's and the residuals', in that order
    (:func:`~ngf_spectral.plotting.style.panels`, as every figure function) -- else into a new
    pyplot figure; returns the figure.  Nothing is shown or written: save it with
    ``fig.savefig("fit.png")`` (and ``plt.close(fig)`` a pyplot figure no longer needed).
    """
    if not isinstance(result, CalibrationResult):
        raise ValueError(f"result must be a CalibrationResult, got {result!r}")
    fig, (axf, axr), _ = panels(ax, (2, 1), (6.4, 6.0), sharex=True, height_ratios=[3, 1])
    d, m = result.data, result.material
    t1 = m.theta1_deg
    t2 = m.theta2_deg if result.rheology != "linear" else max(float(d.theta_deg.max()) + 5.0, t1 + 10.0)
    lo = max(t1 + 1e-3 * (t2 - t1), float(d.theta_deg.min()) - 0.15 * (t2 - t1))
    hi = min(t2 - 1e-3 * (t2 - t1), float(d.theta_deg.max()) + 0.15 * (t2 - t1))
    grid = np.linspace(lo, hi, 200)
    axf.plot(d.theta_deg, d.hstop_over_d, "o", color="k", mfc="none", label=f"data ({d.source})")
    axf.plot(grid, result.hstop(grid), "-", color="C0", label="fit: " + ", ".join(
        f"{k} = {result.parameters[k]:.4g} ± {result.standard_errors[k]:.2g}" for k in result.fitted))
    axf.axvline(t1, color="0.6", ls=":", lw=1)
    axf.set_yscale("log")
    axf.set_ylim(float(d.hstop_over_d.min()) / 3.0, float(d.hstop_over_d.max()) * 3.0)
    axf.set_ylabel(r"$H_{\rm stop}/d$")
    axf.set_title(f"H_stop(θ) fit, {result.rheology} rheology, BCs {result.surface}/{result.base}")
    axf.legend(fontsize=8)
    axr.axhline(0.0, color="0.6", lw=1)
    axr.plot(d.theta_deg, result.residuals, "o", color="C3")
    axr.set_xlabel(r"$\theta$ (degrees)")
    axr.set_ylabel("residual (deg)" if result.space == "theta" else "residual (ln H)")
    return fig
