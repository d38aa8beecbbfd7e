"""The main job: compute every figure's data, draw it, save it (``ngf-spectral reproduce``).

Each figure is a :class:`FigureJob`: a *compute* step that returns a frozen
result (carrying its resolution N and an error estimate) and a *draw* step that
turns it into a :class:`matplotlib.figure.Figure`.  :func:`make_all` runs the
jobs asked for -- and only those: ``only=("fig5_froude",)`` computes nothing
else -- timing computing and drawing (with saving) separately, and hands each
result to a callback as soon as it exists, so that the command line can print
a table while the rest is still being computed.

=====================  ==========================================  ==================
name                   what                                        paper
=====================  ==========================================  ==================
fig2b_hstop            H_stop/d vs theta: Eq. 11, Eq. 14, Robin     Fig. 2b
fig4b_profiles         v/v_s vs z/H at 24 deg, z_top = d/2 and 0    Fig. 4b
fig5_froude            Fr vs H/H_stop, panels (a) (b) (c)           Fig. 5
phase_diagram          flow / no flow in (theta, H), Fr contours    beyond
branch_stability       growth rates along the branch at 24 deg      beyond
spectral_convergence   error vs N, z_top = 0 and 1/2                beyond
transients             free-surface velocity vs time (dynamics)     beyond
asymptotics            expansions vs numerics                       beyond
flow_rule_error        the closed-form flow rule's error vs R      beyond
hysteresis_curves      H_start, H_stop (fold) vs theta, delta_mu    beyond (issue 13)
hysteresis_branch      Fr vs H through the fold at 24 deg           beyond (issue 13)
hysteresis_loop        tilting up and down by the method of lines  beyond (issue 13)
wave_stability         long-wave stability diagram in (theta, H)   beyond (issue 22)
wave_dispersion        surface-mode growth rate vs k H             beyond (issue 22)
wellposedness          C(I) window; Re lambda(k): local/reg./NGF   beyond (issue 21)
=====================  ==========================================  ==================
"""

from __future__ import annotations

import logging
import os
import pickle
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ngf_spectral.analysis.asymptotics import compare_with_numerics
from ngf_spectral.analysis.collapse import (
    PAPER_ANGLES_DEG,
    CollapseMetrics,
    FroudeVariant,
    collapse_metrics,
    froude_variants,
)
from ngf_spectral.analysis.convergence import convergence_study
from ngf_spectral.analysis.flow_rule import comparison_grid, flow_rule_comparison
from ngf_spectral.analysis.froude import FroudeCurve, froude_curve
from ngf_spectral.analysis.hstop_curves import hstop_curves
from ngf_spectral.analysis.hysteresis import branch_froude, hysteresis_figure_data
from ngf_spectral.analysis.hysteresis_loop import loop_convergence
from ngf_spectral.analysis.phase_map import phase_map
from ngf_spectral.analysis.profiles import FIG4B_R, ProfileSet, profile_sets
from ngf_spectral.analysis.stability import stability_exchange
from ngf_spectral.analysis.surface_waves import wave_diagram, wave_dispersion_set
from ngf_spectral.analysis.transients import Transients, transient_checks
from ngf_spectral.analysis.wellposedness import wellposedness_figure_data
from ngf_spectral.blas import blas_capped
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.plotting.asymptotics_figure import asymptotics_figure
from ngf_spectral.plotting.branch_stability import plot_branch_stability
from ngf_spectral.plotting.fig2b_hstop import plot_hstop
from ngf_spectral.plotting.fig4b_profiles import plot_profiles
from ngf_spectral.plotting.fig5_froude import plot_froude
from ngf_spectral.plotting.flow_rule_figure import flow_rule_figure
from ngf_spectral.plotting.hysteresis_figure import (
    plot_hysteresis_branch,
    plot_hysteresis_curves,
    plot_hysteresis_loop,
)
from ngf_spectral.plotting.phase_diagram import plot_phase
from ngf_spectral.plotting.spectral_convergence import plot_convergence
from ngf_spectral.plotting.style import close_figure, save_figure
from ngf_spectral.plotting.transients_figure import plot_transients
from ngf_spectral.plotting.wave_figures import plot_wave_diagram, plot_wave_dispersion
from ngf_spectral.plotting.wellposedness_figure import plot_wellposedness
from ngf_spectral.results import FrozenResult

__all__ = ["FroudeFigureData", "FigureJob", "FIGURE_JOBS", "FIGURE_NAMES", "Reproduction", "make_all",
           "draw_workers"]

log = logging.getLogger(__name__)

FORMATS = ("png", "pdf", "svg")


@dataclass(frozen=True, eq=False)
class FroudeFigureData(FrozenResult):
    """What Fig. 5 shows: the three variants, their collapse metrics and Eq. 18's exact curve."""

    variants: Mapping[str, FroudeVariant]
    metrics: Mapping[str, CollapseMetrics]
    exact: FroudeCurve


def _froude_data(small: bool) -> FroudeFigureData:
    if small:
        variants = froude_variants(angles=PAPER_ANGLES_DEG[::2], H=(12.0, 30.0, 80.0))
    else:
        variants = froude_variants(angles=PAPER_ANGLES_DEG)
    metrics = {k: collapse_metrics(v) for k, v in variants.items()}
    exact = froude_curve(np.linspace(1.0, 100.0, 60 if small else 300))
    return FroudeFigureData(MappingProxyType(variants), MappingProxyType(metrics), exact)


def _stability_data(small: bool) -> Any:
    hs = float(JopRheology(GLASS_BEADS).hstop(24.0))
    R = np.concatenate([np.linspace(0.5, 1.0, 6 if small else 13), np.geomspace(1.02, 5.0, 6 if small else 24)])
    return stability_exchange(GLASS_BEADS, 24.0, R * hs)


@dataclass(frozen=True)
class FigureJob:
    """One figure of the main job: how to compute its data and how to draw them.

    Attributes
    ----------
    name : str
        File stem and the name ``--only`` takes.
    what : str
        One line for the progress report.
    compute : callable ``(small) -> result``
        ``small`` asks for coarse grids (a smoke run).
    draw : callable ``(result) -> Figure``
    in_small_run : bool
        False for figures too slow for ``--small`` (skipped there, with a note).
    """

    name: str
    what: str
    compute: Callable[[bool], Any]
    draw: Callable[[Any], Figure]
    in_small_run: bool = True


FIGURE_JOBS: tuple[FigureJob, ...] = (
    FigureJob("fig2b_hstop", "H_stop(theta), Eq. 11 vs Eq. 14 and Robin BCs",
              lambda small: hstop_curves(theta_deg=np.linspace(21.0, 32.7, 30 if small else 120)), plot_hstop),
    FigureJob("fig4b_profiles", "velocity profiles at 24 deg, z_top = d/2 and 0",
              lambda small: profile_sets(R=(1.1, 4.1, 20.0) if small else FIG4B_R), plot_profiles),
    FigureJob("fig5_froude", "Fr vs H/H_stop, (a) Eq. 11, (b) Eq. 14, (c) consistent rheology", _froude_data,
              lambda d: plot_froude(dict(d.variants), exact=d.exact, metrics=dict(d.metrics))),
    FigureJob("phase_diagram", "flow/no-flow map with Fr contours",
              lambda small: phase_map(np.linspace(21.5, 32.0, 5), 8) if small else phase_map(), plot_phase),
    FigureJob("branch_stability", "growth rates of g = 0 and of the flowing state", _stability_data,
              plot_branch_stability),
    FigureJob("spectral_convergence", "error vs N for z_top = 0 and d/2",
              lambda small: convergence_study(n=np.arange(6, 40, 6) if small else None), plot_convergence),
    FigureJob("transients", "free-surface velocity vs time (method of lines)", lambda small: transient_checks(),
              plot_transients, in_small_run=False),
    FigureJob("asymptotics", "onset and tall-layer asymptotics vs numerics",
              lambda small: compare_with_numerics(R_max=1e3 if small else 1e4), asymptotics_figure),
    FigureJob("flow_rule_error", "the closed-form flow rule against the continuation of Eq. 18",
              lambda small: flow_rule_comparison(comparison_grid(60) if small else None), flow_rule_figure),
    FigureJob("hysteresis_curves", "H_start and H_stop (the fold) vs theta, velocity-weakening law",
              lambda small: hysteresis_figure_data((0.02,) if small else (0.01, 0.02), 8 if small else 20),
              plot_hysteresis_curves),
    FigureJob("hysteresis_branch", "Fr vs H through the fold at 24 deg, delta_mu = 0.02",
              lambda small: branch_froude(VelocityWeakeningRheology(GLASS_BEADS, 0.02), 24.0),
              plot_hysteresis_branch),
    FigureJob("hysteresis_loop", "tilting a 3 d layer up from rest and down (method of lines), rates -> 0",
              # three rates a factor 2 apart, the curves sampled every 0.01 deg (the crossings are
              # events of one integration per leg, issue 23)
              lambda small: loop_convergence(VelocityWeakeningRheology(GLASS_BEADS, 0.02), 3.0,
                                             (4e-3, 1e-3) if small else (4e-3, 2e-3, 1e-3), dtheta=0.01),
              plot_hysteresis_loop),
    # modest grids: 5 angles x 4 threshold scans and 8 dispersion relations
    FigureJob("wave_stability", "long-wave stability diagram in (theta, H/d), three t0 and local mu(I)",
              lambda small: wave_diagram(theta_deg=[22.0, 26.0, 29.0] if small else None,
                                         scan_points=6 if small else 8), plot_wave_diagram),
    FigureJob("wave_dispersion", "surface-mode growth rate vs k H at four H/H_stop, NGF and local mu(I)",
              lambda small: wave_dispersion_set(points=15 if small else 30), plot_wave_dispersion),
    FigureJob("wellposedness", "well-posedness: C(I) and Re lambda(k) of local, regularised mu(I) and NGF",
              lambda small: wellposedness_figure_data(small=small), plot_wellposedness),
)

