"""The asymptotics figure: Eq. 18's continuation against its onset and tall-layer expansions."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ngf_spectral.analysis.asymptotics import AsymptoticsComparison
from ngf_spectral.plotting.style import panels

__all__ = ["asymptotics_figure"]


def asymptotics_figure(cmp: AsymptoticsComparison, *, ax: Sequence[Axes] | np.ndarray | None = None) -> Figure:
    """Four panels: onset, tall-layer remainders, profile deviations, the measured curvature change.

    Takes an :class:`AsymptoticsComparison`; draws into ``ax`` (four Axes, in reading order) if
    given, else into a new pyplot figure (2 x 2); returns the figure.  Nothing is written to disk.
    """
    fig, (ax00, ax01, ax10, ax11), _ = panels(ax, (2, 2), (11.0, 8.5))
    on, tall = cmp.onset, cmp.tall
    eps = cmp.R_onset - 1
    a = ax00
    a.plot(eps, cmp.Fr_onset / eps, "o", label="continuation")
    a.plot(eps, on.slope + on.second * eps, "-", label=r"$s_1 + s_2 (R-1)$")
    a.axhline(on.slope, ls=":", color="k", label=rf"$s_1 = {on.slope:.6f}$")
    a.set_xscale("log")
    a.set_xlabel("R - 1")
    a.set_ylabel("Fr / (R - 1)")
    a.set_title("onset (Eq. 18)")
    a.legend(fontsize=8)
    a = ax01
    labels = [r"$\beta R$", r"$-c_0$", r"$c_1/R$", r"$c_{3/2}/R^{3/2}$", r"$c_2/R^2$", r"$c_3/R^3$",
              r"$c_4/R^4$", r"$c_5/R^5$", r"$c_6/R^6$"]
    floor = np.maximum(np.abs(cmp.Fr_tall) * cmp.error_estimate, 1e-14)  # absolute, as the remainders
    for j in range(len(tall.exponents)):
        r = np.abs(cmp.remainders[j])
        keep = r > 3 * floor
        a.loglog(cmp.R_tall[keep], r[keep], "o-", ms=3, label=f"after {labels[j]}")
    a.loglog(cmp.R_tall, floor, "k:", label="numerical error")
    a.set_xlabel("R = H/H_stop")
    a.set_ylabel("|Fr - partial sum|")
    a.set_title("tall layers: remainders of the expansion")
    a.legend(fontsize=7, ncol=2)
    a = ax10
    d = cmp.deviation
    a.loglog(d.R - 1, d.cosine, "o-", label=r"from $1 - \sin(\pi z/2H)$")
    near = d.R - 1 <= 1.0
    a.loglog(d.R[near] - 1, d.cosine_onset_rate * (d.R[near] - 1), ":", label="onset rate")
    a.loglog(d.R - 1, d.bagnold, "s-", label=r"from $1 - (z/H)^{3/2}$")
    ok = np.isfinite(d.bagnold_prediction)
    a.loglog(d.R[ok] - 1, d.bagnold_prediction[ok], "--", label="base-layer prediction")
    a.axhline(d.cosine_tall_limit, color="gray", lw=0.8)
    a.set_xlabel("R - 1")
    a.set_ylabel("sup |v/v(0) - reference|")
    a.set_title("profile shape: slow-flow and Bagnold limits")
    a.legend(fontsize=8)
    a = ax11
    Rs, meas = cmp.R_shape, cmp.shape
    a.semilogx(Rs, meas[:, 0], label=r"$\langle v\rangle/v_s - 1/2$")
    a.semilogx(Rs, meas[:, 1], label=r"quadratic coefficient $c$")
    a.axhline(0, color="k", lw=0.8)
    a.axvline(cmp.curvature.R_chord, color="C0", ls=":")
    a.axvline(cmp.curvature.R_quadratic, color="C1", ls=":")
    a.set_xlabel("R = H/H_stop")
    a.set_ylabel("curvature measure (> 0: concave down)")
    a.set_title(f"curvature change at R = {cmp.curvature.R_chord:.3f} / {cmp.curvature.R_quadratic:.3f}")
    a.legend(fontsize=8)
    return fig
