"""The paper's figures (2b, 4b, 5a-c) and a few beyond it, from computed results.

Each figure has a *data* function that computes a frozen result (carrying its
resolution N and an error estimate) and a *plot* function that takes results
and returns a :class:`matplotlib.figure.Figure` (no pyplot state; the caller
chooses the backend -- the CLI uses Agg).  :func:`make_all` computes every
figure, writes PNG and PDF files, and returns the results for the headline
table of ``ngf-spectral reproduce``.

=====================  ==========================================  ==================
file                   what                                        paper
=====================  ==========================================  ==================
fig2b_hstop            H_stop/d vs theta: Eq. 11, Eq. 14, Robin     Fig. 2b
fig4b_profiles         v/v_s vs z/H at 24 deg, z_top = d/2 and 0    Fig. 4b
fig5_froude            Fr vs H/H_stop, panels (a) (b) (c)           Fig. 5
phase_diagram          flow / no flow in (theta, H), Fr contours    beyond
branch_stability       growth rates along the branch at 24 deg      beyond
spectral_convergence   error vs N, z_top = 0 and 1/2                beyond
transients             free-surface velocity vs time (dynamics)     beyond
asymptotics            expansions vs numerics (if available)        beyond
=====================  ==========================================  ==================

Units: depths in d, velocities in sqrt(G d), growth rates in 1/t0, time in t0.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ngf_spectral.analysis.collapse import (
    PAPER_ANGLES_DEG,
    CollapseMetrics,
    FroudeVariant,
    HstopGap,
    collapse_metrics,
    froude_variants,
    hstop_gap,
)
from ngf_spectral.analysis.incline import (
    FroudeCurve,
    froude_curve,
    incline_curve,
    incline_problem,
    solve_incline,
)
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import (
    BETA_GLASS_BEADS,
    GLASS_BEADS,
    JopRheology,
    Material,
    hstop_empirical,
)
from ngf_spectral.solvers.bvp import SteadyState, initial_state, newton
from ngf_spectral.solvers.eigen import hstop_general
from ngf_spectral.spectral.collocation import Mesh

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ngf_spectral.analysis.transients import OnsetCheck, RateCheck, Relaxation

__all__ = [
    "MARKERS",
    "FIG4B_R",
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
    "transients",
    "plot_transients",
    "plot_branch_stability",
    "Reproduction",
    "make_all",
]

log = logging.getLogger(__name__)

#: Fig. 5 markers, as in the paper: 22.5 (+), 24 (square), 25.5 (circle),
#: 27 (triangle up), 28.5 (triangle down), 30 (*).
MARKERS: dict[float, str] = {22.5: "+", 24.0: "s", 25.5: "o", 27.0: "^", 28.5: "v", 30.0: "*"}
#: Relative heights of Fig. 4b.
FIG4B_R: tuple[float, ...] = (1.1, 1.9, 2.7, 4.1, 6.4, 20.0)


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _angle_colors(angles: Sequence[float]) -> dict[float, Any]:
    """Distinct colours (tab10) for the Fig. 5 angles."""
    return {float(t): f"C{i % 10}" for i, t in enumerate(angles)}


def _sequence_colors(values: Sequence[float]) -> dict[float, Any]:
    """An ordered colour ramp (viridis, dark to green) for a sequence of heights."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    n = max(len(values) - 1, 1)
    return {float(t): cmap(0.8 * i / n) for i, t in enumerate(values)}


def _marker_kwargs(theta: float, color: Any) -> dict[str, Any]:
    m = MARKERS.get(float(theta), "o")
    filled = m in ("+", "*")
    return dict(marker=m, color=color, markerfacecolor=color if filled else "none", markeredgecolor=color,
                linestyle="none", markersize=7 if m != "*" else 9)


# -- Fig. 2b ----------------------------------------------------------------------------
@dataclass(frozen=True)
class HstopCurves:
    """H_stop/d against theta: Eq. 11, Eq. 14 and Robin base conditions.

    Attributes
    ----------
    theta_deg : ndarray
    eq11, eq14 : ndarray
        Closed forms (Neumann surface, Dirichlet base for Eq. 11).
    robin : dict ell -> ndarray
        Neumann surface, Robin base ``g + ell dg/dz = 0`` (ell in d), from the
        eigenproblem (:func:`ngf_spectral.eigen.hstop_general`).
    theta1_deg, theta2_deg : float
    N : int
        Degree of the eigen-solves (static modes, resolved to round-off).
    error_estimate : float
        Relative accuracy of the eigen roots (Brent tolerance).
    """

    theta_deg: np.ndarray
    eq11: np.ndarray
    eq14: np.ndarray
    robin: dict[float, np.ndarray]
    theta1_deg: float
    theta2_deg: float
    N: int = 16
    error_estimate: float = 1e-14


