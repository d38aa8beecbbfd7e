"""``ngf-spectral reproduce``: the main job -- every figure and the headline numbers.

Regenerates every figure of :mod:`ngf_spectral.plotting.reproduce` (PNG and PDF)
into ``--out`` (default ``figures/``) and prints the headline tables on stdout,
each as soon as its numbers exist: H_stop at the paper's angles (Eq. 11 against
Eq. 14), theta_stop at given H, Fr at the Fig. 4b heights, the collapse metrics
of Fig. 5, and the dynamics checks (decay and growth rates against the eigen
solver, evolution against continuation).  ``--only`` computes only what its
figures need, and prints only their tables.  Progress goes to stderr: a bar on a
terminal (with the optional tqdm), one line per figure otherwise, with the time
spent computing and drawing; nothing with --json or --csv -.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ngf_spectral.cli.common import (
    add_command,
    add_output_arguments,
    check_outputs,
    print_json,
    print_table,
    progress_enabled,
    record,
    rows_csv,
    stderr_is_terminal,
    write_output,
)
from ngf_spectral.model.rheology import GLASS_BEADS

if TYPE_CHECKING:  # the heavy layers are imported when the command runs, not when the CLI starts
    from ngf_spectral.analysis.collapse import HstopGap
    from ngf_spectral.analysis.flow_rule import FlowRuleComparison
    from ngf_spectral.analysis.hysteresis import HysteresisFigureData
    from ngf_spectral.analysis.profiles import ProfileSet
    from ngf_spectral.analysis.transients import Transients
    from ngf_spectral.plotting.reproduce import FroudeFigureData


#: plotting.reproduce.FIGURE_NAMES, written out so that --help need not import matplotlib
#: (tests/test_figures.py checks that the two agree)
FIGURE_NAMES_FOR_HELP = ("fig2b_hstop", "fig4b_profiles", "fig5_froude", "phase_diagram", "branch_stability",
                         "spectral_convergence", "transients", "asymptotics", "flow_rule_error",
                         "hysteresis_curves", "hysteresis_branch", "hysteresis_loop", "wave_stability",
                         "wave_dispersion", "wellposedness")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="figures", metavar="DIR",
                   help="directory for the figures (default figures/; created if its parent exists)")
    p.add_argument("--formats", nargs="+", default=["png", "pdf"], choices=["png", "pdf", "svg"],
                   help="file formats (default png pdf)")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help=f"make only these figures ({' '.join(FIGURE_NAMES_FOR_HELP)})")
    p.add_argument("--small", action="store_true", help="coarse grids, for a quick smoke run")
    add_output_arguments(p, json_help="print the headline tables (and the files written) as one JSON "
                         "record instead of text", csv_help="also write the headline tables to FILE in long "
                         "form: one row per cell (table, row, column, value)")
    p.set_defaults(func=run)


DESCRIPTION = ("The main job: regenerate every figure of the paper that the toolkit reproduces (Fig. 2b, "
                "4b, 5a-c) and twelve more (phase diagram, branch stability, spectral convergence, transients, "
                "asymptotics, the flow rule's error, three of hysteresis, the well-posedness of simple shear, "
                "two of surface waves) as PNG and PDF, then print the headline "
                "numbers: H_stop at the paper's "
                "angles (Eq. 11 against Eq. 14), theta_stop at given H, Fr at the Fig. 4b heights, the "
                "Froude-collapse metrics of Fig. 5, the dynamics checks and the closed-form flow rule's error. "
                "--small is a coarse smoke run.")
UNITS_TEXT = ("H_stop and H in grain diameters d, angles in degrees, velocities in sqrt(G d), rates in 1/t0, "
          "Fr and the collapse metrics dimensionless, times in seconds")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "reproduce", help="the main job: regenerate every figure and print the headline numbers",
                    description=DESCRIPTION,
                    examples=["ngf-spectral reproduce", "ngf-spectral reproduce --only fig5_froude --formats png",
                              "ngf-spectral reproduce --small --out /tmp/figs --json"],
                    units=UNITS_TEXT)
    add_arguments(p)


@dataclass
class Table:
    """One headline table: its title lines, columns and rows, and lines printed after it."""

    name: str
    title: list[str]
    columns: list[str] = field(default_factory=list)
    rows: list[list[Any]] = field(default_factory=list)
    after: list[str] = field(default_factory=list)

    def print(self) -> None:
        for line in self.title:
            print(line)
        if self.columns:
            print_table(self.columns, self.rows)
        for line in self.after:
            print(line)


def _check_out(out: str) -> None:
    """The output directory must exist or have an existing parent: a typo must not silently
    create a tree of directories, and an impossible place (/proc/x) is a one-line error."""
    if os.path.isdir(out):
        if not os.access(out, os.W_OK | os.X_OK):
            raise ValueError(f"--out {out!r}: the directory is not writable")
        return
    if os.path.exists(out):
        raise ValueError(f"--out {out!r} exists and is not a directory")
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise ValueError(f"--out {out!r}: the parent directory {parent!r} does not exist "
                         "(create it first; only the last level is created)")
    try:
        os.mkdir(out)
    except OSError as exc:
        raise ValueError(f"--out {out!r}: cannot create the directory: {exc.strerror or exc}") from None


def run(args: argparse.Namespace) -> int:
    check_outputs(args, {"--csv": args.csv})
    import matplotlib

    matplotlib.use("Agg")
    from ngf_spectral.analysis.collapse import hstop_gap
    from ngf_spectral.plotting.reproduce import FIGURE_NAMES, make_all

    if args.only is not None:
        unknown = [n for n in args.only if n not in FIGURE_NAMES]
        if unknown:
            raise ValueError(f"--only {' '.join(unknown)}: no such figure; choose from {' '.join(FIGURE_NAMES)}")
    _check_out(args.out)
    t0 = time.perf_counter()
    show = progress_enabled(args)
    text = not args.json and args.csv != "-"
    wanted = [n for n in FIGURE_NAMES if args.only is None or n in args.only]
    bar = _bar(len(wanted)) if show and stderr_is_terminal() else None

    def progress(line: str) -> None:
        if bar is not None:
            bar.write(line, file=sys.stderr)
            bar.update(1)
        elif show:
            print(line, file=sys.stderr, flush=True)

    tables: list[Table] = []

    def add(new: list[Table]) -> None:
        tables.extend(new)
        if text:  # each table as soon as its numbers exist
            for t in new:
                t.print()
            sys.stdout.flush()

    add(material_and_hstop_tables(hstop_gap()))

    def on_result(name: str, result: Any) -> None:
        if name in TABLES_OF_FIGURE:
            add(TABLES_OF_FIGURE[name](result))

    try:
        rep = make_all(args.out, formats=args.formats, progress=progress, small=args.small, only=args.only,
                       on_result=on_result)
    finally:
        if bar is not None:
            bar.close()
    for name, why in rep.skipped.items():
        if show:
            print(f"skipped {name}: {why}", file=sys.stderr)
    elapsed = time.perf_counter() - t0
    compute, draw = sum(rep.compute_seconds.values()), sum(rep.draw_seconds.values())
    if args.csv:
        cells = [{"table": t.name, "row": i, "column": c, "value": v}
                 for t in tables for i, row in enumerate(t.rows) for c, v in zip(t.columns, row, strict=True)]
        write_output(args.csv, lambda fh: rows_csv(fh, cells))
    if args.json:
        results = {
            "tables": [{"name": t.name, "title": " ".join(t.title).strip(), "columns": t.columns, "rows": t.rows,
                        "notes": t.after} for t in tables],
            "files": [str(f) for f in rep.files], "compute_seconds": dict(rep.compute_seconds),
            "draw_seconds": dict(rep.draw_seconds), "skipped": dict(rep.skipped), "elapsed_seconds": elapsed,
        }
        params = {"out": args.out, "formats": args.formats, "only": args.only, "small": args.small,
                  **{f.name: getattr(GLASS_BEADS, f.name) for f in GLASS_BEADS.__dataclass_fields__.values()}}
        print_json(record("Reproduction", results, params,
                          {"compute_seconds": "s", "draw_seconds": "s", "elapsed_seconds": "s"}))
    if show:
        print(f"done: {len(rep.files)} files in {args.out}/, {elapsed:.1f} s "
              f"(computing {compute:.1f} s, drawing and saving {draw:.1f} s)", file=sys.stderr)
    return 0


def _bar(total: int) -> Any:
    """A tqdm bar over the figures, or None without tqdm (then one line per figure)."""
    try:
        from tqdm import tqdm  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ImportError:
        return None
    return tqdm(total=total, unit="figure", desc="ngf-spectral reproduce", file=sys.stderr, leave=False)


def material_and_hstop_tables(g: HstopGap) -> list[Table]:
    """The material, H_stop at the paper's angles (Eq. 11 vs Eq. 14) and theta_stop(H)."""
    m = GLASS_BEADS
    return [
        Table("material", [f"Glass beads: mu_s = {m.mu_s}, mu2 = {m.mu2}, b = {m.b}, A = {m.A}, "
                           f"phi = {m.phi}; theta_1 = {m.theta1_deg:.4f} deg, theta_2 = {m.theta2_deg:.4f} deg"]),
        Table("hstop", ["\nH_stop/d at the paper's angles: theory (Eq. 11) against the empirical fit (Eq. 14)"],
              ["theta_deg", "Eq.11", "Eq.14", "Eq.11/Eq.14"],
              [[float(t), float(a), float(b), float(a / b)]
               for t, a, b in zip(g.theta_deg, g.hstop_eq11, g.hstop_eq14, strict=True)]),
        Table("theta_stop", ["\ntheta_stop(H) in degrees: the angle below which a layer of thickness H stops"],
              ["H/d", "Eq.11", "Eq.14", "gap (deg)"],
              [[float(h), float(a), float(b), float(a - b)]
               for h, a, b in zip(g.H, g.theta_stop_eq11, g.theta_stop_eq14, strict=True)]),
    ]


