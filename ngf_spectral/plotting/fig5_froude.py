"""Fig. 5a-c: Fr against H/H_stop for the six angles, and the collapse metrics."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.collapse import CollapseMetrics, FroudeVariant
from ngf_spectral.analysis.froude import FroudeCurve
from ngf_spectral.model.rheology import BETA_GLASS_BEADS
from ngf_spectral.plotting.style import angle_colors, marker_kwargs, panels

__all__ = ["plot_froude"]


def plot_froude(variants: dict[str, FroudeVariant], *, exact: FroudeCurve | None = None,
                beta: float = BETA_GLASS_BEADS, metrics: dict[str, CollapseMetrics] | None = None,
                ax: Sequence[Axes] | Axes | None = None) -> Figure:
    """Fig. 5a-c: Fr against H/H_stop for the six angles, with ``Fr = beta H/H_stop`` dashed.

    Panels: (a) Jop, H_stop from Eq. 11; (b) Jop, H_stop from Eq. 14; (c) the
    consistent rheology with exact B, z_top = d/2 (markers) and the exact
    collapse Eq. 18 (z_top = 0, solid line, if ``exact`` is given).  Drawn into ``ax`` (one
    Axes per panel present) if given, else into a new pyplot figure; returns the figure.
    """
    present = [k for k in ("a", "b", "c") if k in variants]
    fig, axes, _ = panels(ax, (1, len(present)), (4.3 * len(present), 4.4))
    titles = {"a": "(a) Jop rheology, $H_{\\rm stop}$ from Eq. 11",
              "b": "(b) Jop rheology, $H_{\\rm stop}$ from Eq. 14",
              "c": "(c) consistent rheology (Eq. 17), exact $B$"}
    for ax, k in zip(axes, present, strict=True):
        var = variants[k]
        colors = angle_colors([s.theta_deg for s in var.figure])
        rmax = 0.0
        for s in var.figure:
            ax.plot(s.R, s.Fr, label=f"{s.theta_deg:g}°", **marker_kwargs(s.theta_deg, colors[s.theta_deg]))
            rmax = max(rmax, float(np.max(s.R)))
        x = np.linspace(0.0, 1.05 * rmax, 50)
        ax.plot(x, beta * x, "k--", lw=1.2, label=f"Fr = {beta:g} $H/H_{{\\rm stop}}$ (Eq. 13)")
        if k == "c" and exact is not None:
            sel = exact.R <= 1.05 * rmax
            ax.plot(exact.R[sel], exact.Fr[sel], "-", color="k", lw=1.0, label="Eq. 18 ($z_{\\rm top}$ = 0, exact collapse)")
        if metrics is not None and k in metrics:
            m = metrics[k]
            at = {float(r): float(v) for r, v in zip(m.R, m.spread, strict=True)}
            lines = ["spread of Fr across angles, (max-min)/mean:"]
            lines += [f"  at H/H$_{{\\rm stop}}$ = {r:g}: {at[r]:.2g}" for r in (5.0, 20.0) if r in at]
            lines.append(f"RMS |Fr/($\\beta H/H_{{\\rm stop}}$) - 1| (> 2): {m.beta_rms:.2g}")
            ax.text(0.97, 0.03, "\n".join(lines), transform=ax.transAxes,
                    ha="right", va="bottom", fontsize=7.5, bbox=dict(fc="white", ec="0.7", alpha=0.9))
        ax.set_xlim(0.0, 1.05 * rmax)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel(r"$H/H_{\rm stop}$")
        ax.set_ylabel(r"Fr = $\langle v\rangle/\sqrt{GH}$")
        ax.set_title(titles[k] + ("\n$z_{\\rm top}$ = d/2 (markers)" if k == "c" else ""), fontsize=9.5)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", title="$\\theta$, H = 12-80 d", title_fontsize=7)
    return fig