def hstop_curves(material: Material = GLASS_BEADS, *, theta_deg: Sequence[float] | None = None,
                 robin_ells: Sequence[float] = (0.5, 1.0, 2.0)) -> HstopCurves:
    """The data of Fig. 2b (Eq. 11 and Eq. 14) plus Robin base conditions."""
    jop = JopRheology(material)
    t1, t2 = jop.theta_range_deg
    th = np.linspace(t1 + 0.05, t2 - 0.02, 120) if theta_deg is None else np.asarray(theta_deg, dtype=float)
    eq11 = np.asarray(jop.hstop(th), dtype=float)
    eq14 = np.asarray(hstop_empirical(th, material), dtype=float)
    robin = {}
    for ell in robin_ells:
        base = RobinBC(float(ell))
        robin[float(ell)] = np.array([
            hstop_general(incline_problem(jop, float(t), 1.0, z_top=0.0, base=base)) for t in th])
    return HstopCurves(th, eq11, eq14, robin, t1, t2)


def plot_hstop(curves: HstopCurves, *, data_angles: Sequence[float] = (21.5, 22.0, 22.5, 23.0, 24.0, 25.0,
                                                                      26.0, 27.0, 28.0, 29.0, 30.0)) -> Figure:
    """Fig. 2b: H_stop/d against theta, Eq. 11 (dashed) against the fit Eq. 14 (circles)."""
    fig = _new_figure(6.4, 4.6)
    ax = fig.add_subplot()
    th = curves.theta_deg
    ax.plot(th, curves.eq11, "k--", lw=2, label="Eq. 11 (theory; Neumann surface, Dirichlet base)")
    da = np.asarray(data_angles, dtype=float)
    ax.plot(th, curves.eq14, color="0.55", lw=1, ls=":")
    ax.plot(da, np.asarray(hstop_empirical(da), dtype=float), "o", mfc="none", mec="C3", ms=7,
            label="Eq. 14 (fit to Pouliquen's glass-bead data)")
    for i, (ell, h) in enumerate(sorted(curves.robin.items())):
        ax.plot(th, h, color=f"C{i}", lw=1.4, label=f"Robin base, $\\ell$ = {ell:g} d (eigenproblem)")
    ymax = 16.0
    for t, name, side in ((curves.theta1_deg, r"$\theta_1 = \arctan\mu_s$", -1),
                          (curves.theta2_deg, r"$\theta_2 = \arctan\mu_2$", 1)):
        ax.axvline(t, color="0.4", lw=0.8, ls="-.")
        ax.text(t + 0.12 * side, 0.5 * ymax, f"{name} = {t:.2f}°", fontsize=9, color="0.25", rotation=90,
                ha="left" if side > 0 else "right", va="center")
    ax.set_xlim(20.0, 34.0)
    ax.set_ylim(0.0, ymax)
    ax.set_xlabel(r"inclination $\theta$ (deg)")
    ax.set_ylabel(r"$H_{\rm stop}/d$")
    ax.set_title(r"Fig. 2b: stopping height, glass beads ($A$ = 0.48)")
    ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(0.86, 0.99))
    return fig


# -- Fig. 4b ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ProfileSet:
    """Velocity profiles at one angle for several H/H_stop (one ``z_top``).

    Attributes
    ----------
    theta_deg, z_top, hstop_over_d : float
    R, H, Fr, surface_velocity : ndarray
        Per profile; velocities in sqrt(G d).
    s : ndarray
        ``z/H`` samples (shared).
    v_over_vs : ndarray, shape (len(R), len(s))
        ``v/v_surface`` at ``s`` (spectral interpolation of Eq. 19).
    N : ndarray of int
    error_estimate : ndarray
    """

    theta_deg: float
    z_top: float
    hstop_over_d: float
    R: np.ndarray
    H: np.ndarray
    Fr: np.ndarray
    surface_velocity: np.ndarray
    s: np.ndarray
    v_over_vs: np.ndarray
    N: np.ndarray
    error_estimate: np.ndarray


