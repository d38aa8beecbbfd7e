"""Sweeps on any executor: input order, per-point failures, progress, export, the CLI.

Reference for every swept value: the same solve called directly
(:func:`ngf_spectral.analysis.incline.solve_incline`) in this process, and Eq. 11
written out for H_stop.  Sweeps are kept to a few points (the process pool
has 2 workers at most) so that the file runs in a few seconds.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import functools
import io
import json
import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ngf_spectral import GLASS_BEADS, NoSteadyStateError
from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import to_csv, to_dict
from ngf_spectral.io.sweep import (
    SerialExecutor,
    SweepResult,
    default_workers,
    grid,
    hstop_point,
    incline_point,
    sweep,
)

M = GLASS_BEADS
T2 = M.theta2_deg


def eq11(theta: float, A: float = M.A) -> float:
    mu = math.tan(math.radians(theta))
    return 0.5 * math.pi * A * math.sqrt((M.mu2 - mu) / (M.delta_mu * (mu - M.mu_s)))


def test_grid_order_and_validation() -> None:
    g = grid(theta_deg=[22.0, 24.0], H_over_d=np.array([5.0, 10.0, 20.0]), rheology="jop")
    assert len(g) == 6
    assert g[0] == {"theta_deg": 22.0, "H_over_d": 5.0, "rheology": "jop"}
    assert [p["H_over_d"] for p in g[:3]] == [5.0, 10.0, 20.0]  # last axis fastest
    with pytest.raises(ValueError, match="empty"):
        grid(theta_deg=[])
    with pytest.raises(ValueError, match="at least one axis"):
        grid()


POINTS = [
    {"theta_deg": 24.0, "H_over_d": 10.0},
    {"theta_deg": 34.0, "H_over_d": 10.0},          # above theta_2: NoSteadyStateError, recorded
    {"theta_deg": 26.0, "H_over_d": 1.0},           # below H_stop: static
    {"theta_deg": 22.0, "H_over_d": 30.0, "rheology": "linear", "A": 0.6},
    {"theta_deg": 95.0, "H_over_d": 10.0},          # invalid: ValueError, recorded
]


def direct(p: dict[str, Any]) -> float | type[BaseException]:
    m = M.replace(**({"A": p["A"]} if "A" in p else {}))
    try:
        return solve_incline(m, p["theta_deg"], p["H_over_d"], rheology=p.get("rheology", "jop")).Fr
    except (NoSteadyStateError, ValueError) as exc:
        return type(exc)


def check_against_direct(res: SweepResult, points: list[dict[str, Any]]) -> None:
    assert [o.index for o in res.outcomes] == list(range(len(points)))
    for o, p in zip(res.outcomes, points, strict=True):
        assert o.parameters == p
        ref = direct(p)
        if isinstance(ref, type):
            assert o.status == "error" and o.error_type == ref.__name__ and o.result is None
            assert o.error.startswith(ref.__name__ + ": ")
        else:
            assert o.ok and o.result["Fr"] == ref  # the same computation: identical
            assert o.result["version"] and o.result["parameters"]["theta_deg"] == p["theta_deg"]


@pytest.mark.parametrize("make", [lambda: cf.ThreadPoolExecutor(max_workers=2), SerialExecutor],
                         ids=["threads", "serial"])
def test_sweep_in_order_with_recorded_failures(make) -> None:
    with make() as ex:
        res = sweep(incline_point, POINTS, executor=ex, quiet=True)
    check_against_direct(res, POINTS)
    assert res.n_failed == 2 and res.ok.tolist() == [True, False, True, True, False]
    assert res.results[1] is None and res.failures[0].error_type == "NoSteadyStateError"


def test_default_process_pool() -> None:
    pts = POINTS[:3]
    t0 = time.perf_counter()
    res = sweep(incline_point, pts, quiet=True)
    elapsed = time.perf_counter() - t0
    check_against_direct(res, pts)
    assert res.executor == "ProcessPoolExecutor" and res.workers == default_workers() <= 2
    assert elapsed < 30


class DaskLikeExecutor:
    """Only ``submit``, returning an object with ``result()`` (not a concurrent.futures.Future),
    evaluated lazily and out of order -- the shape of a cluster client's interface."""

    def __init__(self) -> None:
        self.submitted = 0

    class _Future:
        def __init__(self, fn, args) -> None:
            self.fn, self.args = fn, args

        def result(self):
            return self.fn(*self.args)

    def submit(self, fn, *args):
        self.submitted += 1
        return self._Future(fn, args)


def test_custom_executor_with_only_submit() -> None:
    ex = DaskLikeExecutor()
    res = sweep(incline_point, POINTS, executor=ex, quiet=True)
    assert ex.submitted == len(POINTS)
    check_against_direct(res, POINTS)
    assert res.executor == "DaskLikeExecutor" and res.workers is None


