"""Fig. 4b: velocity profiles v/v_surface against depth, Bagnold dashed."""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.profiles import ProfileSet
from ngf_spectral.model.bagnold import bagnold_velocity
from ngf_spectral.plotting.style import panels, sequence_colors

__all__ = ["plot_profiles"]


def plot_profiles(sets: Sequence[ProfileSet], *, ax: Sequence[Axes] | Axes | None = None) -> Figure:
    """Fig. 4b: ``v/v_surface`` against depth ``z/H`` (free surface at the top), Bagnold dashed.

    One panel per profile set: drawn into ``ax`` (as many Axes as sets) if given, else into a
    new pyplot figure; returns the figure.
    """
    fig, axes, new = panels(ax, (1, len(sets)), (4.0 * len(sets) + 1.2, 4.8), sharey=True)
    for ax, ps in zip(axes, sets, strict=True):
        colors = sequence_colors(list(ps.R))
        for i, r in enumerate(ps.R):
            ax.plot(ps.v_over_vs[i], ps.s, color=colors[float(r)], lw=1.6,
                    label=f"$H/H_{{\\rm stop}}$ = {r:g} (H = {ps.H[i]:.3g} d)")
        ax.plot(bagnold_velocity(ps.s), ps.s, "k--", lw=1.4, label=r"Bagnold, $1-(z/H)^{3/2}$ (Eq. 12)")
        zt = "d/2 (paper)" if ps.z_top == 0.5 else ("0 (exact)" if ps.z_top == 0 else f"{ps.z_top:g} d")
        ax.set_title(f"$\\theta$ = {ps.theta_deg:g}°, $z_{{\\rm top}}$ = {zt}", fontsize=10)
        ax.set_xlabel(r"$v/v_{\rm surface}$")
        ax.set_xlim(0.0, 1.02)
        ax.set_ylim(1.0, 0.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"depth below the free surface $z/H$")
    axes[-1].legend(fontsize=7.5, loc="lower right")
    if new:
        fig.suptitle(f"Fig. 4b: velocity profiles, $H_{{\\rm stop}}$ = {sets[0].hstop_over_d:.3g} d", fontsize=11)
    return fig
