"""Fig. 2b: H_stop/d against theta, Eq. 11 against the fit Eq. 14, and Robin bases."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.hstop_curves import HstopCurves
from ngf_spectral.model.rheology import hstop_empirical
from ngf_spectral.plotting.style import panels

__all__ = ["plot_hstop"]


def plot_hstop(curves: HstopCurves, *, data_angles: Sequence[float] = (21.5, 22.0, 22.5, 23.0, 24.0, 25.0,
                                                                      26.0, 27.0, 28.0, 29.0, 30.0),
              ax: Axes | None = None) -> Figure:
    """Fig. 2b: H_stop/d against theta, Eq. 11 (dashed) against the fit Eq. 14 (circles).

    Drawn into ``ax`` if given, else into a new pyplot figure; returns the figure.
    """
    fig, (ax,), _ = panels(ax, (1, 1), (6.4, 4.6))
    th = curves.theta_deg
    ax.plot(th, curves.eq11, "k--", lw=2, label="Eq. 11 (theory; Neumann surface, Dirichlet base)")
    da = np.asarray(data_angles, dtype=float)
    ax.plot(th, curves.eq14, color="0.55", lw=1, ls=":")
    ax.plot(da, np.asarray(hstop_empirical(da), dtype=float), "o", mfc="none", mec="C3", ms=7,
            label="Eq. 14 (fit to Pouliquen's glass-bead data)")
    for i, (ell, h) in enumerate(sorted(curves.robin.items())):
        ax.plot(th, h, color=f"C{i}", lw=1.4, label=f"Robin base, $\\ell$ = {ell:g} d (eigenproblem)")
    ymax = 16.0
    for t, name, side in ((curves.theta1_deg, r"$\theta_1 = \arctan\mu_s$", -1),
                          (curves.theta2_deg, r"$\theta_2 = \arctan\mu_2$", 1)):
        ax.axvline(t, color="0.4", lw=0.8, ls="-.")
        ax.text(t + 0.12 * side, 0.5 * ymax, f"{name} = {t:.2f}°", fontsize=9, color="0.25", rotation=90,
                ha="left" if side > 0 else "right", va="center")
    ax.set_xlim(20.0, 34.0)
    ax.set_ylim(0.0, ymax)
    ax.set_xlabel(r"inclination $\theta$ (deg)")
    ax.set_ylabel(r"$H_{\rm stop}/d$")
    ax.set_title(r"Fig. 2b: stopping height, glass beads ($A$ = 0.48)")
    ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(0.86, 0.99))
    return fig
