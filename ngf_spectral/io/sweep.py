"""Parameter sweeps: independent solves over a grid, on any executor.

``sweep(fn, points, executor=None)`` calls ``fn(**point)`` for every point
and returns a :class:`SweepResult` whose outcomes are in the *input order*.
A point that raises is recorded (status ``"error"``, the exception type and
message), never fatal: one bad corner of a grid does not lose the rest.

Executors
---------
Anything with the :class:`concurrent.futures.Executor` interface (its
``submit(fn, *args)`` returning a future with ``result()``):

* default: a :class:`concurrent.futures.ProcessPoolExecutor` with
  ``min(2, cpu count)`` workers, created and shut down by the call;
* ``ThreadPoolExecutor`` (cheap start, useful for small sweeps and tests --
  numpy/scipy release the GIL in the dense linear algebra);
* :class:`SerialExecutor` (in-process, in order; for debugging);
* a dask.distributed cluster, unchanged: ``executor=client.get_executor()``
  (``Client.get_executor`` returns a ``concurrent.futures.Executor``; dask is
  not a dependency of this toolkit).

For process pools and clusters ``fn`` must be picklable -- a module-level
function such as :func:`incline_point` or :func:`hstop_point`, or a
``functools.partial`` of one -- and so must its results.

Many thicknesses at one angle are far cheaper with
:func:`ngf_spectral.analysis.incline.incline_curve` (one continuation for all H);
``sweep`` is for independent points: angles, materials, boundary conditions.

BLAS threads
------------
Each point is many small dense solves.  With the BLAS's own threads on top of
the pool's workers, a 50-point sweep on 8 workers ran 4-5x *slower* than
serial on a 2-core machine: every worker's OpenBLAS spawned threads on the same
cores.  ``blas_threads=1`` (the default) limits the BLAS of every worker to one
thread while a point runs (:mod:`threadpoolctl`, per call in worker processes
and on clusters; once around the whole sweep for in-process executors, whose
threads share one BLAS).  ``blas_threads=None`` leaves the BLAS alone.

Progress
--------
Long sweeps report progress on stderr: a bar on a terminal when the optional
:mod:`tqdm` is installed (``pip install ".[progress]"``), else a line (done/total,
failures, rate, ETA) at most once per ``min_interval`` seconds and at the end;
``quiet=True`` turns it off (``--quiet`` on the command line).

Interruption
------------
Ctrl-C (KeyboardInterrupt) cancels the points not yet started and, for the
pool the call created, stops its worker processes at once instead of waiting
for the points in flight; the KeyboardInterrupt is then re-raised.
:func:`shutdown_now` does the same for an executor of the caller's.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import itertools
import logging
import math
import os
import pickle
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    Material,
    Rheology,
    make_rheology,
    resolve_rheology,
)
from ngf_spectral.results import FrozenResult, Report, Result, report_of

__all__ = ["grid", "sweep", "SweepResult", "PointOutcome", "SerialExecutor", "incline_point", "hstop_point",
           "default_workers", "shutdown_now"]

log = logging.getLogger(__name__)


# -- grids -----------------------------------------------------------------------
def grid(**axes: Any) -> list[dict[str, Any]]:
    """The Cartesian product of the axes, as a list of keyword dicts (last axis fastest).

    A scalar (or a string) is a one-value axis.  Example:
    ``grid(theta_deg=[22, 24], H_over_d=[10, 20], rheology="jop")`` has 4 points.
    """
    if not axes:
        raise ValueError("grid needs at least one axis, e.g. grid(theta_deg=[22, 24])")
    names, values = [], []
    for name, v in axes.items():
        if isinstance(v, str | bytes) or not isinstance(v, Iterable):
            v = [v]
        v = list(v.tolist() if isinstance(v, np.ndarray) else v)
        if not v:
            raise ValueError(f"grid axis {name!r} is empty")
        names.append(name)
        values.append(v)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*values)]


# -- results ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PointOutcome(FrozenResult):
    """What happened at one point of a sweep.

    Attributes
    ----------
    index : int
        Position in the input.
    parameters : dict
        The keyword arguments ``fn`` was called with.
    status : {"ok", "error"}
    result : object or None
        ``fn``'s return value (None on error).
    error_type, error : str or None
        Exception class name and ``"Type: message"`` on error (e.g.
        ``NoSteadyStateError`` at theta >= theta_2, ``ConvergenceError``).
    seconds : float
        Wall time of the call on its worker.
    """

    index: int
    parameters: dict[str, Any]
    status: str
    result: Any = None
    error_type: str | None = None
    error: str | None = None
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@dataclass(frozen=True, repr=False, eq=False)
class SweepResult(Result):
    """All outcomes of a sweep, in input order, with how it was run.

    Attributes
    ----------
    function : str
        ``module:qualname`` of the function swept.
    outcomes : tuple of PointOutcome
    executor : str
        Class name of the executor used.
    workers : int or None
        Worker count when the sweep created the executor.
    elapsed : float
        Wall time of the whole sweep in seconds.
    version : str
        Toolkit version.
    """

    function: str
    outcomes: tuple[PointOutcome, ...]
    executor: str
    workers: int | None
    elapsed: float
    version: str = __version__

    def __len__(self) -> int:
        return len(self.outcomes)

    @property
    def results(self) -> list[Any]:
        """Return values in input order (None where the point failed)."""
        return [o.result for o in self.outcomes]

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the points that succeeded."""
        return np.array([o.ok for o in self.outcomes], dtype=bool)

    @property
    def failures(self) -> list[PointOutcome]:
        return [o for o in self.outcomes if not o.ok]

    @property
    def n_failed(self) -> int:
        return len(self.failures)

    # -- the common report: the worst over the points that succeeded --------------------------
    def _reports(self) -> list[Report]:
        out = []
        for o in self.outcomes:
            r = o.result
            try:
                out.append(report_of(r))
            except (AttributeError, KeyError, TypeError, ValueError):
                continue  # a result without a report (a user's function returning a number)
        return out

    def _derive_report(self) -> dict[str, Any]:
        return {"N": max((r.N for r in self._reports()), default=0),
                "converged": self.n_failed == 0 and all(r.converged for r in self._reports()),
                "message": f"{len(self.outcomes) - self.n_failed} of {len(self.outcomes)} points succeeded",
                "error_estimate": max((r.error_estimate for r in self._reports()), default=0.0)}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """(parameters, scalars, columns) for :mod:`ngf_spectral.io.export`: one row per point."""
        from ngf_spectral.io.export import flat_row, rows_to_columns, to_record

        rows = []
        for o in self.outcomes:
            row: dict[str, Any] = {"index": o.index, **o.parameters, "status": o.status,
                                   "error_type": o.error_type or "", "error": o.error or "",
                                   "seconds": o.seconds}
            r = o.result
            if isinstance(r, Mapping):
                row.update({k: v for k, v in flat_row(r).items() if k not in row and _scalar(v)})
            elif r is not None:
                try:
                    flat = flat_row(to_record(r, profiles=False))
                except ValueError:
                    flat = {"result": repr(r)}
                row.update({k: v for k, v in flat.items() if k not in row and _scalar(v)})
            elif o.ok:
                row["result"] = None
            rows.append(row)
        params = {"function": self.function, "executor": self.executor, "workers": self.workers,
                  "points": len(self.outcomes)}
        scalars = {"n_failed": self.n_failed, "elapsed_seconds": self.elapsed}
        return params, scalars, rows_to_columns(rows)


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, bool | int | float | str | np.number | np.bool_)


