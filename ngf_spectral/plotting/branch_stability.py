"""Growth rates of g = 0 and of the flowing state along the branch (exchange of stability)."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.stability import StabilityTable
from ngf_spectral.plotting.style import panels

__all__ = ["plot_branch_stability"]


def plot_branch_stability(table: StabilityTable, *, ax: Axes | None = None) -> Figure:
    """Leading growth rates of ``g = 0`` and of the flowing state against H/H_stop.

    ``table`` is a :class:`ngf_spectral.analysis.stability.StabilityTable`.  Drawn into ``ax``
    if given, else into a new pyplot figure; returns the figure.
    """
    fig, (ax,), _ = panels(ax, (1, 1), (6.4, 4.4))
    R = np.asarray(table.R)
    s0 = np.asarray(table.static_growth_rate)
    ax.plot(R[R <= 1], s0[R <= 1], "k-", lw=1.8, label="static state g = 0 (stable)")
    ax.plot(R[R >= 1], s0[R >= 1], "k--", lw=1.8, label="static state g = 0 (unstable)")
    ex = np.asarray(table.flowing_exists)
    ax.plot(R[ex], np.asarray(table.flowing_growth_rate)[ex], "C3o-", ms=3, lw=1.5,
            label="flowing state (stable)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.axvline(1.0, color="0.5", lw=0.8, ls=":")
    ax.annotate("exchange of stability\nat $H = H_{\\rm stop}$", xy=(1.0, 0.0), xytext=(1.6, 0.035), fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.set_xlabel(r"$H/H_{\rm stop}$")
    ax.set_ylabel(r"leading growth rate $\sigma\,t_0$")
    ax.set_title(f"Growth rates along the branch, $\\theta$ = {table.theta_deg:g}°, "
                 f"$H_{{\\rm stop}}$ = {table.hstop_over_d:.3g} d", fontsize=10)
    ax.set_ylim(max(-0.12, float(np.min(s0))), None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig
