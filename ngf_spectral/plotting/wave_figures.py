"""Figures of the inertial free-surface stability (issue 22): the stability diagram and dispersion relations."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ngf_spectral.analysis.surface_waves import WaveDiagram, WaveDispersionSet
from ngf_spectral.plotting.style import new_figure

__all__ = ["plot_wave_diagram", "plot_wave_dispersion"]


def plot_wave_diagram(data: WaveDiagram) -> Figure:
    """Stability diagram in (theta, H/d): no flow below H_stop, stable uniform flow, unstable long waves.

    Solid: NGF at the default t0 (shaded regions); dashed/dotted: other t0; grey: the local law.
    """
    fig = new_figure(6.6, 4.8)
    ax = fig.add_subplot()
    ths, hs = np.asarray(data.hstop_theta_deg), np.asarray(data.hstop_over_d)
    top = data.H_max
    ax.fill_between(ths, 0.0, np.minimum(hs, top), color="0.85", lw=0)
    ax.plot(ths, hs, "k-", lw=1.6, label=r"$H_{\rm stop}$ (Eq. 11)")
    theta = np.asarray(data.theta_deg)
    styles = ["-", "--", ":", "-."]
    for j, (t0, thr) in enumerate(zip(data.t0_values, data.thresholds[: len(data.t0_values)], strict=True)):
        Hc = np.asarray(thr.H_c_over_d)
        low = np.array([v[0] if v.size == 2 else np.nan for v in thr.neutral_H_over_d])
        ok = np.isfinite(Hc)
        label = f"NGF, $t_0$ = {t0:g} $\\sqrt{{d/G}}$" + (" (slaved)" if t0 == 0 else "")
        ax.plot(theta[ok], Hc[ok], f"C3{styles[j % 4]}", marker="o", ms=3.5, lw=1.5, label=label + r": $H_c$")
        okl = np.isfinite(low)
        ax.plot(theta[okl], low[okl], f"C0{styles[j % 4]}", marker="s", ms=3, lw=1.2,
                label=label + ": unstable onset band, upper end" if j == 0 else None)
        if j == 0:
            hs_at = np.interp(theta, ths, hs)
            ax.fill_between(theta[ok], Hc[ok], top, color="C3", alpha=0.15, lw=0)
            ax.fill_between(theta[okl], hs_at[okl], low[okl], color="C0", alpha=0.2, lw=0)
    loc = data.thresholds[-1]
    ok = np.isfinite(np.asarray(loc.H_c_over_d))
    ax.plot(theta[ok], np.asarray(loc.H_c_over_d)[ok], color="0.35", ls="-", marker="^", ms=3.5, lw=1.2,
            label=r"local $\mu(I)$: $H_c$")
    ax.set_yscale("log")
    ax.set_ylim(0.8, top)
    ax.set_xlim(ths[0], ths[-1])
    ax.text(float(ths[len(ths) // 2]), 1.0, "no flow", ha="center", fontsize=9)
    ax.text(float(theta[1]), float(top) * 0.6, "unstable (roll waves)", color="C3", fontsize=9)
    # "stable" between the onset band and H_c, at the second angle with both
    Hc0 = np.asarray(data.thresholds[0].H_c_over_d)
    low0 = np.array([v[0] if v.size == 2 else np.nan for v in data.thresholds[0].neutral_H_over_d])
    both = np.flatnonzero(np.isfinite(Hc0) & np.isfinite(low0))
    if both.size:
        j0 = int(both[min(1, both.size - 1)])
        ax.text(float(theta[j0]), float(np.sqrt(Hc0[j0] * low0[j0])), "stable\nuniform flow", fontsize=9,
                ha="center", va="center")
    ax.set_xlabel(r"$\theta$ (deg)")
    ax.set_ylabel(r"$H/d$")
    ax.set_title("Long-wave stability of steady flows, glass beads ($z_{\\rm top}$ = d/2)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    return fig


def plot_wave_dispersion(data: WaveDispersionSet) -> Figure:
    """Growth rate against k H at a few H/H_stop: NGF (left) and the local law (right)."""
    fig = new_figure(9.0, 3.9)
    axes = fig.subplots(1, 2, sharey=False)
    for ax, group, title in ((axes[0], data.ngf, f"NGF, $t_0$ = {data.t0:g} $\\sqrt{{d/G}}$"),
                             (axes[1], data.local, r"local $\mu(I)$ (Bagnold base state)")):
        for j, (r, d) in enumerate(zip(data.R, group, strict=True)):
            H = float(r) * data.hstop_over_d
            kH = np.asarray(d.k) * H
            # growth rate per unit advection time H/U_mean is comparable across H
            ax.plot(kH, np.asarray(d.growth_rate) * H / np.maximum(d.phase_speed[0], 1e-300),
                    f"C{j}-", lw=1.5, label=f"$H/H_{{\\rm stop}}$ = {r:g} (H = {H:.3g} d)")
        ax.axhline(0.0, color="0.4", lw=0.8)
        # the unstable lobes are small beside the damping of short waves: linear near zero
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.set_xlabel(r"$k H$")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_xscale("log")
    axes[0].set_ylabel(r"growth rate $\mathrm{Re}\,\lambda \; H / c$ (symlog)")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Surface-mode dispersion at $\\theta$ = {data.theta_deg:g}° (glass beads, $z_{{\\rm top}}$ = d/2)",
                 fontsize=10)
    return fig