# -- executors --------------------------------------------------------------------
class SerialExecutor(cf.Executor):
    """Runs each call immediately in the calling process (a debugging executor)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        fut: cf.Future[Any] = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 -- delivered through the future
            fut.set_exception(exc)
        return fut


def default_workers() -> int:
    """``min(2, cpu count)``: the default size of the process pool."""
    return max(1, min(2, os.cpu_count() or 1))


def _blas_limit(threads: int | None) -> contextlib.AbstractContextManager[Any]:
    """Limit the BLAS (and OpenMP) thread pools of this process while the block runs."""
    if threads is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped,unused-ignore]
    except ImportError:  # a dependency; tolerate an environment without it (no limit, as before)
        return contextlib.nullcontext()
    return threadpool_limits(limits=threads)


def _run_point(fn: Callable[..., Any], point: Any, blas_threads: int | None = None
               ) -> tuple[str, Any, str | None, str | None, float]:
    """Worker side: call ``fn`` and catch *any* exception into a record (picklable)."""
    t0 = time.perf_counter()
    try:
        with _blas_limit(blas_threads):
            out = fn(**point) if isinstance(point, Mapping) else fn(point)
    except Exception as exc:  # noqa: BLE001 -- failures per point are data, not fatal
        return "error", None, type(exc).__name__, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0
    return "ok", out, None, None, time.perf_counter() - t0


def _in_process(executor: Any) -> bool:
    """Executors whose calls share this process's BLAS (limit it once, not per call from threads)."""
    return isinstance(executor, SerialExecutor | cf.ThreadPoolExecutor)