def profiles_tables(profiles: list[ProfileSet]) -> list[Table]:
    """Fr and v_surface at the Fig. 4b heights."""
    ps = {p.z_top: p for p in profiles}
    p5, p0 = ps.get(0.5), ps.get(0.0)
    first = p5 if p5 is not None else p0
    assert first is not None, "no Fig. 4b profiles"
    rows = []
    for i, r in enumerate(first.R):
        row: list[Any] = [float(r), float(first.H[i])]
        for p in (p5, p0):
            row += [float(p.Fr[i]), float(p.surface_velocity[i])] if p is not None else ["-", "-"]
        row.append(int(max(p.N[i] for p in (p5, p0) if p is not None)))
        rows.append(row)
    return [Table("fig4b", ["\nFig. 4b heights at theta = 24 deg (Jop): Fr and v_surface/sqrt(G d)"],
                  ["H/H_stop", "H/d", "Fr z_top=d/2", "v_s z_top=d/2", "Fr z_top=0", "v_s z_top=0", "N"], rows)]


def collapse_tables(froude: FroudeFigureData) -> list[Table]:
    """The Froude-collapse metrics of Fig. 5."""
    R = next(iter(froude.metrics.values())).R
    rows = []
    for k, mt in froude.metrics.items():
        rows.append([f"({k}) {mt.description}"] + [f"{s:.3g}" for s in mt.spread]
                    + [f"{mt.spread_max:.3g}", f"{mt.beta_rms:.3g}", f"{mt.beta_max:.3g}"])
    return [Table(
        "collapse",
        ["\nFroude collapse (Fig. 5): spread = (max - min)/mean of Fr over the angles at matched H/H_stop;",
         "dev = |Fr - beta H/H_stop|/(beta H/H_stop) over the figure's points (H = 12-80 d) with H/H_stop > 2"],
        ["variant"] + [f"spread@R={r:g}" for r in R] + ["spread max", "dev RMS", "dev max"], rows)]