class ReversingExecutor(cf.Executor):
    """concurrent.futures futures that complete in reverse submission order."""

    def __init__(self) -> None:
        self.jobs: list[tuple[cf.Future, Any, tuple]] = []
        self.lock = threading.Lock()

    def submit(self, fn, /, *args, **kwargs):
        fut: cf.Future = cf.Future()
        self.jobs.append((fut, fn, args))
        if len(self.jobs) == len(POINTS):
            for f, g, a in reversed(self.jobs):
                f.set_result(g(*a))
        return fut


def test_out_of_order_completion_keeps_input_order() -> None:
    res = sweep(incline_point, POINTS, executor=ReversingExecutor(), quiet=True)
    check_against_direct(res, POINTS)


class BrokenTransport(cf.Executor):
    """Every future fails on ``result()`` (as when a result cannot be unpickled or a worker dies)."""

    def submit(self, fn, /, *args, **kwargs):
        fut: cf.Future = cf.Future()
        fut.set_exception(cf.process.BrokenProcessPool("a worker died"))
        return fut


def test_transport_failures_are_recorded_not_fatal() -> None:
    res = sweep(incline_point, POINTS[:2], executor=BrokenTransport(), quiet=True)
    assert res.n_failed == 2
    assert all(o.error_type == "BrokenProcessPool" and "could not be transported" in o.error for o in res.outcomes)


def test_unpicklable_function_needs_another_executor() -> None:
    with pytest.raises(ValueError, match="cannot be pickled"):
        sweep(lambda theta_deg, H_over_d: 0.0, POINTS[:1], quiet=True)
    with cf.ProcessPoolExecutor(1) as ex, pytest.raises(ValueError, match="cannot be pickled"):
        sweep(lambda theta_deg, H_over_d: 0.0, POINTS[:1], executor=ex, quiet=True)
    with cf.ThreadPoolExecutor(1) as ex:
        res = sweep(lambda x: 2 * x, [1, 2, 3], executor=ex, quiet=True)  # non-mapping points: fn(point)
    assert res.results == [2, 4, 6] and res.outcomes[0].parameters == {"point": 1}


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="callable"):
        sweep(3, POINTS)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="empty"):
        sweep(incline_point, [])
    with pytest.raises(ValueError, match="submit"):
        sweep(incline_point, POINTS, executor=object())
    with pytest.raises(ValueError, match="max_workers"):
        sweep(incline_point, POINTS, max_workers=0)


def test_progress_line_and_quiet() -> None:
    buf = io.StringIO()
    sweep(incline_point, POINTS[:3], executor=SerialExecutor(), min_interval=0.0, stream=buf)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 4  # one per point (no rate limit) and the final line
    assert lines[-1].startswith("ngf-spectral sweep: 3/3 points, 1 failed") and "done in" in lines[-1]
    buf = io.StringIO()
    sweep(incline_point, POINTS[:3], executor=SerialExecutor(), min_interval=3600.0, stream=buf)
    assert len(buf.getvalue().splitlines()) == 2  # rate-limited: the first and the final line
    buf = io.StringIO()
    sweep(incline_point, POINTS[:2], executor=SerialExecutor(), quiet=True, stream=buf)
    assert buf.getvalue() == ""


def test_partial_and_dict_of_axes() -> None:
    fn = functools.partial(hstop_point, rheology="jop")
    res = sweep(fn, {"theta_deg": [22.0, 25.0, 35.0, 15.0]}, executor=SerialExecutor(), quiet=True)
    got = [o.result["hstop_over_d"] for o in res.outcomes]
    assert got[0] == pytest.approx(eq11(22.0), rel=1e-14) and got[1] == pytest.approx(eq11(25.0), rel=1e-14)
    assert got[2] == 0.0 and got[3] == "inf"  # the limiting answers, JSON-safe
    assert res.function == "ngf_spectral.io.sweep:hstop_point"


def test_sweep_export() -> None:
    res = sweep(incline_point, POINTS, executor=SerialExecutor(), quiet=True)
    d = to_dict(res)
    json.dumps(d, allow_nan=False)
    assert d["kind"] == "SweepResult" and d["version"] and d["n_failed"] == 2
    cols = d["profiles"]
    assert cols["status"] == ["ok", "error", "ok", "ok", "error"]
    assert cols["Fr"][0] == res.results[0]["Fr"] and cols["A"][3] == 0.6 and cols["mu_s"][0] == M.mu_s
    buf = io.StringIO()
    to_csv(res, buf)
    rows = list(csv.DictReader(line for line in io.StringIO(buf.getvalue()) if not line.startswith("#")))
    assert len(rows) == 5 and [float(r["theta_deg"]) for r in rows] == [p["theta_deg"] for p in POINTS]
    assert float(rows[0]["Fr"]) == res.results[0]["Fr"]  # full precision (repr)
    assert rows[1]["error"].startswith("NoSteadyStateError: theta = 34 deg")