#: The names ``make_all(only=...)`` (and ``ngf-spectral reproduce --only``) accept, in the order they are made.
FIGURE_NAMES: tuple[str, ...] = tuple(job.name for job in FIGURE_JOBS)


@dataclass(frozen=True, eq=False)
class Reproduction(FrozenResult):
    """What :func:`make_all` computed and wrote.

    Attributes
    ----------
    results : mapping name -> result
        The computed data of every figure made (see :data:`FIGURE_JOBS`).
    files : tuple of Path
    compute_seconds, draw_seconds : mapping name -> float
        Wall time of computing the data, and of drawing and saving the figure.
    skipped : mapping name -> str
        Figures asked for but not made, and why.
    """

    results: Mapping[str, Any]
    files: tuple[Path, ...]
    compute_seconds: Mapping[str, float]
    draw_seconds: Mapping[str, float]
    skipped: Mapping[str, str]

    @property
    def profiles(self) -> list[ProfileSet] | None:
        """Fig. 4b's profile sets, if that figure was made."""
        return self.results.get("fig4b_profiles")

    @property
    def froude(self) -> FroudeFigureData | None:
        """Fig. 5's variants and collapse metrics, if that figure was made."""
        return self.results.get("fig5_froude")

    @property
    def transients(self) -> Transients | None:
        """The dynamics checks, if the transients figure was made."""
        return self.results.get("transients")


def _check_request(formats: Sequence[str], only: Sequence[str] | None) -> None:
    for ext in formats:
        if ext not in FORMATS:
            raise ValueError(f"format {ext!r} is not one of {', '.join(FORMATS)}")
    for name in only or ():
        if name not in FIGURE_NAMES:
            raise ValueError(f"figure {name!r} is not one of {', '.join(FIGURE_NAMES)}")


def draw_workers(requested: int | None = None) -> int:
    """How many processes draw figures while the main process computes (0: draw in line).

    ``requested`` (or the environment variable ``NGF_SPECTRAL_DRAW_WORKERS``) wins.  By default
    one when the process may use two cores or more, whatever the load: the computing is one
    thread (BLAS capped) and the drawing about half of it, so one drawing process keeps up.
    Measured on the shared 2-core machine at load average ~1.5 (issue 23, 2026-12-20; three
    runs each, alternating): the whole job 29.5-32.7 s with one drawing process against
    38.9-47.0 s in line.  (The earlier rule, one per core not busy by the load average,
    dated from drawing processes forked per figure, each importing pyplot and loading fonts
    again, with the computing waiting for each drawing: measured slower at load 7-10.)
    Drawing in workers needs the ``fork`` start method (the child inherits the figure
    functions), so on other platforms it is always 0.
    """
    import multiprocessing

    if "fork" not in multiprocessing.get_all_start_methods() or not sys.platform.startswith("linux"):
        return 0
    if requested is None:
        env = os.environ.get("NGF_SPECTRAL_DRAW_WORKERS")
        if env is not None:
            requested = int(env)
    if requested is not None:
        return max(int(requested), 0)
    return 1 if len(os.sched_getaffinity(0)) >= 2 else 0


