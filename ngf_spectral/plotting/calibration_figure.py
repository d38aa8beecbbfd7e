"""The calibration figure: H_stop(theta) data, the fitted curve and the residuals.

(Moved from :mod:`ngf_spectral.analysis.calibrate`: nothing below plotting/ imports matplotlib.)
"""

from __future__ import annotations

import numpy as np

from ngf_spectral.analysis.calibrate import CalibrationResult

__all__ = ["plot_calibration"]


def plot_calibration(result: CalibrationResult):  # type: ignore[no-untyped-def]
    """Data and fitted H_stop(theta) curve, with the residuals below; returns a Figure (Agg).

    Nothing is drawn on screen or written to disk: save it with
    ``fig.savefig("fit.png")``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not isinstance(result, CalibrationResult):
        raise ValueError(f"result must be a CalibrationResult, got {result!r}")
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax, axr = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    d, m = result.data, result.material
    t1 = m.theta1_deg
    t2 = m.theta2_deg if result.rheology != "linear" else max(float(d.theta_deg.max()) + 5.0, t1 + 10.0)
    lo = max(t1 + 1e-3 * (t2 - t1), float(d.theta_deg.min()) - 0.15 * (t2 - t1))
    hi = min(t2 - 1e-3 * (t2 - t1), float(d.theta_deg.max()) + 0.15 * (t2 - t1))
    grid = np.linspace(lo, hi, 200)
    ax.plot(d.theta_deg, d.hstop_over_d, "o", color="k", mfc="none", label=f"data ({d.source})")
    ax.plot(grid, result.hstop(grid), "-", color="C0", label="fit: " + ", ".join(
        f"{k} = {result.parameters[k]:.4g} ± {result.standard_errors[k]:.2g}" for k in result.fitted))
    ax.axvline(t1, color="0.6", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_ylim(float(d.hstop_over_d.min()) / 3.0, float(d.hstop_over_d.max()) * 3.0)
    ax.set_ylabel(r"$H_{\rm stop}/d$")
    ax.set_title(f"H_stop(θ) fit, {result.rheology} rheology, BCs {result.surface}/{result.base}")
    ax.legend(fontsize=8)
    axr.axhline(0.0, color="0.6", lw=1)
    axr.plot(d.theta_deg, result.residuals, "o", color="C3")
    axr.set_xlabel(r"$\theta$ (degrees)")
    axr.set_ylabel("residual (deg)" if result.space == "theta" else "residual (ln H)")
    return fig