def test_cli_sweep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--theta", "24", "34", "--H", "5", "10", "--executor", "thread", "--workers", "2",
            "--csv", str(out), "--json", "--quiet"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    d = json.loads(captured.out)
    cols = d["profiles"]
    assert cols["status"] == ["ok", "ok", "error", "error"]
    assert cols["error_type"][2] == "NoSteadyStateError"
    for i, H in enumerate([5.0, 10.0]):
        assert cols["Fr"][i] == solve_incline(M, 24.0, H).Fr
    assert out.read_text().startswith("index,theta_deg,H_over_d")
    assert main(["sweep", "--theta", "24", "--H", "5", "--A", "0.4", "0.6", "--executor", "serial"]) == 0
    captured = capsys.readouterr()
    assert "2 points, 0 failed" in captured.out and "ngf-spectral sweep: 2/2 points" in captured.err


@pytest.mark.parametrize("argv, fragment", [
    (["sweep", "--theta", "nan", "--H", "5"], "theta"),
    (["sweep", "--theta", "24", "--H", "-5"], "H"),
    (["sweep", "--theta", "24", "--H", "5", "--A", "-1"], "A"),
    (["sweep", "--theta", "24", "--H", "5", "--workers", "0"], "workers"),
    (["sweep", "--theta", "24", "--H", "5", "--surface", "robin:x"], "robin"),
    (["sweep", "--theta", "24"], "required"),
])
def test_cli_sweep_errors(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


# -- BLAS threads inside workers ------------------------------------------------------------
def blas_threads_now(x: float) -> int:
    """The BLAS thread count where the point runs (module level: picklable)."""
    from threadpoolctl import threadpool_info

    return max([i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"] or [0])


def _blas_available() -> int:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=2, user_api="blas"):
        return blas_threads_now(0.0)


@pytest.mark.parametrize("make", [lambda: cf.ProcessPoolExecutor(2), lambda: cf.ThreadPoolExecutor(2), SerialExecutor])
def test_blas_threads_are_limited_in_workers(make) -> None:
    if _blas_available() < 2:
        pytest.skip("this BLAS runs one thread at most: nothing to limit")
    before = blas_threads_now(0.0)
    pts = [{"x": float(i)} for i in range(4)]
    with make() as ex:
        assert sweep(blas_threads_now, pts, executor=ex, quiet=True).results == [1] * 4  # the default
        assert sweep(blas_threads_now, pts, executor=ex, quiet=True, blas_threads=2).results == [2] * 4
    assert blas_threads_now(0.0) == before  # the caller's BLAS is given back as it was
    with pytest.raises(ValueError, match="blas_threads"):
        sweep(blas_threads_now, pts, executor=SerialExecutor(), blas_threads=0)


# -- a real distributed engine -------------------------------------------------------------------
def test_dask_local_cluster_runs_the_readme_example() -> None:
    """docs_examples/dask_sweep.py (in the README) on a dask.distributed LocalCluster of two worker
    processes: the outcomes equal the serial run's, bit for bit, in input order."""
    pytest.importorskip("dask.distributed", reason="the dask extra is not installed (pip install '.[dask]')")
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, str(root / "docs_examples" / "dask_sweep.py")], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "8 points on a dask cluster, 2 failed" in proc.stdout


def test_dask_local_cluster_in_process() -> None:
    """The same, in this process, with the thread-based cluster and against direct calls."""
    distributed = pytest.importorskip("dask.distributed", reason="the dask extra is not installed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        res = sweep(incline_point, POINTS, executor=client.get_executor(), quiet=True)
    check_against_direct(res, POINTS)
    assert [o.index for o in res.outcomes] == list(range(len(POINTS)))


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_plain_lines_elsewhere() -> None:
    pytest.importorskip("tqdm", reason="the progress extra is not installed")
    term = _Terminal()
    sweep(incline_point, POINTS[:3], executor=SerialExecutor(), min_interval=0.0, stream=term)
    text = term.getvalue()
    assert "\r" in text and "ngf-spectral sweep" in text and "3/3" in text  # a tqdm bar, redrawn in place
    log = io.StringIO()  # a pipe or a log file: lines, no carriage returns
    sweep(incline_point, POINTS[:3], executor=SerialExecutor(), min_interval=0.0, stream=log)
    assert "\r" not in log.getvalue() and log.getvalue().count("\n") == 4


def interrupted_at_two(x: float) -> float:
    if x == 2.0:
        raise KeyboardInterrupt
    return x


def test_ctrl_c_is_not_recorded_as_a_failure() -> None:
    """KeyboardInterrupt is not a point's failure: the sweep stops and re-raises it."""
    with pytest.raises(KeyboardInterrupt):
        sweep(interrupted_at_two, [{"x": float(i)} for i in range(5)], executor=SerialExecutor(), quiet=True)
    with cf.ThreadPoolExecutor(1) as ex, pytest.raises(KeyboardInterrupt):
        sweep(interrupted_at_two, [{"x": float(i)} for i in range(5)], executor=ex, quiet=True)