def _draw_job(job: FigureJob, result: Any, out: Path, formats: Sequence[str]) -> tuple[list[Path], float]:
    t0 = time.perf_counter()
    fig = job.draw(result)
    written = save_figure(fig, out, job.name, formats)
    close_figure(fig)  # pyplot holds every figure it made until closed
    return written, time.perf_counter() - t0


def _drawing_process(conn: Any, jobs: Mapping[str, FigureJob], out: Path, formats: Sequence[str]) -> None:
    """Body of a drawing process (fork): figures drawn one after another as their data arrive.

    Each message is ``(name, path of the pickled result)``, or None to stop; each answer is
    ``("ok", files, seconds)`` or ``("error", traceback, 0.0)``.  One BLAS thread; one process
    for the whole job, so matplotlib's imports and fonts are paid for once.
    """
    import signal

    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    # Ctrl-C reaches the whole process group: the main process answers it and stops this one
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with threadpool_limits(limits=1):
        while True:
            try:
                message = conn.recv()
            except EOFError:  # the main process is gone
                break
            if message is None:
                break
            name, path = message
            try:
                with open(path, "rb") as f:
                    result = pickle.load(f)
                os.unlink(path)
                written, seconds = _draw_job(jobs[name], result, out, formats)
                conn.send(("ok", [str(p) for p in written], seconds))
            except BaseException:  # reported to the main process, which raises
                conn.send(("error", traceback.format_exc(), 0.0))
    conn.close()


class _Drawings:
    """The figures being drawn, in the order computed: in line, or by long-lived forked processes.

    ``submit`` hands a figure's data over (pickled to a private temporary file, so that the
    message is small and sending never waits for a busy drawer) and returns at once; ``ready``
    says whether the oldest figure not yet collected is drawn; ``collect`` waits for it.  With
    ``workers`` processes figure i goes to process i mod ``workers``, each drawing its figures
    in order, so the answers are collected in the figures' order.  A result that cannot be
    pickled is drawn in line.
    """

    def __init__(self, jobs: Sequence[FigureJob], out: Path, formats: Sequence[str], workers: int) -> None:
        self.jobs = {job.name: job for job in jobs}
        self.out, self.formats = out, tuple(formats)
        self.queue: list[tuple[FigureJob, Any]] = []  # (job, drawing process's connection or (files, seconds))
        self.processes: list[tuple[Any, Any]] = []
        self.submitted = 0  # figures handed to the drawing processes
        self.tmp: str | None = None
        if workers <= 0:
            return
        import multiprocessing

        self.tmp = tempfile.mkdtemp(prefix="ngf-spectral-draw-")
        ctx = multiprocessing.get_context("fork")
        for _ in range(workers):
            mine, theirs = ctx.Pipe()
            proc = ctx.Process(target=_drawing_process, args=(theirs, self.jobs, out, self.formats), daemon=True)
            proc.start()
            theirs.close()
            self.processes.append((proc, mine))

    def submit(self, job: FigureJob, result: Any) -> None:
        if self.processes:
            try:
                # results pickle read-only and back (results.FrozenResult.__getstate__)
                data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError):
                data = None
            if data is not None:
                assert self.tmp is not None
                # numbered by submission (the queue shrinks as figures are collected)
                path = os.path.join(self.tmp, f"{self.submitted}.pickle")
                with open(path, "wb") as f:
                    f.write(data)
                proc, conn = self.processes[self.submitted % len(self.processes)]
                self.submitted += 1
                conn.send((job.name, path))
                self.queue.append((job, (proc, conn)))
                return
        self.queue.append((job, _draw_job(job, result, self.out, self.formats)))

    def ready(self) -> bool:
        if not self.queue:
            return False
        handle = self.queue[0][1]
        return isinstance(handle[0], list) or bool(handle[1].poll())

    def collect(self) -> tuple[FigureJob, list[Path], float]:
        job, handle = self.queue.pop(0)
        if isinstance(handle[0], list):
            return job, handle[0], handle[1]
        proc, conn = handle
        try:
            status, payload, seconds = conn.recv()
        except EOFError:
            status, payload, seconds = "error", f"the drawing process died (exit code {proc.exitcode})", 0.0
        if status != "ok":
            raise RuntimeError(f"drawing {job.name} failed:\n{payload}")
        return job, [Path(p) for p in payload], seconds

    def close(self) -> None:
        """Stop the drawing processes (at once if figures are still queued: an error) and clean up."""
        for _, conn in self.processes:
            try:
                conn.send(None)
            except OSError:
                pass
        for proc, conn in self.processes:
            if self.queue and proc.is_alive():
                proc.terminate()
            proc.join()
            conn.close()
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)