def _velocity_at(state: SteadyState, mu: float, z: np.ndarray) -> np.ndarray:
    return state.mesh.evaluate(mu * state.integral_to_base(), z)


def profile_sets(theta_deg: float = 24.0, R: Sequence[float] = FIG4B_R, z_tops: Sequence[float] = (0.5, 0.0),
                 material: Material = GLASS_BEADS, tol: float = 1e-10, samples: int = 201) -> list[ProfileSet]:
    """Fig. 4b data: one continuation per ``z_top`` through ``H = R H_stop(theta)``."""
    hs = float(JopRheology(material).hstop(theta_deg))
    Rv = np.asarray(R, dtype=float)
    H = Rv * hs
    s = np.linspace(0.0, 1.0, samples)
    mu = math.tan(math.radians(theta_deg))
    out = []
    for zt in z_tops:
        flows = incline_curve(material, theta_deg, H, z_top=float(zt), tol=tol)
        V = []
        for f in flows:
            assert f.state is not None
            V.append(_velocity_at(f.state, mu, s * f.H_over_d) / f.surface_velocity)
        out.append(ProfileSet(float(theta_deg), float(zt), hs, Rv.copy(), H, np.array([f.Fr for f in flows]),
                              np.array([f.surface_velocity for f in flows]), s, np.array(V),
                              np.array([f.N for f in flows]), np.array([f.error_estimate for f in flows])))
    return out


def plot_profiles(sets: Sequence[ProfileSet]) -> Figure:
    """Fig. 4b: ``v/v_surface`` against depth ``z/H`` (free surface at the top), Bagnold dashed."""
    from ngf_spectral.solvers.dynamics import bagnold_velocity

    fig = _new_figure(4.0 * len(sets) + 1.2, 4.8)
    axes = fig.subplots(1, len(sets), sharey=True, squeeze=False)[0]
    for ax, ps in zip(axes, sets, strict=True):
        colors = _sequence_colors(list(ps.R))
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
    fig.suptitle(f"Fig. 4b: velocity profiles, $H_{{\\rm stop}}$ = {sets[0].hstop_over_d:.3g} d", fontsize=11)
    return fig


# -- Fig. 5 -------------------------------------------------------------------------------
def plot_froude(variants: dict[str, FroudeVariant], *, exact: FroudeCurve | None = None,
                beta: float = BETA_GLASS_BEADS, metrics: dict[str, CollapseMetrics] | None = None) -> Figure:
    """Fig. 5a-c: Fr against H/H_stop for the six angles, with ``Fr = beta H/H_stop`` dashed.

    Panels: (a) Jop, H_stop from Eq. 11; (b) Jop, H_stop from Eq. 14; (c) the
    consistent rheology with exact B, z_top = d/2 (markers) and the exact
    collapse Eq. 18 (z_top = 0, solid line, if ``exact`` is given).
    """
    panels = [k for k in ("a", "b", "c") if k in variants]
    fig = _new_figure(4.3 * len(panels), 4.4)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    titles = {"a": "(a) Jop rheology, $H_{\\rm stop}$ from Eq. 11",
              "b": "(b) Jop rheology, $H_{\\rm stop}$ from Eq. 14",
              "c": "(c) consistent rheology (Eq. 17), exact $B$"}
    for ax, k in zip(axes, panels, strict=True):
        var = variants[k]
        colors = _angle_colors([s.theta_deg for s in var.figure])
        rmax = 0.0
        for s in var.figure:
            ax.plot(s.R, s.Fr, label=f"{s.theta_deg:g}°", **_marker_kwargs(s.theta_deg, colors[s.theta_deg]))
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