def dynamics_tables(tr: Transients) -> list[Table]:
    """The dynamics checks: measured rates against the eigen solver, evolution against continuation."""
    rows = []
    for key, rc in (("stop", tr.stop), ("tilt", tr.tilt), ("onset", tr.onset.growth)):
        rows.append([key, tr.labels[key], f"{rc.fit.rate:.10f}", f"{rc.sigma:.10f}", f"{rc.relative_error:.1e}",
                     rc.evolution.stats.steps])
    rl = tr.relax
    return [Table(
        "dynamics",
        ["\nDynamics (method of lines, Radau, z_top = d/2, theta = 24 deg): measured rate vs eigen sigma (1/t0)"],
        ["case", "setup", "fitted rate", "eigen sigma", "rel. error", "steps"], rows,
        [f"Bagnold -> steady: t = {rl.t_steady:.1f} t0; max|g - g_continuation|/max g = {rl.g_error:.2e}; "
         f"Fr = {rl.Fr_evolved:.10f} (evolved) vs {rl.Fr_continuation:.10f} (continuation); "
         f"approach rate {rl.approach.rate:.6f} vs flowing-state sigma {rl.sigma_flowing:.6f}",
         f"onset saturation: max|g - g_continuation|/max g = {tr.onset.g_error:.2e}"])]


