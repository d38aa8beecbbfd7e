"""Figure: the closed-form flow rule against the continuation of Eq. 18 (error vs R, log axis).

Data: :func:`ngf_spectral.analysis.flow_rule.flow_rule_comparison` (a
:class:`~ngf_spectral.analysis.flow_rule.FlowRuleComparison`); plot:
:func:`flow_rule_figure`.  For the main job::

    fig = flow_rule_figure(flow_rule_comparison())   # ~4 s: 400 continuation points
    fig.savefig("figures/flow_rule_error.png", dpi=150); fig.savefig("figures/flow_rule_error.pdf")
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ngf_spectral.analysis.flow_rule import FlowRuleComparison
from ngf_spectral.plotting.style import panels

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["flow_rule_figure"]


def flow_rule_figure(cmp: FlowRuleComparison, *, ax: Sequence[Axes] | np.ndarray | None = None) -> Figure:
    """Two panels: Fr(R) (rule and continuation) and ``|Fr_rule/Fr - 1|`` against R.

    Both panels use a log axis in ``R - 1`` (a log R axis squeezes the onset,
    ``1 + 1e-6 <= R <= 2``, into one tick); the error panel has the bound
    :data:`~ngf_spectral.analysis.flow_rule.REL_ERROR_BOUND`, the
    continuation's own error estimate, and the worst point named.

    Parameters
    ----------
    cmp : FlowRuleComparison
    ax : two matplotlib Axes, optional
        Where to draw the two panels (default: a new pyplot figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn into; nothing is written to disk.
    """
    fig, (ax0, ax1), _ = panels(ax, (1, 2), (11.0, 4.6))
    R = cmp.R
    ax0.loglog(R - 1.0, cmp.Fr_continuation, "o", ms=2.5, color="C0", label="continuation (Eq. 18)")
    ax0.loglog(R - 1.0, cmp.Fr_rule, "-", color="C3", lw=1.0, label="closed-form rule")
    ax0.loglog(R - 1.0, cmp.beta * R, ":", color="k", lw=0.8, label=r"Pouliquen $\beta R$")
    ax0.set_xlabel("R - 1 = H/H_stop - 1")
    ax0.set_ylabel("Fr")
    ax0.set_title(rf"Fr(R), $\beta$ = {cmp.beta:g}")
    ax0.legend(fontsize=8)
    err = np.maximum(cmp.rel_error, 1e-17)
    ax1.loglog(R - 1.0, err, "-", color="C3", lw=0.9, label=r"$|Fr_{rule}/Fr - 1|$")
    ax1.loglog(R - 1.0, np.maximum(cmp.continuation_error, 1e-17), ":", color="C0", lw=0.9,
               label="continuation error estimate")
    ax1.axhline(cmp.bound, color="k", ls="--", lw=0.8, label=f"bound {cmp.bound:.0e}")
    ax1.plot([cmp.worst_R - 1.0], [cmp.worst_error], "o", mfc="none", mec="k", ms=8)
    ax1.annotate(f"worst: {cmp.worst_error:.2e} at R = {cmp.worst_R:.4g}", (cmp.worst_R - 1.0, cmp.worst_error),
                 xytext=(-150, 22), textcoords="offset points", fontsize=9,
                 arrowprops={"arrowstyle": "-", "lw": 0.6})
    ax1.set_xlabel("R - 1 = H/H_stop - 1")
    ax1.set_ylabel("relative error")
    ax1.set_ylim(1e-17, 1e-3)
    ax1.set_title(f"rule vs continuation, {cmp.N} points")
    ax1.legend(fontsize=8, loc="lower left")
    return fig
