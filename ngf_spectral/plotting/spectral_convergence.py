"""Spectral convergence: error of Fr against N on a log-linear scale."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.convergence import ConvergenceStudy
from ngf_spectral.plotting.style import panels

__all__ = ["plot_convergence"]


def plot_convergence(cs: ConvergenceStudy, *, ax: Axes | None = None) -> Figure:
    """Error against N on a log-linear scale: a straight line is spectral (exponential) convergence.

    Drawn into ``ax`` if given, else into a new pyplot figure; returns the figure.
    """
    fig, (ax,), _ = panels(ax, (1, 1), (6.0, 4.4))
    styles = ["C0o-", "C1s-", "C2^--"]
    for st, (label, e) in zip(styles, cs.errors.items(), strict=False):
        ok = np.isfinite(e) & (e > 0)
        ax.semilogy(cs.n[ok], e[ok], st, ms=4, label=label)
    ax.axhline(1e-14, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("polynomial degree N (one Chebyshev piece)")
    ax.set_ylabel(r"relative error of Fr")
    ax.set_title(f"Spectral convergence, Jop, $\\theta$ = {cs.theta_deg:g}°, H = {cs.H:g} d", fontsize=10)
    ax.set_ylim(1e-16, 1.0)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig
