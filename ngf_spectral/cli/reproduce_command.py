"""``ngf-spectral reproduce``: the main job -- every figure and the headline numbers.

Regenerates every figure of :mod:`ngf_spectral.plotting.reproduce` (PNG and PDF)
into ``--out`` (default ``figures/``), printing one progress line per figure on
stderr, and prints each headline table on stdout as soon as its numbers exist: H_stop at the paper's
angles (Eq. 11 against Eq. 14), theta_stop at given H, Fr at the Fig. 4b
heights, the collapse metrics of Fig. 5, and the dynamics checks (decay and
growth rates against the eigen solver, evolution against continuation).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING, Any

from ngf_spectral.cli.common import print_table
from ngf_spectral.model.rheology import GLASS_BEADS

if TYPE_CHECKING:  # the heavy layers are imported when the command runs, not when the CLI starts
    from ngf_spectral.analysis.collapse import HstopGap
    from ngf_spectral.analysis.profiles import ProfileSet
    from ngf_spectral.analysis.transients import Transients
    from ngf_spectral.plotting.reproduce import FroudeFigureData


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="figures", metavar="DIR", help="directory for the figures (default figures/)")
    p.add_argument("--formats", nargs="+", default=["png", "pdf"], choices=["png", "pdf", "svg"],
                   help="file formats (default png pdf)")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="make only these figures (fig2b_hstop fig4b_profiles fig5_froude phase_diagram "
                        "branch_stability spectral_convergence transients asymptotics)")
    p.add_argument("--small", action="store_true", help="coarse grids, for a quick smoke run")
    p.set_defaults(func=run)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="the main job: regenerate every figure and print the headline numbers")
    add_arguments(p)


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ngf_spectral.analysis.collapse import hstop_gap
    from ngf_spectral.plotting.reproduce import make_all

    t0 = time.perf_counter()

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    print_material_and_hstop(hstop_gap())
    tables = {"fig4b_profiles": print_profiles, "fig5_froude": print_collapse, "transients": print_dynamics}

    def on_result(name: str, result: Any) -> None:
        if name in tables:
            tables[name](result)
            sys.stdout.flush()

    rep = make_all(args.out, formats=args.formats, progress=progress, small=args.small, only=args.only,
                   on_result=on_result)
    for name, why in rep.skipped.items():
        progress(f"skipped {name}: {why}")
    compute, draw = sum(rep.compute_seconds.values()), sum(rep.draw_seconds.values())
    progress(f"done: {len(rep.files)} files in {args.out}/, {time.perf_counter() - t0:.1f} s "
             f"(computing {compute:.1f} s, drawing and saving {draw:.1f} s)")
    return 0


def print_material_and_hstop(g: HstopGap) -> None:
    """The material, H_stop at the paper's angles (Eq. 11 vs Eq. 14) and theta_stop(H) (stdout)."""
    m = GLASS_BEADS
    print(f"Glass beads: mu_s = {m.mu_s}, mu2 = {m.mu2}, b = {m.b}, A = {m.A}, phi = {m.phi}; "
          f"theta_1 = {m.theta1_deg:.4f} deg, theta_2 = {m.theta2_deg:.4f} deg")
    print("\nH_stop/d at the paper's angles: theory (Eq. 11) against the empirical fit (Eq. 14)")
    print_table(["theta_deg", "Eq.11", "Eq.14", "Eq.11/Eq.14"],
                [[float(t), float(a), float(b), float(a / b)]
                 for t, a, b in zip(g.theta_deg, g.hstop_eq11, g.hstop_eq14, strict=True)])
    print("\ntheta_stop(H) in degrees: the angle below which a layer of thickness H stops")
    print_table(["H/d", "Eq.11", "Eq.14", "gap (deg)"],
                [[float(h), float(a), float(b), float(a - b)]
                 for h, a, b in zip(g.H, g.theta_stop_eq11, g.theta_stop_eq14, strict=True)])


def print_profiles(profiles: list[ProfileSet]) -> None:
    """Fr and v_surface at the Fig. 4b heights (stdout)."""
    print("\nFig. 4b heights at theta = 24 deg (Jop): Fr and v_surface/sqrt(G d)")
    ps = {p.z_top: p for p in profiles}
    p5, p0 = ps.get(0.5), ps.get(0.0)
    first = p5 if p5 is not None else p0
    assert first is not None
    rows = []
    for i, r in enumerate(first.R):
        row: list[Any] = [float(r), float(first.H[i])]
        for p in (p5, p0):
            row += [float(p.Fr[i]), float(p.surface_velocity[i])] if p is not None else ["-", "-"]
        row.append(int(max(p.N[i] for p in (p5, p0) if p is not None)))
        rows.append(row)
    print_table(["H/H_stop", "H/d", "Fr z_top=d/2", "v_s z_top=d/2", "Fr z_top=0", "v_s z_top=0", "N"], rows)


def print_collapse(froude: FroudeFigureData) -> None:
    """The Froude-collapse metrics of Fig. 5 (stdout)."""
    print("\nFroude collapse (Fig. 5): spread = (max - min)/mean of Fr over the angles at matched H/H_stop;")
    print("dev = |Fr - beta H/H_stop|/(beta H/H_stop) over the figure's points (H = 12-80 d) with H/H_stop > 2")
    R = next(iter(froude.metrics.values())).R
    hdr = ["variant"] + [f"spread@R={r:g}" for r in R] + ["spread max", "dev RMS", "dev max"]
    rows = []
    for k, mt in froude.metrics.items():
        rows.append([f"({k}) {mt.description}"] + [f"{s:.3g}" for s in mt.spread]
                    + [f"{mt.spread_max:.3g}", f"{mt.beta_rms:.3g}", f"{mt.beta_max:.3g}"])
    print_table(hdr, rows)


def print_dynamics(tr: Transients) -> None:
    """The dynamics checks: measured rates against the eigen solver, evolution against continuation (stdout)."""
    print("\nDynamics (method of lines, Radau, z_top = d/2, theta = 24 deg): measured rate vs eigen sigma (1/t0)")
    rows = []
    for key, rc in (("stop", tr.stop), ("tilt", tr.tilt), ("onset", tr.onset.growth)):
        rows.append([key, tr.labels[key], f"{rc.fit.rate:.10f}", f"{rc.sigma:.10f}", f"{rc.relative_error:.1e}",
                     rc.evolution.stats.steps])
    print_table(["case", "setup", "fitted rate", "eigen sigma", "rel. error", "steps"], rows)
    rl = tr.relax
    print(f"Bagnold -> steady: t = {rl.t_steady:.1f} t0; max|g - g_continuation|/max g = {rl.g_error:.2e}; "
          f"Fr = {rl.Fr_evolved:.10f} (evolved) vs {rl.Fr_continuation:.10f} (continuation); "
          f"approach rate {rl.approach.rate:.6f} vs flowing-state sigma {rl.sigma_flowing:.6f}")
    print(f"onset saturation: max|g - g_continuation|/max g = {tr.onset.g_error:.2e}")