def shutdown_now(executor: Any) -> None:
    """Stop ``executor`` without waiting for the points in flight: cancel the pending ones and, for a
    process pool, terminate its workers (what Ctrl-C during a sweep wants)."""
    with contextlib.suppress(Exception):
        executor.shutdown(wait=False, cancel_futures=True)
    if isinstance(executor, cf.ProcessPoolExecutor):
        terminate = getattr(executor, "terminate_workers", None)  # Python >= 3.14
        if terminate is not None:
            with contextlib.suppress(Exception):
                terminate()
            return
        # before 3.14 the pool exposes its processes only as a private attribute of the stdlib
        for proc in list((getattr(executor, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                proc.terminate()


class _Progress:
    """Progress on a text stream: a tqdm bar on a terminal (if tqdm is installed), else a
    rate-limited line."""

    def __init__(self, total: int, stream: IO[str] | None, min_interval: float, label: str) -> None:
        self.total, self.stream, self.min_interval, self.label = total, stream, min_interval, label
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.bar: Any = None
        if stream is not None and _isatty(stream):
            try:
                from tqdm import tqdm  # type: ignore[import-untyped,import-not-found,unused-ignore]
            except ImportError:
                pass
            else:
                self.bar = tqdm(total=total, desc=label, unit="point", file=stream, leave=False,
                                mininterval=0.5)

    def update(self, done: int, failed: int, *, final: bool = False) -> None:
        if self.stream is None:
            return
        if self.bar is not None:
            self.bar.n = done
            self.bar.set_postfix(failed=failed, refresh=False)
            self.bar.refresh()
            if not final:
                return
            self.bar.close()
            self.bar = None
        now = time.perf_counter()
        if not final and now - self.last < self.min_interval:
            return
        self.last = now
        elapsed = now - self.t0
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else math.inf
        tail = f"done in {elapsed:.1f} s" if final else f"ETA {eta:.0f} s" if math.isfinite(eta) else ""
        self.stream.write(f"{self.label}: {done}/{self.total} points, {failed} failed, "
                          f"{rate:.3g} points/s, {tail}\n")
        self.stream.flush()


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _name(fn: Callable[..., Any]) -> str:
    inner = getattr(fn, "func", fn)  # functools.partial
    return f"{getattr(inner, '__module__', '?')}:{getattr(inner, '__qualname__', repr(inner))}"


def sweep(
    fn: Callable[..., Any],
    points: Sequence[Mapping[str, Any]] | Mapping[str, Any] | Iterable[Any],
    executor: cf.Executor | Any | None = None,
    *,
    max_workers: int | None = None,
    quiet: bool = False,
    min_interval: float = 2.0,
    stream: IO[str] | None = None,
    blas_threads: int | None = 1,
) -> SweepResult:
    """Run ``fn(**point)`` for every point on ``executor``; outcomes in input order.

    Parameters
    ----------
    fn : callable
        Called as ``fn(**point)`` (``fn(point)`` if a point is not a mapping).
        Module-level (picklable) for process pools and clusters.
    points : sequence of dicts, or a dict of axes
        The points; a dict of axes is expanded by :func:`grid`.
    executor : concurrent.futures.Executor, optional
        Anything with ``submit(fn, *args) -> future``.  Default: a process
        pool of ``max_workers`` (default ``min(2, cpu count)``) workers,
        created and shut down here.  A dask cluster: ``client.get_executor()``.
    max_workers : int, optional
        Size of the default pool (ignored when ``executor`` is given).
    quiet : bool
        No progress line.
    min_interval : float
        Seconds between progress lines (rate limit); a final line is always
        written unless ``quiet``.
    stream : text stream, optional
        Where the progress goes (default ``sys.stderr``).
    blas_threads : int or None
        BLAS threads per worker while a point runs (default 1; see "BLAS threads"
        in the module docstring); None leaves the BLAS as it is.

    Returns
    -------
    SweepResult
        One :class:`PointOutcome` per point, in input order; a point whose
        call raised -- or whose result could not be sent back (e.g. not
        picklable, or a worker died) -- has status ``"error"``.

    Raises
    ------
    ValueError
        ``fn`` not callable, no points, bad ``max_workers``/``min_interval``,
        ``executor`` without ``submit``, or an unpicklable ``fn`` for the
        default process pool, or ``blas_threads`` not None nor in [1, 1024].
    KeyboardInterrupt
        Re-raised after cancelling the pending points (and stopping the workers
        of the pool this call created).
    """
    if not callable(fn):
        raise ValueError(f"fn must be callable, got {fn!r}")
    pts = grid(**points) if isinstance(points, Mapping) else list(points)
    if not pts:
        raise ValueError("points is empty: nothing to sweep")
    min_interval = check.nonnegative("min_interval", min_interval)
    if blas_threads is not None:
        blas_threads = check.integer("blas_threads", blas_threads, 1, 1024)
    own = executor is None
    workers: int | None = None
    if own or isinstance(executor, cf.ProcessPoolExecutor):
        try:
            pickle.dumps(fn)
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f"fn = {fn!r} cannot be pickled for the process pool ({exc}); use a module-level "
                             "function (or functools.partial of one), or pass executor=ThreadPoolExecutor()") from None
    if own:
        workers = default_workers() if max_workers is None else check.integer("max_workers", max_workers, 1, 1024)
        executor = cf.ProcessPoolExecutor(max_workers=workers)
    elif not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must have a submit(fn, *args) method (concurrent.futures.Executor), "
                         f"got {executor!r}")
    label = "ngf-spectral sweep"
    progress = _Progress(len(pts), None if quiet else (stream or sys.stderr), min_interval, label)
    t0 = time.perf_counter()
    outcomes: list[PointOutcome | None] = [None] * len(pts)
    log.info("sweep of %s over %d points on %s", _name(fn), len(pts), type(executor).__name__)
    # in-process executors share one BLAS: limit it once here (per-call limits from several
    # threads would race); worker processes and cluster workers limit their own, per call
    local = _in_process(executor)
    interrupted = False
    futures: list[Any] = []
    try:
        with _blas_limit(blas_threads if local else None):
            _submit_and_collect(executor, fn, pts, futures, None if local else blas_threads, outcomes, progress)
    except KeyboardInterrupt:
        interrupted = True
        for f in futures:
            if isinstance(f, cf.Future):
                f.cancel()
        if own:
            shutdown_now(executor)
        raise
    finally:
        if own and not interrupted:
            assert executor is not None
            executor.shutdown(wait=True)
    elapsed = time.perf_counter() - t0
    final = [o for o in outcomes if o is not None]
    progress.update(len(final), sum(not o.ok for o in final), final=True)
    return SweepResult(_name(fn), tuple(final), type(executor).__name__, workers, elapsed)


def _submit_and_collect(executor: Any, fn: Callable[..., Any], pts: list[Any], futures: list[Any],
                        blas_threads: int | None, outcomes: list[PointOutcome | None], progress: _Progress) -> None:
    """Submit every point (recording a submit that raises), then record the outcomes as they complete."""
    for p in pts:
        try:
            futures.append(executor.submit(_run_point, fn, p, blas_threads))
        except Exception as exc:  # noqa: BLE001 -- e.g. a broken pool: record, keep going
            futures.append(exc)
    done = failed = 0

    def record(i: int, fut: Any) -> None:
        nonlocal done, failed
        outcomes[i] = _outcome(i, pts[i], fut)
        done += 1
        failed += not outcomes[i].ok  # type: ignore[union-attr]
        progress.update(done, failed)

    cf_futures = {f: i for i, f in enumerate(futures) if isinstance(f, cf.Future)}
    for i, f in enumerate(futures):
        if not isinstance(f, cf.Future):
            record(i, f)  # a submit that raised, or a non-standard future: resolve in order
    for f in cf.as_completed(cf_futures):
        record(cf_futures[f], f)


def _outcome(i: int, point: Any, fut: Any) -> PointOutcome:
    params = dict(point) if isinstance(point, Mapping) else {"point": point}
    if isinstance(fut, BaseException):
        return PointOutcome(i, params, "error", None, type(fut).__name__, f"{type(fut).__name__}: {fut}")
    try:
        status, result, etype, err, secs = fut.result()
    except Exception as exc:  # noqa: BLE001 -- transport failure (pickling, dead worker, cancelled)
        return PointOutcome(i, params, "error", None, type(exc).__name__,
                            f"{type(exc).__name__}: {exc} (the call or its result could not be transported)")
    return PointOutcome(i, params, status, result, etype, err, float(secs))


# -- ready-made point functions (module level: picklable) ----------------------------
def _material(mu_s: float | None, mu2: float | None, b: float | None, A: float | None,
              phi: float | None) -> Material:
    changes = {k: v for k, v in (("mu_s", mu_s), ("mu2", mu2), ("b", b), ("A", A), ("phi", phi)) if v is not None}
    return GLASS_BEADS.replace(**changes)


def _point_rheology(rheology: str | Rheology, material_changes: dict[str, float | None],
                    beta: float | None = None, B: float | None = None,
                    parameters: Mapping[str, float] | None = None) -> Rheology:
    """A sweep point's rheology: a name (``"jop"``, or a user's ``"package.module:Class"`` with
    its own ``parameters``) with material overrides, or a (picklable) Rheology object.

    An object carries its material and parameters: overrides given with it would be
    ignored, so they are an error (use ``rheology.with_parameters(...)`` per point).
    """
    if isinstance(rheology, Rheology):
        given = sorted(k for k, v in {**material_changes, **(parameters or {})}.items() if v is not None)
        if given:
            raise ValueError(f"{', '.join(given)} given with the rheology object {rheology!r}: it carries its "
                             "material; pass rheology.with_parameters(...) instead")
        return resolve_rheology(rheology, None, beta=beta, B=B)
    return make_rheology(rheology, _material(**material_changes), beta=beta, B=B,  # type: ignore[arg-type]
                         parameters=parameters or None)


def incline_point(
    theta_deg: float,
    H_over_d: float,
    *,
    rheology: str | Rheology = "jop",
    mu_s: float | None = None,
    mu2: float | None = None,
    b: float | None = None,
    A: float | None = None,
    phi: float | None = None,
    z_top: float = 0.5,
    surface: str = "neumann",
    base: str = "dirichlet",
    tol: float = 1e-10,
    beta: float | None = None,
    B: float | None = None,
    profiles: bool = False,
    **rheology_parameters: float,
) -> dict[str, Any]:
    """One steady incline state as a plain record (for sweeps).

    ``rheology`` is a name (material parameters default to glass beads, ``GLASS_BEADS``) --
    ``"jop"``, ``"linear"``, ``"consistent"``, or a user's ``"package.module:ClassName"``, whose
    own parameters are the remaining keywords (``c=0.9, n=0.5``, by
    :meth:`Rheology.parameters`' names) -- or any picklable :class:`Rheology` object (which
    carries its material and parameters); the record
    is :func:`ngf_spectral.io.export.to_record` of the :class:`InclineFlow` with
    every input in ``parameters`` -- small, picklable and reproducible.
    ``profiles=True`` keeps z, g, shear rate and velocity.
    """
    from ngf_spectral.analysis.incline import solve_incline
    from ngf_spectral.io.export import to_record

    rh = _point_rheology(rheology, dict(mu_s=mu_s, mu2=mu2, b=b, A=A, phi=phi), beta, B, rheology_parameters)
    flow = solve_incline(rh, theta_deg, H_over_d, z_top=z_top, surface=surface, base=base, tol=tol)
    return to_record(flow, profiles=profiles, parameters={**_describe(rh), "tol": tol})


def hstop_point(
    theta_deg: float,
    *,
    rheology: str | Rheology = "jop",
    mu_s: float | None = None,
    mu2: float | None = None,
    b: float | None = None,
    A: float | None = None,
    phi: float | None = None,
    surface: str = "neumann",
    base: str = "dirichlet",
) -> dict[str, Any]:
    """``H_stop/d`` at one angle (Eq. 11, or the eigenproblem for other BCs) as a record."""
    from ngf_spectral.analysis.incline import incline_hstop, incline_problem
    from ngf_spectral.io.export import jsonable

    rh = _point_rheology(rheology, dict(mu_s=mu_s, mu2=mu2, b=b, A=A, phi=phi))
    theta = check.angle_deg("theta_deg", theta_deg)
    closed = float(rh.hstop(theta))
    if math.isinf(closed) or closed == 0.0:
        hs = closed  # at/below theta_1 or at/above theta_2: the limiting answers
    else:
        hs = incline_hstop(incline_problem(rh, theta, 1.0, z_top=0.0, surface=surface, base=base))
    return jsonable({"kind": "hstop", "version": __version__,
                     "parameters": {"theta_deg": theta, **_describe(rh), "surface": surface, "base": base},
                     "hstop_over_d": hs})


def _describe(rh: Any) -> dict[str, Any]:
    from ngf_spectral.io.export import describe_material

    return describe_material(rh)
