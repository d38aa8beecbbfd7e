"""Is the model well-posed?  C(I) with its window, and Re lambda(k) of local, regularised and NGF (issue 21)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ngf_spectral.analysis.wellposedness import WellPosednessFigure
from ngf_spectral.plotting.style import panels

__all__ = ["plot_wellposedness"]

_MODELS = (("local", "local $\\mu(I)$ (Jop)", "k", "-"),
           ("regularised", "regularised $\\mu(I)$ (Barker & Gray)", "C0", "--"),
           ("ngf", "NGF", "C3", "-"))


def plot_wellposedness(data: WellPosednessFigure, *, ax: Any = None) -> Figure:
    """Panel (a): Barker & Gray's C(I) for Jop's law and the regularised law, the well-posed window
    shaded; panels (b)-(d): ``max_phi Re lambda`` against ``k d`` at each of ``data.I_cases``.

    ``data`` is a :class:`ngf_spectral.analysis.wellposedness.WellPosednessFigure`.  Drawn into
    ``ax`` (four Axes, in reading order) if given, else into a new pyplot figure; returns the figure.
    """
    fig, axes, new = panels(ax, (2, 2), (10.0, 7.6))
    ax = axes[0]
    ax.semilogx(data.I, data.C_local, "k-", lw=1.8, label="Jop $\\mu(I)$")
    ax.semilogx(data.I, data.C_regularised, "C0--", lw=1.6, label="regularised ($\\alpha$ = 1.9)")
    ax.axvspan(data.I_min, data.I_max, color="C2", alpha=0.15,
               label=f"well-posed: {data.I_min:.3g} < I < {data.I_max:.3g}")
    ax.axhline(0.0, color="0.4", lw=0.8)
    for i in data.I_cases:
        ax.axvline(i, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("inertial number $I$")
    ax.set_ylabel(r"$C = 4\nu^2 - 4\nu + \mu^2(1-\nu/2)^2$")
    ax.set_title("(a) Barker & Gray's criterion (C > 0: ill-posed)", fontsize=10)
    ax.legend(fontsize=8, loc="upper center")
    ax.grid(alpha=0.3)
    k = np.asarray(data.k)
    for ax, i, tag in zip(axes[1:], data.I_cases, "bcd", strict=False):
        state = "well-posed" if data.I_min <= i <= data.I_max else "ill-posed"
        for name, label, color, style in _MODELS:
            env = np.asarray(data.envelopes[f"{name}@{i:g}"])
            ax.plot(k, env, color=color, ls=style, lw=1.6, label=label)
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_xlabel("wavenumber $k d$")
        ax.set_ylabel(r"$\max_\varphi \mathrm{Re}\,\lambda\,/\,\dot\gamma_0$")
        ax.set_title(f"({tag}) I = {i:g}: local law {state}; NGF A = {data.A:g}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    if new:
        fig.suptitle("Linear stability of simple shear, frozen coefficients (glass beads): "
                     "local growth ~ $k^2$ where C > 0; NGF bounded", fontsize=10)
    return fig
