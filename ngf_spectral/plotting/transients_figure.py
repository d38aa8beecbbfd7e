"""The transients: stopping, onset and saturation, relaxation from the Bagnold profile."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.transients import Transients
from ngf_spectral.plotting.style import panels

__all__ = ["plot_transients"]


def plot_transients(tr: Transients, *, ax: Sequence[Axes] | np.ndarray | None = None) -> Figure:
    """Free-surface velocity against time: stopping, onset and saturation, relaxation from Bagnold.

    Three panels: drawn into ``ax`` (three Axes) if given, else into a new pyplot figure;
    returns the figure.
    """
    fig, (ax1, ax2, ax3), _ = panels(ax, (1, 3), (13.5, 4.4))
    for key, color in (("stop", "C0"), ("tilt", "C1")):
        rc = getattr(tr, key)
        ev = rc.evolution
        ax1.semilogy(ev.t, np.abs(ev.surface_velocity), color=color, lw=1.6,
                     label=f"{tr.labels[key]}\n   fitted rate {rc.fit.rate:.8f}, eigen $\\sigma t_0$ = {rc.sigma:.8f}")
        t = ev.t
        ref = ev.surface_velocity[-1] * np.exp(rc.sigma * (t - t[-1]))
        ax1.semilogy(t, np.abs(ref), "k--", lw=0.9)
    ax1.set_xlabel(r"time $t/t_0$")
    ax1.set_ylabel(r"free-surface velocity $v(0,t)/\sqrt{Gd}$")
    ax1.set_title("(a) stopping: below $H_{\\rm stop}$, and after a tilt below $\\theta_{\\rm stop}$\n"
                  "dashed: $\\propto e^{\\sigma t}$ with the eigen solver's $\\sigma$", fontsize=9)
    ax1.legend(fontsize=6.5, loc="upper right")
    ax1.grid(alpha=0.3)
    oc = tr.onset
    ev = oc.evolution
    ax2.semilogy(ev.t, ev.surface_velocity, "C2", lw=1.6, label=tr.labels["onset"])
    sel = ev.t <= oc.growth.fit.t_end * 1.3
    t0 = oc.growth.fit.t_start
    i0 = int(np.searchsorted(ev.t, t0))
    ax2.semilogy(ev.t[sel], ev.surface_velocity[i0] * np.exp(oc.growth.sigma * (ev.t[sel] - ev.t[i0])), "k--",
                 lw=0.9, label=f"$e^{{\\sigma t}}$, $\\sigma t_0$ = {oc.growth.sigma:.6f} (eigen)")
    ax2.axhline(oc.surface_velocity_steady, color="C3", ls=":", lw=1.2,
                label=f"continuation: $v_s$ = {oc.surface_velocity_steady:.6g}")
    ax2.set_xlabel(r"time $t/t_0$")
    ax2.set_ylabel(r"$v(0,t)/\sqrt{Gd}$")
    ax2.set_title("(b) onset above $H_{\\rm stop}$: linear growth, saturation\n"
                  f"final |g - g_continuation|/max g = {oc.g_error:.1e}", fontsize=9)
    ax2.legend(fontsize=7, loc="lower right")
    ax2.grid(alpha=0.3)
    rl = tr.relax
    ev = rl.evolution
    vs_ref = ev.mu * rl.steady.integral(rl.steady.g)
    ax3.plot(ev.t, ev.surface_velocity, "C4", lw=1.6, label=tr.labels["relax"])
    ax3.axhline(vs_ref, color="C3", ls=":", lw=1.2, label=f"continuation: $v_s$ = {vs_ref:.6g}")
    ax3.set_xlabel(r"time $t/t_0$")
    ax3.set_ylabel(r"$v(0,t)/\sqrt{Gd}$")
    ax3.set_title("(c) the paper's route: evolve Eq. 7 from the Bagnold profile\n"
                  f"steady at t = {rl.t_steady:.0f} $t_0$; |g - g_continuation|/max g = {rl.g_error:.1e}",
                  fontsize=9)
    ax3.set_ylim(0.0, 1.15 * float(np.max(ev.surface_velocity)))
    ax3.legend(fontsize=7, loc="upper right")
    ax3.grid(alpha=0.3)
    ins = ax3.inset_axes((0.45, 0.1, 0.5, 0.38))
    ins.semilogy(ev.t, np.abs(ev.surface_velocity - vs_ref) / vs_ref, "C4", lw=1)
    ins.set_xlabel("t/t0", fontsize=7)
    ins.set_ylabel(r"$|v_s - v_s^\infty|/v_s^\infty$", fontsize=7)
    ins.tick_params(labelsize=6)
    return fig
