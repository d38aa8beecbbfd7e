"""The flow / no-flow phase diagram in (theta, H/d) with contours of Fr."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.phase_map import PhaseMap
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.plotting.style import panels

__all__ = ["plot_phase"]


def plot_phase(pm: PhaseMap, *, ax: Axes | None = None) -> Figure:
    """Flow / no-flow diagram in (theta, H/d) with filled contours of Fr (log levels).

    Drawn into ``ax`` if given (its colour bar beside it), else into a new pyplot figure;
    returns the figure.
    """
    from matplotlib.colors import LogNorm

    fig, (ax,), _ = panels(ax, (1, 1), (6.8, 4.8))
    levels = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0])
    T = np.broadcast_to(pm.theta_deg[None, :], pm.H.shape)
    Y = np.log10(pm.H)
    F = np.maximum(pm.Fr, 1e-12)  # Fr = 0 on the boundary: shown in the "below 0.01" colour, not masked
    cs = ax.contourf(T, Y, F, levels=levels, norm=LogNorm(levels[0], levels[-1]), cmap="magma_r",
                     extend="both")
    ax.contour(T, Y, F, levels=levels, colors="k", linewidths=0.4)
    cb = fig.colorbar(cs, ax=ax, label=r"Fr = $\langle v\rangle/\sqrt{GH}$")
    cb.set_ticks(list(levels), labels=[f"{v:g}" for v in levels])
    jop = JopRheology(GLASS_BEADS)
    t1, t2 = jop.theta_range_deg
    tt = np.linspace(t1 + 0.01, t2 - 0.005, 400)
    ht = np.log10(np.maximum(np.asarray(jop.hstop(tt), dtype=float), 1e-3))
    y_lo, y_hi = 0.0, float(np.log10(np.max(pm.H)))
    ax.fill_between(tt, y_lo - 1, ht, color="0.85", zorder=2)
    ax.plot(tt, ht, "b-", lw=2.2, zorder=3)
    ax.text(21.35, np.log10(1.9), r"$H_{\rm stop}(\theta)$, Eq. 11" + "\n(exchange of stability)", color="b",
            fontsize=8.5, zorder=4)
    ax.text(24.6, np.log10(1.25), "no flow: g = 0 stable", fontsize=9, zorder=4)
    for t in (t1, t2):
        ax.axvline(t, color="0.3", ls="-.", lw=0.8, zorder=4)
    ax.text(t1 - 0.08, np.log10(30), r"$\theta_1$", ha="right", fontsize=9)
    ax.text(t2 + 0.08, np.log10(3), r"$\theta_2$: no steady state beyond (the layer accelerates)",
            rotation=90, fontsize=8, ha="left", va="center")
    ax.set_xlim(t1 - 0.4, t2 + 0.7)
    ax.set_ylim(y_lo, y_hi)
    ticks = [v for v in (1, 2, 5, 10, 20, 50, 100) if v <= 10**y_hi]
    ax.set_yticks(np.log10(ticks), [f"{v:g}" for v in ticks])
    ax.set_xlabel(r"inclination $\theta$ (deg)")
    ax.set_ylabel(r"layer thickness $H/d$ (log scale)")
    ax.set_title(f"Flow / no-flow phase diagram, Jop rheology, $z_{{\\rm top}}$ = {pm.z_top:g} d", fontsize=10)
    return fig