def flow_rule_tables(cmp: FlowRuleComparison) -> list[Table]:
    """The closed-form flow rule against the continuation of Eq. 18."""
    return [Table(
        "flow_rule",
        ["\nClosed-form flow rule Fr_rule(R) against the continuation of Eq. 18 (relative error)"],
        ["points", "R min", "R max", "max rel. error", "at R", "stated bound", "max continuation error"],
        [[int(cmp.R.size), float(cmp.R.min()), float(cmp.R.max()), f"{cmp.worst_error:.3g}",
          f"{cmp.worst_R:.6g}", f"{cmp.bound:.3g}", f"{float(cmp.continuation_error.max()):.2g}"]])]


def hysteresis_tables(data: HysteresisFigureData) -> list[Table]:
    """H_start and H_stop (the fold) at a few of the figure's angles, per delta_mu (issue 13)."""
    import numpy as np

    rows = []
    for c, tM in zip(data.curves, data.theta_maxwell_deg, strict=True):
        pick = sorted({int(i) for i in np.linspace(0, c.theta_deg.size - 1, 5).round()})
        for i in pick:
            p = c.points[i]
            rows.append([c.parameters["delta_mu"], f"{p.theta_deg:.4f}", f"{p.hstart_over_d:.10g}",
                         f"{p.hstop_over_d:.10g}", f"{p.hstop_error:.1e}"])
        rows.append([c.parameters["delta_mu"], f"theta_M = {tM:.6f}", "inf below theta_1", "", ""])
    return [Table("hysteresis", ["\nVelocity-weakening law: H_start (Eq. 11) and H_stop (fold of the flowing branch), in d"],
                  ["delta_mu", "theta_deg", "H_start/d", "H_stop/d", "H_stop error"], rows)]


#: The headline tables each figure's data give (the others give none).
TABLES_OF_FIGURE: dict[str, Callable[[Any], list[Table]]] = {
    "fig4b_profiles": profiles_tables, "fig5_froude": collapse_tables, "transients": dynamics_tables,
    "flow_rule_error": flow_rule_tables, "hysteresis_curves": hysteresis_tables}
