"""The figure catalogue: every figure's data and drawing functions in one namespace.

The data functions live in the analysis layer (one module per concept), the
drawing functions in this package (one module per figure), the main job in
:mod:`ngf_spectral.plotting.reproduce`; this module gathers them for
interactive use::

    from ngf_spectral.plotting import figures as fg
    fig = fg.plot_hstop(fg.hstop_curves())

Every drawing function takes results and draws them into the caller's axes
(``ax=``: one Axes, or one per panel) or, by default, into a new pyplot figure
(``plt.show()`` and notebooks display it; ``plt.close(fig)`` releases it); it
returns the :class:`matplotlib.figure.Figure` drawn into.  Units: depths in d, velocities in sqrt(G d), growth rates in 1/t0,
time in t0.
"""

from __future__ import annotations

from ngf_spectral.analysis.convergence import ConvergenceStudy, convergence_study
from ngf_spectral.analysis.hstop_curves import HstopCurves, hstop_curves
from ngf_spectral.analysis.phase_map import PhaseMap, phase_map
from ngf_spectral.analysis.profiles import FIG4B_R, ProfileSet, profile_sets
from ngf_spectral.analysis.transients import Transients, transient_checks
from ngf_spectral.plotting.asymptotics_figure import asymptotics_figure
from ngf_spectral.plotting.branch_stability import plot_branch_stability
from ngf_spectral.plotting.fig2b_hstop import plot_hstop
from ngf_spectral.plotting.fig4b_profiles import plot_profiles
from ngf_spectral.plotting.fig5_froude import plot_froude
from ngf_spectral.plotting.phase_diagram import plot_phase
from ngf_spectral.plotting.reproduce import FIGURE_NAMES, Reproduction, make_all
from ngf_spectral.plotting.spectral_convergence import plot_convergence
from ngf_spectral.plotting.style import MARKERS
from ngf_spectral.plotting.transients_figure import plot_transients

__all__ = [
    "MARKERS",
    "FIG4B_R",
    "FIGURE_NAMES",
    "HstopCurves",
    "hstop_curves",
    "plot_hstop",
    "ProfileSet",
    "profile_sets",
    "plot_profiles",
    "plot_froude",
    "PhaseMap",
    "phase_map",
    "plot_phase",
    "ConvergenceStudy",
    "convergence_study",
    "plot_convergence",
    "Transients",
    "transient_checks",
    "plot_transients",
    "plot_branch_stability",
    "asymptotics_figure",
    "Reproduction",
    "make_all",
]
