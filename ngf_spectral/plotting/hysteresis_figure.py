"""Hysteresis (issue 13): H_start and H_stop against theta, and Fr against H through the fold."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.hysteresis import BranchFroude, HysteresisFigureData
from ngf_spectral.analysis.hysteresis_loop import LoopConvergence
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology, hstop_empirical
from ngf_spectral.plotting.style import panels

__all__ = ["plot_hysteresis_curves", "plot_hysteresis_branch", "plot_hysteresis_loop"]


def plot_hysteresis_curves(data: HysteresisFigureData, *, ax: Axes | None = None) -> Figure:
    """H_start (solid) and H_stop (dashed) per delta_mu, the paper's Eq. 11 and the fit Eq. 14.

    Drawn into ``ax`` if given, else into a new pyplot figure; returns the figure.
    """
    fig, (ax,), _ = panels(ax, (1, 1), (6.6, 4.8))
    th = np.linspace(20.95, 31.0, 200)
    ax.plot(th, np.asarray(JopRheology(GLASS_BEADS).hstop(th)), "k-", lw=2.2,
            label=r"paper, Eq. 11 ($\delta\mu$ = 0: $H_{\rm start} = H_{\rm stop}$)")
    da = np.array([21.5, 22.0, 22.5, 23.0, 24.0, 25.0, 26.0, 27.0, 28.0, 29.0, 30.0])
    ax.plot(da, np.asarray(hstop_empirical(da)), "o", mfc="none", mec="0.45", ms=6, label="Eq. 14 (empirical fit)")
    for i, (c, tM) in enumerate(zip(data.curves, data.theta_maxwell_deg, strict=True)):
        dm = c.parameters["delta_mu"]
        col = f"C{i}"
        fin = np.isfinite(c.hstart_over_d)
        ax.plot(c.theta_deg[fin], c.hstart_over_d[fin], "-", color=col, lw=1.3,
                label=fr"$H_{{\rm start}}$, $\delta\mu$ = {dm:g} (= Eq. 11)")
        ax.plot(c.theta_deg, c.hstop_over_d, "--", color=col, lw=1.6,
                label=fr"$H_{{\rm stop}}$ (fold), $\delta\mu$ = {dm:g}")
        ax.axvline(tM, color=col, lw=0.8, ls=":")
        ax.text(tM - 0.05, 0.3, fr"$\theta_M$ = {tM:.2f}°", color=col, fontsize=8, rotation=90,
                ha="right", va="bottom")
    t1 = GLASS_BEADS.theta1_deg
    ax.axvline(t1, color="0.3", lw=0.8, ls="-.")
    ax.text(t1 + 0.05, 0.3, fr"$\theta_1 = \arctan\mu_s$ = {t1:.2f}°", fontsize=8, rotation=90, va="bottom")
    ax.set_xlim(19.5, 31.0)
    ax.set_ylim(0.0, 18.0)
    ax.set_xlabel(r"inclination $\theta$ (deg)")
    ax.set_ylabel(r"$H/d$")
    ax.set_title("Hysteresis from one nonlocal model: velocity-weakening Jop law, glass beads", fontsize=10)
    ax.legend(fontsize=7.5, loc="upper right")
    ax.grid(alpha=0.3)
    return fig


def _branch_panel(ax: Axes, b: BranchFroude, zoom: bool) -> None:
    stable = b.sigma < 0
    idx = np.flatnonzero(np.diff(stable.astype(int)) != 0)
    cuts = [0, *(idx + 1).tolist(), b.H.size]
    for k in range(len(cuts) - 1):
        lo, hi = max(cuts[k] - 1, 0), cuts[k + 1]  # contiguous runs that meet at the fold
        st = bool(stable[cuts[k]])
        ax.plot(b.H[lo:hi], b.Fr[lo:hi], "-" if st else "--", color="C3", lw=1.8,
                label=("flowing, stable" if st else "flowing, unstable") if k < 2 else None)
    Hmax = float(np.max(b.H))
    ax.plot([0, b.hstart_over_d], [0, 0], "k-", lw=2.5, label="rest, stable")
    ax.plot([b.hstart_over_d, Hmax], [0, 0], "k--", lw=1.5, label="rest, unstable")
    if b.jop_H.size:
        ax.plot(b.jop_H, b.jop_Fr, "-", color="0.6", lw=1,
                label=r"paper (Jop, $\delta\mu$ = 0)")
    ax.axvline(b.hstop_over_d, color="C0", lw=0.8, ls=":")
    ax.axvline(b.hstart_over_d, color="C2", lw=0.8, ls=":")
    if zoom:
        lo_H, hi_H = 0.97 * b.hstop_over_d, b.hstart_over_d + 0.15 * (b.hstart_over_d - b.hstop_over_d) + 0.05
        sel = (b.H >= lo_H) & (b.H <= hi_H)
        ax.set_xlim(lo_H, hi_H)
        ax.set_ylim(-0.05 * float(np.max(b.Fr[sel])), 1.1 * float(np.max(b.Fr[sel])))
        ax.set_title("zoom on the fold", fontsize=9)
        ax.text(b.hstop_over_d, 0.5 * float(np.max(b.Fr[sel])), fr"$H_{{\rm stop}}$ = {b.hstop_over_d:.5f} ",
                color="C0", fontsize=8, ha="right", rotation=90)
        ax.text(b.hstart_over_d, 0.5 * float(np.max(b.Fr[sel])), fr" $H_{{\rm start}}$ = {b.hstart_over_d:.5f}",
                color="C2", fontsize=8, rotation=90)
    else:
        ax.set_xlim(0.0, Hmax)
        ax.legend(fontsize=8, loc="upper left")
        ax.set_ylabel(r"Fr $= \langle v\rangle/\sqrt{G H}$")
    ax.set_xlabel(r"$H/d$")
    ax.grid(alpha=0.3)


def plot_hysteresis_branch(b: BranchFroude, *, ax: Sequence[Axes] | np.ndarray | None = None) -> Figure:
    """Fr against H/d through the fold: stable (sigma < 0) solid, unstable dashed; rest and Jop's branch beside.

    Two panels (the branch, and a zoom on the fold): drawn into ``ax`` (two Axes) if given, else
    into a new pyplot figure; returns the figure.
    """
    fig, axs, new = panels(ax, (1, 2), (9.0, 4.2), width_ratios=[1.4, 1])
    _branch_panel(axs[0], b, zoom=False)
    _branch_panel(axs[1], b, zoom=True)
    if new:
        fig.suptitle(fr"Bifurcation diagram at $\theta$ = {b.theta_deg:g}°: the flowing branch leaves rest "
                     r"at $H_{\rm start}$ backwards (unstable), turns at the fold $H_{\rm stop}$", fontsize=10)
    return fig


def plot_hysteresis_loop(conv: LoopConvergence, *, ax: Sequence[Axes] | np.ndarray | None = None) -> Figure:
    """max g against theta for ramps up (from rest) and down, at several rates, with the static angles.

    Two panels (the loops, and the delays against the ramp rate): drawn into ``ax`` (two Axes) if
    given, else into a new pyplot figure; returns the figure.
    """
    fig, (ax1, ax2), _ = panels(ax, (1, 2), (9.0, 4.2), width_ratios=[1.5, 1])
    thr = conv.thresholds
    for i, lp in enumerate(conv.loops):
        col = f"C{i}"
        ax1.semilogy(lp.theta_up, lp.amp_up, "-", color=col, lw=1.2, label=fr"ramp $r$ = {lp.rate:g}°/$t_0$")
        ax1.semilogy(lp.theta_down, lp.amp_down, "--", color=col, lw=1.2)
    for t, name, c in ((thr.theta_start_deg, r"$\theta_{\rm start}(H)$", "C2"),
                       (thr.theta_stop_deg, r"$\theta_{\rm stop}(H)$", "C0")):
        ax1.axvline(t, color=c, lw=1, ls=":")
        ax1.text(t, 2e-6, f" {name} = {t:.4f}°", color=c, fontsize=8, rotation=90, va="bottom")
    ax1.set_xlabel(r"inclination $\theta$ (deg)")
    ax1.set_ylabel(r"$\max_z g$ ($\sqrt{G/d}$)")
    ax1.set_title(fr"Hysteresis loop, $H$ = {thr.H_over_d:g} d (solid: tilting up from rest, dashed: down)",
                 fontsize=9)
    ax1.legend(fontsize=8, loc="lower right")
    ax1.grid(alpha=0.3)
    r = np.array([lp.rate for lp in conv.loops])
    ax2.loglog(r, conv.start_delay, "o-", color="C2", label=r"$\theta_{\rm start,dyn} - \theta_{\rm start}$")
    ax2.loglog(r, conv.stop_delay, "s-", color="C0", label=r"$\theta_{\rm stop} - \theta_{\rm stop,dyn}$")
    ax2.loglog(r, conv.start_delay[-1] * np.sqrt(r / r[-1]), "k:", lw=0.8, label=r"$\propto r^{1/2}$")
    ax2.loglog(r, conv.stop_delay[-1] * (r / r[-1]) ** (2 / 3), "k--", lw=0.8, label=r"$\propto r^{2/3}$")
    ax2.set_xlabel(r"ramp rate $r$ (deg/$t_0$)")
    ax2.set_ylabel("delay (deg)")
    ax2.set_title("dynamic angles converge to the static ones", fontsize=9)
    ax2.legend(fontsize=7.5)
    ax2.grid(alpha=0.3, which="both")
    from matplotlib.ticker import NullFormatter

    for axis in (ax2.xaxis, ax2.yaxis):
        axis.set_minor_formatter(NullFormatter())  # the decade labels only: minor ones overlapped
    return fig