@blas_capped
def make_all(
    out_dir: str | Path = "figures",
    *,
    formats: Sequence[str] = ("png", "pdf"),
    progress: Callable[[str], None] | None = None,
    small: bool = False,
    only: Sequence[str] | None = None,
    on_result: Callable[[str, Any], None] | None = None,
    workers: int | None = None,
) -> Reproduction:
    """Compute the figures' data and write ``out_dir/<name>.png`` (and ``.pdf``).

    Parameters
    ----------
    out_dir : path
        Created if missing (not its parents).
    formats : sequence of {"png", "pdf", "svg"}
    progress : callable, optional
        Called with one line per figure (``ngf-spectral reproduce`` prints it to stderr).
    small : bool
        Coarse grids (fewer angles and thicknesses): for smoke runs.
    only : sequence of str, optional
        Names of the figures to make (:data:`FIGURE_NAMES`; default all).  Only
        their data are computed.  An unknown name raises ``ValueError`` before
        anything is computed.
    on_result : callable ``(name, result)``, optional
        Called as soon as a figure's data exist (before it is drawn).
    workers : int, optional
        Processes that draw and save figures while this one computes the next
        (:func:`draw_workers`: by default one on two cores or more; 0 draws in line).  The
        figures, the results and the order of ``progress`` lines are the same either
        way; ``draw_seconds`` is then each figure's time in its worker.
    """
    _check_request(formats, only)
    out = Path(out_dir)
    out.mkdir(exist_ok=True)
    say = progress or (lambda s: log.info("%s", s))
    wanted = FIGURE_NAMES if only is None else tuple(n for n in FIGURE_NAMES if n in set(only))
    results: dict[str, Any] = {}
    files: list[Path] = []
    compute_s: dict[str, float] = {}
    draw_s: dict[str, float] = {}
    skipped: dict[str, str] = {}
    jobs = [job for job in FIGURE_JOBS if job.name in wanted]
    n_workers = draw_workers(workers) if len(jobs) > 1 else 0
    drawings = _Drawings(jobs, out, formats, n_workers)

    def collect() -> None:
        job, written, seconds = drawings.collect()
        files.extend(written)
        draw_s[job.name] = seconds
        say(f"[{len(draw_s)}] {job.name}: {job.what} -> {', '.join(str(p) for p in written)} "
            f"(compute {compute_s[job.name]:.1f} s, draw {seconds:.1f} s)")

    try:
        for job in jobs:
            if small and not job.in_small_run:
                skipped[job.name] = "not in --small mode"
                continue
            t0 = time.perf_counter()
            results[job.name] = job.compute(small)
            compute_s[job.name] = time.perf_counter() - t0
            if on_result is not None:
                on_result(job.name, results[job.name])
            drawings.submit(job, results[job.name])
            while drawings.ready():  # in order: the progress lines and files keep the figures' order
                collect()
        while drawings.queue:
            collect()
    finally:
        drawings.close()  # an error above: no drawing process is left behind
    return Reproduction(MappingProxyType(results), tuple(files), MappingProxyType(compute_s),
                        MappingProxyType(draw_s), MappingProxyType(skipped))