# -- phase diagram ------------------------------------------------------------------------
@dataclass(frozen=True)
class PhaseMap:
    """Fr over the flowing region of (theta, H) for the Jop rheology.

    The grid is curvilinear: at each angle, ``H`` runs log-uniformly from
    ``H_stop(theta)`` (Eq. 11; Fr = 0 there) to ``H_max``, so the flow/no-flow
    boundary is a grid line and Fr is smooth on the grid.

    Attributes
    ----------
    theta_deg : ndarray (n_theta,)
    H : ndarray (n_H, n_theta)
    Fr : ndarray (n_H, n_theta)
    hstop : ndarray (n_theta,)
    z_top : float
    N : int
    error_estimate : float
    """

    theta_deg: np.ndarray
    H: np.ndarray
    Fr: np.ndarray
    hstop: np.ndarray
    z_top: float
    N: int
    error_estimate: float


def phase_map(theta_deg: Sequence[float] | None = None, n_H: int = 24, *, H_max: float = 60.0,
              material: Material = GLASS_BEADS, z_top: float = 0.5, tol: float = 1e-8) -> PhaseMap:
    """The flow / no-flow map with Fr, one continuation per angle (``n_H`` thicknesses each)."""
    jop = JopRheology(material)
    t1, t2 = jop.theta_range_deg
    th = np.linspace(t1 + 0.25, t2 - 0.45, 20) if theta_deg is None else np.asarray(theta_deg, dtype=float)
    hs = np.asarray(jop.hstop(th), dtype=float)
    if np.any(hs >= H_max):
        raise ValueError(f"H_max = {H_max!r} must exceed H_stop at every angle (max {float(hs.max()):.3g})")
    s = np.linspace(0.0, 1.0, n_H)
    H = hs[None, :] * (H_max / hs[None, :]) ** s[:, None]
    Fr = np.zeros_like(H)
    N, err = 0, 0.0
    for j, t in enumerate(th):
        flows = incline_curve(material, float(t), H[1:, j], z_top=z_top, tol=tol)
        Fr[1:, j] = [f.Fr for f in flows]
        N = max(N, max(f.N for f in flows))
        err = max(err, max(f.error_estimate for f in flows))
    return PhaseMap(th, H, Fr, hs, z_top, N, err)


def plot_phase(pm: PhaseMap) -> Figure:
    """Flow / no-flow diagram in (theta, H/d) with filled contours of Fr (log levels)."""
    from matplotlib.colors import LogNorm

    fig = _new_figure(6.8, 4.8)
    ax = fig.add_subplot()
    levels = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0])
    T = np.broadcast_to(pm.theta_deg[None, :], pm.H.shape)
    Y = np.log10(pm.H)
    F = np.maximum(pm.Fr, 1e-12)  # Fr = 0 on the boundary: shown in the "below 0.01" colour, not masked
    cs = ax.contourf(T, Y, F, levels=levels, norm=LogNorm(levels[0], levels[-1]), cmap="magma_r",
                     extend="both")
    ax.contour(T, Y, F, levels=levels, colors="k", linewidths=0.4)
    cb = fig.colorbar(cs, ax=ax, label=r"Fr = $\langle v\rangle/\sqrt{GH}$")
    cb.set_ticks(levels, labels=[f"{v:g}" for v in levels])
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


