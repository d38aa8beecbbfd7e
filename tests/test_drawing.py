"""How the main job draws: one layout per figure, long-lived drawing processes.

References: matplotlib's own drawing of the same figure (the files' bytes, or for the PDF its
panels' positions), and the order and content of what ``make_all`` reports.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ngf_spectral.plotting import reproduce as rp  # noqa: E402
from ngf_spectral.plotting.style import save_figure  # noqa: E402


def _math_figure(title: str = "(a) $\\sigma t_0$ and $e^{\\sigma t}$") -> Figure:
    fig = plt.figure(figsize=(5.0, 3.0), layout="constrained")
    axes = fig.subplots(1, 2)
    x = np.geomspace(1e-3, 1e2, 40)
    for ax in axes:
        ax.loglog(x, x**1.5, label=r"$x^{3/2}$")
        ax.set_xlabel(r"$k d$")
        ax.legend()
    axes[0].set_title(title)
    return fig


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    return buf.getvalue()


def test_save_figure_lays_out_once_and_keeps_the_layout_engine(tmp_path: Path) -> None:
    reference = _math_figure()
    reference.savefig(tmp_path / "ref.png", dpi=130)
    ref_positions = [ax.get_position().bounds for ax in reference.axes]
    fig = _math_figure()
    engine = fig.get_layout_engine()
    written = save_figure(fig, tmp_path, "f", ("png", "pdf", "svg"))
    assert [p.name for p in written] == ["f.png", "f.pdf", "f.svg"]
    assert (tmp_path / "f.png").read_bytes() == (tmp_path / "ref.png").read_bytes()  # the PNG as before
    assert fig.get_layout_engine() is engine
    # the PDF and SVG keep the PNG's layout: the panels exactly where the PNG has them
    assert [ax.get_position().bounds for ax in fig.axes] == ref_positions
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF") and (tmp_path / "f.svg").stat().st_size > 5000
    plt.close("all")


def _job(name: str, draw: Any = None) -> rp.FigureJob:
    def default_draw(result: Any) -> Figure:
        fig = plt.figure(figsize=(3.0, 2.0), layout="constrained")
        ax = fig.subplots()
        ax.semilogy(result["x"], result["y"])
        ax.set_title(f"{name} pid-independent")
        return fig

    return rp.FigureJob(name, f"test figure {name}", lambda small: None, draw or default_draw)


def _results(n: int) -> list[dict[str, np.ndarray]]:
    return [{"x": np.arange(1.0, 6.0), "y": np.arange(1.0, 6.0) ** (i + 1)} for i in range(n)]


@pytest.mark.skipif(rp.draw_workers(1) == 0, reason="no fork start method: drawing is always in line")
def test_drawing_processes_draw_in_order_and_the_same_bytes(tmp_path: Path) -> None:
    jobs = [_job(f"f{i}") for i in range(5)]
    results = _results(5)
    made = {}
    for workers in (0, 1, 2):
        out = tmp_path / str(workers)
        out.mkdir()
        drawings = rp._Drawings(jobs, out, ("png",), workers)
        got = []
        try:
            for i, (job, res) in enumerate(zip(jobs, results, strict=True)):
                drawings.submit(job, res)
                if i % 2:  # collected while others are still queued, as make_all does
                    got.append(drawings.collect())
            while drawings.queue:
                got.append(drawings.collect())
        finally:
            drawings.close()
        assert [job.name for job, _, _ in got] == [j.name for j in jobs]  # the figures' order, whatever the drawer
        assert all(files == [out / f"{job.name}.png"] and seconds > 0 for job, files, seconds in got)
        made[workers] = [(out / f"f{i}.png").read_bytes() for i in range(5)]
        assert drawings.tmp is None or not os.path.exists(drawings.tmp)  # the pickled data cleaned up
    assert made[0] == made[1] == made[2]
    plt.close("all")


@pytest.mark.skipif(rp.draw_workers(1) == 0, reason="no fork start method: drawing is always in line")
def test_a_failure_in_a_drawing_process_is_raised_and_unpicklable_data_drawn_in_line(tmp_path: Path) -> None:
    broken = _job("broken", lambda result: 1 / 0)
    drawings = rp._Drawings([broken], tmp_path, ("png",), 1)
    try:
        drawings.submit(broken, _results(1)[0])
        with pytest.raises(RuntimeError, match="(?s)drawing broken failed:.*ZeroDivisionError"):
            drawings.collect()
    finally:
        drawings.close()
    assert all(not proc.is_alive() for proc, _ in drawings.processes)
    # a result pickle cannot carry (a lambda inside) is drawn here, in this process, in its turn
    jobs = [_job("a"), _job("b", lambda result: _job("b").draw(result["data"]))]
    drawings = rp._Drawings(jobs, tmp_path, ("png",), 1)
    try:
        drawings.submit(jobs[0], _results(1)[0])
        drawings.submit(jobs[1], {"data": _results(1)[0], "f": lambda: None})
        got = [drawings.collect()[0].name for _ in range(2)]
    finally:
        drawings.close()
    assert got == ["a", "b"] and (tmp_path / "b.png").stat().st_size > 1000
    plt.close("all")


@pytest.mark.skipif(rp.draw_workers(1) == 0, reason="no fork start method: drawing is always in line")
def test_draw_workers_one_drawer_on_two_cores_whatever_the_load(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NGF_SPECTRAL_DRAW_WORKERS", raising=False)
    monkeypatch.setattr(os, "getloadavg", lambda: (9.0, 9.0, 9.0))
    for cores, expected in ((1, 0), (2, 1), (8, 1)):
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid, n=cores: set(range(n)))
        assert rp.draw_workers() == expected
    monkeypatch.setenv("NGF_SPECTRAL_DRAW_WORKERS", "0")
    assert rp.draw_workers() == 0 and rp.draw_workers(3) == 3