# -- growth rates along the branch ------------------------------------------------------------
def plot_branch_stability(table: Any) -> Figure:
    """Leading growth rates of ``g = 0`` and of the flowing state against H/H_stop.

    ``table`` is a :class:`ngf_spectral.stability.StabilityTable`.
    """
    fig = _new_figure(6.4, 4.4)
    ax = fig.add_subplot()
    R = np.asarray(table.R)
    s0 = np.asarray(table.static_growth_rate)
    ax.plot(R[R <= 1], s0[R <= 1], "k-", lw=1.8, label="static state g = 0 (stable)")
    ax.plot(R[R >= 1], s0[R >= 1], "k--", lw=1.8, label="static state g = 0 (unstable)")
    ex = np.asarray(table.flowing_exists)
    ax.plot(R[ex], np.asarray(table.flowing_growth_rate)[ex], "C3o-", ms=3, lw=1.5,
            label="flowing state (stable)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.axvline(1.0, color="0.5", lw=0.8, ls=":")
    ax.annotate("exchange of stability\nat $H = H_{\\rm stop}$", xy=(1.0, 0.0), xytext=(1.6, 0.035), fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.set_xlabel(r"$H/H_{\rm stop}$")
    ax.set_ylabel(r"leading growth rate $\sigma\,t_0$")
    ax.set_title(f"Growth rates along the branch, $\\theta$ = {table.theta_deg:g}°, "
                 f"$H_{{\\rm stop}}$ = {table.hstop_over_d:.3g} d", fontsize=10)
    ax.set_ylim(max(-0.12, float(np.min(s0))), None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig


# -- spectral convergence ------------------------------------------------------------------------
@dataclass(frozen=True)
class ConvergenceStudy:
    """Relative error of Fr against the polynomial degree N, single Chebyshev piece.

    Attributes
    ----------
    theta_deg, H : float
    n : ndarray of int
    errors : dict label -> ndarray
        ``|Fr_N - Fr_ref| / Fr_ref`` per discretisation (``"sqrt, z_top = 0"``, ...).
    Fr_ref : dict label -> float
        The reference (adaptive solve at tol 1e-12).
    N : int
        Largest degree used.
    error_estimate : float
        Error estimate of the references.
    """

    theta_deg: float
    H: float
    n: np.ndarray
    errors: dict[str, np.ndarray]
    Fr_ref: dict[str, float]
    N: int
    error_estimate: float


def convergence_study(theta_deg: float = 24.0, H: float = 10.0, n: Sequence[int] | None = None, *,
                      material: Material = GLASS_BEADS) -> ConvergenceStudy:
    """Fixed-degree Newton solves against an adaptive reference, for z_top = 0 and 1/2.

    Also plain Chebyshev in ``z`` (the ``"linear"`` coordinate) for ``z_top = 0``,
    where the ``z^(3/2)`` term of g limits convergence to algebraic (docs/design.md, section 3).
    """
    ns = np.arange(6, 61, 3) if n is None else np.asarray(n, dtype=int)
    mu = math.tan(math.radians(theta_deg))
    errors: dict[str, np.ndarray] = {}
    refs: dict[str, float] = {}
    est = 0.0
    for zt, coord in ((0.0, "sqrt"), (0.5, "sqrt"), (0.0, "linear")):
        ref = solve_incline(material, theta_deg, H, z_top=zt, tol=1e-12)
        assert ref.state is not None
        est = max(est, ref.error_estimate)
        e = np.full(ns.size, np.nan)
        for i, k in enumerate(ns):
            mesh = Mesh(ref.state.problem, [0.0, 1.0], int(k), coord)
            u, rep = newton(mesh, initial_state(mesh, ref.state), tol=1e-14)
            if rep.converged:
                g = mesh.split(u)[0]
                fr = mu * float(mesh.quadrature_weights @ (mesh.z * g)) / H**1.5
                e[i] = abs(fr - ref.Fr) / ref.Fr
        coord_name = r"$\sqrt{z + z_{\rm top}}$" if coord == "sqrt" else "plain z"
        label = f"Chebyshev in {coord_name}, $z_{{\\rm top}}$ = {zt:g} d"
        errors[label], refs[label] = e, ref.Fr
    return ConvergenceStudy(float(theta_deg), float(H), ns, errors, refs, int(ns.max()), est)


def plot_convergence(cs: ConvergenceStudy) -> Figure:
    """Error against N on a log-linear scale: a straight line is spectral (exponential) convergence."""
    fig = _new_figure(6.0, 4.4)
    ax = fig.add_subplot()
    styles = ["C0o-", "C1s-", "C2^--"]
    for st, (label, e) in zip(styles, cs.errors.items(), strict=False):
        ok = np.isfinite(e) & (e > 0)
        ax.semilogy(cs.n[ok], e[ok], st, ms=4, label=label)
    ax.axhline(1e-14, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("polynomial degree N (one Chebyshev piece)")
    ax.set_ylabel(r"relative error of Fr")
    ax.set_title(f"Spectral convergence, Jop, $\\theta$ = {cs.theta_deg:g}°, H = {cs.H:g} d", fontsize=10)
    ax.set_ylim(1e-16, 1.0)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


# -- transients (dynamics) ------------------------------------------------------------------------
@dataclass(frozen=True)
class Transients:
    """The time-dependent checks of :mod:`ngf_spectral.dynamics` at theta = 24 deg (z_top = d/2).

    Attributes
    ----------
    stop : RateCheck
        H below H_stop, from the Bagnold profile: the layer stops.
    tilt : RateCheck
        A steady flowing layer tilted below its theta_stop: it stops.
    onset : OnsetCheck
        H above H_stop, a 1e-14 perturbation of g = 0 grows and saturates.
    relax : Relaxation
        The paper's route: from the Bagnold profile to the steady state.
    labels : dict
    """

    stop: RateCheck
    tilt: RateCheck
    onset: OnsetCheck
    relax: Relaxation
    labels: dict[str, str] = field(default_factory=dict)


def transients(theta_deg: float = 24.0, *, H_stop_case: float = 2.0, H_tilt: float = 4.0,
               theta_tilt: float = 21.5, H_onset: float = 4.0, H_relax: float = 10.7,
               z_top: float = 0.5, n: int = 24, material: Material = GLASS_BEADS) -> Transients:
    """Run the four transients (a few seconds)."""
    from ngf_spectral.analysis import transients as tr

    jop = JopRheology(material)
    mu = math.tan(math.radians(theta_deg))
    mu_t = math.tan(math.radians(theta_tilt))
    p_stop = incline_problem(jop, theta_deg, H_stop_case, z_top=z_top)
    stop = tr.decay_to_rest(p_stop, mu=mu, n=n)
    flowing = solve_incline(material, theta_deg, H_tilt, z_top=z_top)
    assert flowing.state is not None
    p_tilt = incline_problem(jop, theta_tilt, H_tilt, z_top=z_top)
    tilt = tr.decay_to_rest(p_tilt, flowing.state, mu=mu_t, n=n)
    onset = tr.growth_from_rest(incline_problem(jop, theta_deg, H_onset, z_top=z_top), mu=mu, n=n)
    relax = tr.relax_to_steady(incline_problem(jop, theta_deg, H_relax, z_top=z_top), mu=mu, n=n)
    hs = float(jop.hstop(theta_deg))
    labels = {
        "stop": f"H = {H_stop_case:g} d < H_stop = {hs:.3g} d at {theta_deg:g}° (from Bagnold)",
        "tilt": f"H = {H_tilt:g} d flowing at {theta_deg:g}°, tilted to {theta_tilt:g}° "
                f"(H_stop = {float(jop.hstop(theta_tilt)):.3g} d)",
        "onset": f"H = {H_onset:g} d > H_stop at {theta_deg:g}°, g(z, 0) = 1e-14 g_Bagnold(z)",
        "relax": f"H = {H_relax:g} d at {theta_deg:g}° from the Bagnold profile",
    }
    return Transients(stop, tilt, onset, relax, labels)


def plot_transients(tr: Transients) -> Figure:
    """Free-surface velocity against time: stopping, onset and saturation, relaxation from Bagnold."""
    fig = _new_figure(13.5, 4.4)
    ax1, ax2, ax3 = fig.subplots(1, 3)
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


# -- everything --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Reproduction:
    """What :func:`make_all` computed (for the headline table) and wrote."""

    hstop_gap: HstopGap
    profiles: list[ProfileSet]
    variants: dict[str, FroudeVariant]
    metrics: dict[str, CollapseMetrics]
    transients: Transients | None
    files: list[Path]
    timings: dict[str, float]
    skipped: dict[str, str]


def _save(fig: Figure, out: Path, name: str, formats: Sequence[str]) -> list[Path]:
    paths = []
    for ext in formats:
        p = out / f"{name}.{ext}"
        # no creation date in the PDF, so that regenerating unchanged figures changes no file
        meta = {"CreationDate": None} if ext == "pdf" else None
        fig.savefig(p, dpi=130 if ext == "png" else None, metadata=meta)
        paths.append(p)
    return paths


#: The figures of make_all, in the order it makes them (``reproduce --only`` takes these names).
FIGURE_NAMES = ("fig2b_hstop", "fig4b_profiles", "fig5_froude", "phase_diagram", "branch_stability", "spectral_convergence", "transients", "asymptotics")  # noqa: E501


def make_all(
    out_dir: str | Path = "figures",
    *,
    formats: Sequence[str] = ("png", "pdf"),
    progress: Callable[[str], None] | None = None,
    small: bool = False,
    only: Sequence[str] | None = None,
) -> Reproduction:
    """Compute every figure and write ``out_dir/<name>.png`` (and ``.pdf``).

    Parameters
    ----------
    out_dir : path
        Created if missing.
    formats : sequence of {"png", "pdf", "svg"}
    progress : callable, optional
        Called with one line per figure (``ngf-spectral reproduce`` prints it to stderr).
    small : bool
        Coarse grids (fewer angles and thicknesses): for smoke tests.
    only : sequence of str, optional
        Names of the figures to make (default all; the headline data are always computed).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for ext in formats:
        if ext not in ("png", "pdf", "svg"):
            raise ValueError(f"format {ext!r} is not one of png, pdf, svg")
    say = progress or (lambda s: log.info("%s", s))
    wanted = None if only is None else set(only)
    files: list[Path] = []
    timings: dict[str, float] = {}
    skipped: dict[str, str] = {}

    def step(name: str, build: Callable[[], Figure | None], what: str) -> None:
        if wanted is not None and name not in wanted:
            return
        t = time.perf_counter()
        fig = build()
        if fig is None:
            return
        written = _save(fig, out, name, formats)
        files.extend(written)
        timings[name] = time.perf_counter() - t
        say(f"[{len(timings)}] {name}: {what} -> {', '.join(str(p) for p in written)} "
            f"({timings[name]:.1f} s)")

    # Fig. 2b
    step("fig2b_hstop", lambda: plot_hstop(hstop_curves(
        theta_deg=np.linspace(21.0, 32.7, 30 if small else 120))), "H_stop(theta), Eq. 11 vs Eq. 14 and Robin BCs")
    # Fig. 4b
    profiles = profile_sets(R=(1.1, 4.1, 20.0) if small else FIG4B_R)
    step("fig4b_profiles", lambda: plot_profiles(profiles), "velocity profiles at 24 deg, z_top = d/2 and 0")
    # Fig. 5 and the collapse metrics
    angles = PAPER_ANGLES_DEG[::2] if small else PAPER_ANGLES_DEG
    H = (12.0, 30.0, 80.0) if small else None
    variants = froude_variants(angles=angles, **({"H": H} if H else {}))
    metrics = {k: collapse_metrics(v) for k, v in variants.items()}
    exact = froude_curve(np.linspace(1.0, 100.0, 60 if small else 300))
    step("fig5_froude", lambda: plot_froude(variants, exact=exact, metrics=metrics),
         "Fr vs H/H_stop, (a) Eq. 11, (b) Eq. 14, (c) consistent rheology")
    # beyond the paper
    step("phase_diagram", lambda: plot_phase(phase_map(
        **({"theta_deg": np.linspace(21.5, 32.0, 5), "n_H": 8} if small else {}))),
        "flow/no-flow map with Fr contours")

    def stability_fig() -> Figure | None:
        try:
            from ngf_spectral.analysis.stability import stability_exchange
        except ImportError as exc:  # pragma: no cover - optional module
            skipped["branch_stability"] = f"ngf_spectral.stability not available ({exc})"
            return None
        hs = float(JopRheology(GLASS_BEADS).hstop(24.0))
        R = np.concatenate([np.linspace(0.5, 1.0, 6 if small else 13),
                            np.geomspace(1.02, 5.0, 6 if small else 24)])
        return plot_branch_stability(stability_exchange(GLASS_BEADS, 24.0, R * hs))

    step("branch_stability", stability_fig, "growth rates of g = 0 and of the flowing state")
    step("spectral_convergence", lambda: plot_convergence(convergence_study(
        n=np.arange(6, 40, 6) if small else None)), "error vs N for z_top = 0 and d/2")
    tr: list[Transients] = []

    def transients_fig() -> Figure:
        tr.append(transients())
        return plot_transients(tr[0])

    if not small:
        step("transients", transients_fig, "free-surface velocity vs time (method of lines)")
    elif wanted is None or "transients" in wanted:
        skipped["transients"] = "not in --small mode"

    def asymptotics_fig() -> Figure | None:
        try:
            from ngf_spectral.analysis.asymptotics import asymptotics_figure, compare_with_numerics
        except ImportError as exc:
            skipped["asymptotics"] = f"ngf_spectral.asymptotics has no figure function ({exc})"
            return None
        return asymptotics_figure(compare_with_numerics(R_max=1e3 if small else 1e4))

    step("asymptotics", asymptotics_fig, "onset and tall-layer asymptotics vs numerics")
    return Reproduction(hstop_gap(), profiles, variants, metrics, tr[0] if tr else None, files, timings, skipped)

