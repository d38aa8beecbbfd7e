"""Baseline solvers for the steady-solver benchmarks (not part of the package).

Two families of baselines for the steady fluidity problem ::

    g_zz + a g - b g^2 / sqrt(z + z_top) = 0,   g_z(0) = 0,  g(H) = 0

(the steady form of Eqs. 7/17 with the stresses 9; Eq. 18 is a = pi^2 R^2/4,
b = a * 2/(5 beta), H = 1, z_top = 0):

* :func:`bvp_continuation` -- ``scipy.integrate.solve_bvp`` (4th-order
  Lobatto IIIA collocation, adaptive mesh), given its best chance: the smooth
  form in ``s = sqrt(z + z_top)`` (``g_s = 2 s w``, ``w_s = -2 (a s g - b
  g^2)``; or the plain z form for comparison), analytic Jacobians, the
  unknown normalised by the weakly nonlinear amplitude ``c(p)`` (so that
  solve_bvp's tolerance, which is absolute for small values, is relative;
  and the predictor between parameter values is exactly "scale by the ratio
  of the predicted amplitudes"), a start at the bifurcation from the
  eigenfunction, its mesh thinned between steps, and every answer checked to
  be on the flowing branch (not g = 0, no sign change; docs/design.md, section 3),
  with step halving when it is not.
* :func:`fd_explicit` / :func:`fd_implicit` -- the paper's route: method of
  lines with second-order centred differences on a uniform grid
  ``z_j = j dz``, time-stepped from the Bagnold profile (Eq. 12) to steady
  state; explicit Euler at the stability limit, or backward Euler with
  Newton per step and a ramped time step.

Plus the timing, table and JSON helpers shared by the benchmark scripts
(:func:`timed`, :func:`print_table`, :func:`save_json`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp
from scipy.linalg import solve_banded

__all__ = ["Timing", "timed", "fmt", "print_table", "save_json", "machine_info", "onset_amplitude", "BvpPoint", "BvpCurve", "bvp_continuation",
           "fd_problem_arrays", "bagnold_initial", "FDResult", "fd_explicit", "fd_implicit",
           "fd_newton", "fd_observables", "residual_floor",
           "fd_explicit_step_cost"]

# ---------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Timing:
    """Minimum CPU time and minimum wall time per call (seconds), and how measured.

    CPU time (``time.process_time``) is the primary measure: with BLAS pinned to
    one thread it is the cost on one core, and it does not count the time the
    process waits while other jobs share the machine; wall time is kept alongside.
    """

    cpu: float
    wall: float
    runs: int
    warm: bool


def timed(fn: Callable[[], object], budget_s: float = 2.0, max_runs: int = 4) -> tuple[Timing, object]:
    """``(Timing, result)``: minima over up to ``max_runs`` calls of ``fn``.  The
    first call warms the caches and is dropped when more calls fit in
    ``budget_s``; an expensive ``fn`` (first call > budget_s / 2) is timed once, cold."""
    c0, t0 = time.process_time(), time.perf_counter()
    result = fn()
    first_cpu, first_wall = time.process_time() - c0, time.perf_counter() - t0
    if first_wall > 0.5 * budget_s:
        return Timing(first_cpu, first_wall, 1, False), result
    best_c, best_w, runs, spent = math.inf, math.inf, 0, first_wall
    while runs < max_runs - 1 and (runs == 0 or spent + best_w <= budget_s):
        c0, t0 = time.process_time(), time.perf_counter()
        result = fn()
        dc, dw = time.process_time() - c0, time.perf_counter() - t0
        spent += dw
        best_c, best_w = min(best_c, dc), min(best_w, dw)
        runs += 1
    return Timing(best_c, best_w, runs, True), result


def fmt(x: object, spec: str = ".3g") -> str:
    """Table cell: numbers formatted by ``spec``, None as '-', strings as they are."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        if not math.isfinite(float(x)):
            return str(float(x))
        try:
            return format(float(x), spec)
        except ValueError:
            return format(float(x), ".3g")
    return str(x)


def print_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[object]],
                specs: Sequence[str] | None = None) -> None:
    """Print an aligned plain-text table (numbers right-aligned)."""
    specs = list(specs) if specs is not None else [".3g"] * len(headers)
    cells = [[fmt(v, specs[j] if j < len(specs) else ".3g") for j, v in enumerate(r)] for r in rows]
    width = [max([len(h)] + [len(c[j]) for c in cells]) for j, h in enumerate(headers)]
    print()
    print(title)
    print("  ".join(h.rjust(w) if j else h.ljust(w) for j, (h, w) in enumerate(zip(headers, width, strict=True))))
    print("  ".join("-" * w for w in width))
    for c in cells:
        print("  ".join(v.rjust(w) if j else v.ljust(w) for j, (v, w) in enumerate(zip(c, width, strict=True))))


def save_json(name: str, payload: dict) -> str:
    """Write ``payload`` to ``benchmarks/results/<name>.json``; returns the path."""
    import json
    import os

    folder = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{name}.json")

    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, list | tuple):
            return [clean(v) for v in o]
        if isinstance(o, bool | np.bool_):
            return bool(o)
        if isinstance(o, np.integer):
            return int(o)
        if isinstance(o, float | np.floating):
            f = float(o)
            return f if math.isfinite(f) else str(f)
        if isinstance(o, np.ndarray):
            return clean(o.tolist())
        return o

    with open(path, "w") as fh:
        json.dump(clean(payload), fh, indent=1)
        fh.write("\n")
    return path


def machine_info() -> dict[str, object]:
    """Versions and thread settings, for the JSON records."""
    import os
    import platform

    import scipy

    import ngf_spectral

    return {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "ngf_spectral": getattr(ngf_spectral, "__version__", "?"), "machine": platform.machine(),
            "cpu_count": os.cpu_count(), "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
            "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}


# ---------------------------------------------------------------------------
# the weakly nonlinear start (same formula as ngf_spectral.solvers.continuation.onset_state)
# ---------------------------------------------------------------------------
_GL64_X, _GL64_W = np.polynomial.legendre.leggauss(64)
_GL4_X, _GL4_W = np.polynomial.legendre.leggauss(4)


def onset_amplitude(a: float, b: float, H: float, z_top: float) -> float:
    """Amplitude ``c`` of ``g ~ c cos(pi z / 2H)`` from projecting the steady
    equation onto the critical mode (paper BCs):
    ``c = lambda_1 int phi^2 / (b int phi^3 / sqrt(z + z_top))``,
    ``lambda_1 = a - (pi/2H)^2``.  The integral with the weight is done in
    ``s = sqrt(z + z_top)`` (smooth, also at z_top = 0) by 64-point Gauss."""
    s0, s1 = math.sqrt(z_top), math.sqrt(H + z_top)
    s = 0.5 * (s1 + s0) + 0.5 * (s1 - s0) * _GL64_X
    phi = np.cos(0.5 * math.pi * (s * s - z_top) / H)
    i3 = 0.5 * (s1 - s0) * float(_GL64_W @ (2.0 * phi**3))  # dz/sqrt(z+zt) = 2 ds
    lam1 = a - (0.5 * math.pi / H) ** 2
    return lam1 * 0.5 * H / (b * i3)


# ---------------------------------------------------------------------------
# scipy.integrate.solve_bvp with continuation
# ---------------------------------------------------------------------------
Family = Callable[[float], tuple[float, float, float, float]]  # p -> (a, b, H, z_top)


@dataclass(frozen=True)
class BvpPoint:
    """One solve_bvp solution, reduced to what the benchmarks compare."""

    parameter: float
    moment: float  # int_0^H z g dz
    g_surface: float
    nodes: int
    min_g_rel: float  # min over the interior of g / max g (> 0 on the flowing branch)


@dataclass
class BvpCurve:
    """solve_bvp along a sweep: the target points, plus what it cost."""

    points: list[BvpPoint]
    solves: int = 0          # solve_bvp calls (targets + inserted points + retries)
    rejected: int = 0        # failed or non-physical solves (halved steps)
    failure: str | None = None
    max_nodes_used: int = 0
    warnings_seen: list[str] = field(default_factory=list)


def _s_form(a: float, bc: float):
    def fun(s, y):
        return np.vstack([2.0 * s * y[1], -2.0 * (a * s * y[0] - bc * y[0] ** 2)])

    def jac(s, y):
        J = np.zeros((2, 2, s.size))
        J[0, 1] = 2.0 * s
        J[1, 0] = -2.0 * (a * s - 2.0 * bc * y[0])
        return J

    return fun, jac


def _z_form(a: float, bc: float, z_top: float):
    def fun(z, y):
        return np.vstack([y[1], -(a * y[0] - bc * y[0] ** 2 / np.sqrt(z + z_top))])

    def jac(z, y):
        J = np.zeros((2, 2, z.size))
        J[0, 1] = 1.0
        J[1, 0] = -(a - 2.0 * bc * y[0] / np.sqrt(z + z_top))
        return J

    return fun, jac


def _bc(ya, yb):
    return np.array([ya[1], yb[0]])


def _bc_jac(ya, yb):
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])


def _moment(sol, lo: float, hi: float, z_top: float, form: str, c: float) -> float:
    """``int_0^H z g dz`` from solve_bvp's C1 cubic interpolant, Gauss-4 per
    mesh interval (exact for the cubic times the weight, so O(h^4) like the
    collocation itself)."""
    x = sol.x
    h = np.diff(x)
    pts = 0.5 * (x[1:] + x[:-1])[:, None] + 0.5 * h[:, None] * _GL4_X[None, :]
    gv = c * sol.sol(pts.ravel())[0].reshape(pts.shape)
    if form == "s":
        weight = (pts * pts - z_top) * 2.0 * pts  # z dz = (s^2 - zt) 2 s ds
    else:
        weight = pts
    return float(np.sum(0.5 * h[:, None] * _GL4_W[None, :] * weight * gv))


def bvp_continuation(
    family: Family,
    p_onset: float,
    targets: Sequence[float],
    *,
    tol: float,
    form: str = "s",
    thin: bool = True,
    n_start: int = 11,
    n_min: int = 16,
    max_nodes: int = 50000,
    eps_onset: float = 1e-3,
    max_halvings: int = 20,
    time_limit_s: float = math.inf,
    normalise: bool = True,
) -> BvpCurve:
    """Follow the flowing branch with ``scipy.integrate.solve_bvp``.

    Parameters
    ----------
    family : callable p -> (a, b, H, z_top)
    p_onset : float
        The bifurcation point (R = 1, or H = H_stop = pi/(2 sqrt a)).
    targets : increasing parameter values > p_onset
    tol : float
        solve_bvp's ``tol`` (relative collocation residual; ``bc_tol`` too).
    form : {"s", "z"}
        ``"s"``: unknowns in ``s = sqrt(z + z_top)``; ``"z"``: the plain form
        ``g_zz = -(a g - b g^2/sqrt(z + z_top))``, singular at z = 0 when
        ``z_top = 0``.
    thin : bool
        Keep every other mesh node (at least ``n_min``) before the next step:
        solve_bvp only ever adds nodes, and a mesh refined for a tight
        tolerance at one R slows every later solve.

    Notes
    -----
    The unknown is ``G = g / c(p)`` with ``c`` from :func:`onset_amplitude`,
    so the guess carried from ``p_old`` to ``p_new`` is the old g scaled by
    ``c(p_new)/c(p_old)`` -- the amplitude predictor.  The first solve is at
    ``p_onset (1 + eps_onset)`` from the eigenfunction ``cos(pi z/2H)``.
    A solve that fails, or lands on ``g = 0`` or a sign-changing state, is
    retried from a geometric midpoint (up to ``max_halvings`` times per target).
    The run is abandoned (``failure`` set) after ``time_limit_s`` of CPU time.
    ``normalise=False`` solves for g itself (solve_bvp's tolerance is then
    absolute where g < 1) and carries the previous g unscaled: plain
    natural-parameter continuation, for comparison.
    """
    out = BvpCurve(points=[])
    eps_onset = min(eps_onset, 0.5 * (min(targets) / p_onset - 1.0))
    a0, b0, H0, zt0 = family(p_onset * (1 + eps_onset))
    lo0, hi0 = (math.sqrt(zt0), math.sqrt(H0 + zt0)) if form == "s" else (0.0, H0)
    x = np.linspace(lo0, hi0, n_start)
    z = x * x - zt0 if form == "s" else x
    arg = 0.5 * math.pi * z / H0
    y = np.vstack([np.cos(arg), -(0.5 * math.pi / H0) * np.sin(arg)])
    if not normalise:
        y *= onset_amplitude(a0, b0, H0, zt0)
    state = (p_onset * (1 + eps_onset), x, y, H0)
    first = True

    def attempt(p: float, x_old: np.ndarray, y_old: np.ndarray, H_old: float):
        a, b, H, zt = family(p)
        c = onset_amplitude(a, b, H, zt) if normalise else 1.0
        lo, hi = (math.sqrt(zt), math.sqrt(H + zt)) if form == "s" else (0.0, H)
        lo_o, hi_o = x_old[0], x_old[-1]
        xs = lo + (x_old - lo_o) * (hi - lo) / (hi_o - lo_o)
        ys = y_old.copy()
        ys[1] *= H_old / H  # w = dG/dz scales like 1/H
        fun, jac = _s_form(a, b * c) if form == "s" else _z_form(a, b * c, zt)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sol = solve_bvp(fun, _bc, xs, ys, fun_jac=jac, bc_jac=_bc_jac, tol=tol,
                            max_nodes=max_nodes)
        for w in caught:
            msg = f"{w.category.__name__}: {w.message}"
            if msg not in out.warnings_seen:
                out.warnings_seen.append(msg)
        out.solves += 1
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            return None, f"status {sol.status}: {sol.message}"
        G = sol.y[0]
        gmax = float(np.max(np.abs(G)))
        gmin = float(np.min(G[:-1])) / max(gmax, 1e-300)
        if gmax < 1e-6:
            return None, "converged to the trivial state g = 0"
        if gmin < -max(tol, 1e-12) or G[0] <= 0:
            return None, f"sign-changing solution (min g/max g = {gmin:.3g})"
        out.max_nodes_used = max(out.max_nodes_used, sol.x.size)
        pt = BvpPoint(p, _moment(sol, lo, hi, zt, form, c), c * float(G[0]), sol.x.size, gmin)
        return (pt, sol, H), None

    queue = sorted((float(t) for t in targets), reverse=True) + [state[0]]  # pop from the end
    halvings = 0
    t_start = time.process_time()
    while queue:
        p = queue[-1]
        if time.process_time() - t_start > time_limit_s:
            out.failure = f"gave up after {time_limit_s:g} s CPU (at p = {p:.6g}, {len(out.points)} targets done)"
            return out
        _, x_old, y_old, H_old = state
        res, why = attempt(p, x_old, y_old, H_old)
        if res is None:
            out.rejected += 1
            halvings += 1
            if first or halvings > max_halvings:
                out.failure = f"at p = {p:.6g}: {why}"
                return out
            queue.append(math.sqrt(state[0] * p))
            continue
        pt, sol, H_new = res
        queue.pop()
        if not first and any(abs(p - t) <= 1e-14 * abs(t) for t in targets):
            out.points.append(pt)
            halvings = 0
        first = False
        xs, ys = sol.x, sol.y
        if thin and xs.size > n_min:
            keep = np.r_[np.arange(0, xs.size - 1, 2), xs.size - 1]
            xs, ys = xs[keep], ys[:, keep]
        state = (p, xs, ys, H_new)
    return out


# ---------------------------------------------------------------------------
# the paper's route: finite differences in z, time stepping to steady state
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class FDResult:
    """Steady state reached by a finite-difference time-stepping run."""

    method: str
    M: int                  # intervals; dz = H / M
    dz: float
    g: np.ndarray           # g_0 .. g_{M-1} (g_M = 0)
    steps: int              # time steps
    newton_iterations: int  # 0 for explicit
    t_final: float          # simulated time (units of t0 when kappa = A^2)
    residual: float         # final max |g_t| / (kappa a max g)
    converged: bool


def fd_problem_arrays(a: float, b: float, H: float, z_top: float, M: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Grid ``z_j = j dz`` (j < M) and the coefficient ``b/sqrt(z_j + z_top)``."""
    if z_top <= 0:
        raise ValueError("the finite-difference route needs z_top > 0 (b/sqrt(z) is infinite at z = 0)")
    dz = H / M
    z = dz * np.arange(M)
    return z, b / np.sqrt(z + z_top), dz


def bagnold_initial(a: float, b: float, H: float, z_top: float, z: np.ndarray) -> np.ndarray:
    """The Bagnold (local) solution ``g = (a/b) sqrt(z + z_top)`` (Eq. 12), tapered
    to the BCs: ``z`` replaced by ``z^2/(z + 1)`` (zero slope at the surface) and a
    factor ``tanh((H - z)/H_stop)`` (zero at the base, H_stop = pi/(2 sqrt a))."""
    hs = 0.5 * math.pi / math.sqrt(a)
    zeta = z * z / (z + 1.0)
    return (a / b) * np.sqrt(zeta + z_top) * np.tanh((H - z) / hs)


def _fd_rhs(g: np.ndarray, a: float, q: np.ndarray, inv_dz2: float, out: np.ndarray) -> np.ndarray:
    """``g_zz + a g - q g^2`` with the ghost point g_{-1} = g_1 and g_M = 0."""
    out[1:-1] = g[:-2] - 2.0 * g[1:-1] + g[2:]
    out[0] = 2.0 * (g[1] - g[0])
    out[-1] = g[-2] - 2.0 * g[-1]
    out *= inv_dz2
    out += (a - q * g) * g
    return out


def residual_floor(a: float, dz: float) -> float:
    """Round-off floor of the relative residual ``max |g_t| / (kappa a max g)``:
    the second difference of g carries ~4 eps |g| / dz^2 of round-off."""
    return 16.0 * np.finfo(float).eps / (a * dz * dz)


def fd_explicit(a: float, b: float, H: float, z_top: float, kappa: float, M: int, *,
                tol_ss: float = 1e-11, cfl: float = 0.4, max_steps: int = 50_000_000,
                time_limit_s: float = math.inf) -> FDResult:
    """Explicit Euler at ``dt = cfl dz^2 / kappa`` (stability limit 0.5) until
    ``max |g_t| < tol kappa a max g``, ``tol = max(tol_ss, residual_floor)``; the
    residual is checked every 200 steps.  Stops early (``converged=False``) after
    ``time_limit_s`` of wall time."""
    z, q, dz = fd_problem_arrays(a, b, H, z_top, M)
    tol_ss = max(tol_ss, residual_floor(a, dz))
    g = bagnold_initial(a, b, H, z_top, z)
    inv_dz2 = 1.0 / (dz * dz)
    dt = cfl * dz * dz / kappa
    f = np.empty_like(g)
    steps = 0
    res = math.inf
    t0 = time.perf_counter()
    kdt = kappa * dt
    while steps < max_steps:
        for _ in range(200):
            _fd_rhs(g, a, q, inv_dz2, f)
            f *= kdt
            g += f
        steps += 200
        res = float(np.max(np.abs(f))) / (kdt * a * float(np.max(np.abs(g))))
        if res < tol_ss or time.perf_counter() - t0 > time_limit_s:
            break
    return FDResult("explicit", M, dz, g, steps, 0, steps * dt, res, res < tol_ss)


def fd_explicit_step_cost(a: float, b: float, H: float, z_top: float, kappa: float, M: int,
                          steps: int = 200, repeat: int = 3) -> float:
    """CPU seconds per explicit Euler step on a grid of M intervals (the same
    vectorised update as :func:`fd_explicit`), measured over ``steps`` steps."""
    z, q, dz = fd_problem_arrays(a, b, H, z_top, M)
    g = bagnold_initial(a, b, H, z_top, z)
    inv_dz2 = 1.0 / (dz * dz)
    kdt = 0.4 * dz * dz
    f = np.empty_like(g)
    best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        for _ in range(steps):
            _fd_rhs(g, a, q, inv_dz2, f)
            f *= kdt
            g += f
        best = min(best, (time.process_time() - c0) / steps)
    return best


def _jac_banded(g: np.ndarray, a: float, q: np.ndarray, inv_dz2: float, dt_k: float) -> np.ndarray:
    """Banded ``I - dt kappa J`` (J the FD Jacobian), in solve_banded's (1, 1) layout;
    ``dt_k = inf`` gives ``-J`` (plain Newton)."""
    M = g.size
    ab = np.empty((3, M))
    diag = -2.0 * inv_dz2 + a - 2.0 * q * g
    up = np.full(M, inv_dz2)
    lo = np.full(M, inv_dz2)
    up[1] = 2.0 * inv_dz2  # ghost point: row 0 is 2 (g_1 - g_0)/dz^2
    if math.isinf(dt_k):
        ab[0], ab[1], ab[2] = -up, -diag, -lo
    else:
        ab[0], ab[1], ab[2] = -dt_k * up, 1.0 - dt_k * diag, -dt_k * lo
    ab[0, 0] = 0.0
    ab[2, -1] = 0.0
    return ab


def fd_implicit(a: float, b: float, H: float, z_top: float, kappa: float, M: int, *,
                tol_ss: float = 1e-11, dt0: float = 1.0, growth: float = 4.0,
                dt_max: float = 1e12, newton_tol: float = 1e-13, max_steps: int = 400) -> FDResult:
    """Backward Euler with Newton per step (tridiagonal Jacobian, ``solve_banded``)
    and a time step ramped by ``growth`` per accepted step (halved when Newton
    fails), from the Bagnold profile.  Stops when ``max |g_t| < tol_ss kappa a max g``
    or, once ``dt = dt_max`` (a step is then a converged Newton solve of the
    steady FD equations), when the change over a step stops decreasing below
    1e-8 relative (round-off reached: on fine grids the residual's round-off
    floor ~ eps/(a dz^2) exceeds ``tol_ss``).  Newton within a step stops when
    the relative correction is below ``newton_tol`` or stalls below 1e-6."""
    z, q, dz = fd_problem_arrays(a, b, H, z_top, M)
    g = bagnold_initial(a, b, H, z_top, z)
    inv_dz2 = 1.0 / (dz * dz)
    f = np.empty_like(g)
    dt, t, steps, newton_its = dt0, 0.0, 0, 0
    res, last_change = math.inf, math.inf
    while steps < max_steps:
        dtk = kappa * dt
        gn = g.copy()
        ok = False
        last = math.inf
        for _ in range(12):
            _fd_rhs(gn, a, q, inv_dz2, f)
            r = gn - g - dtk * f
            delta = solve_banded((1, 1), _jac_banded(gn, a, q, inv_dz2, dtk), -r,
                                 overwrite_ab=True, overwrite_b=True, check_finite=False)
            gn += delta
            newton_its += 1
            if not np.all(np.isfinite(gn)):
                break
            rel = float(np.max(np.abs(delta))) / float(np.max(np.abs(gn)))
            if rel <= newton_tol or (rel < 1e-6 and rel > 0.5 * last):
                ok = True
                break
            last = rel
        if not ok:
            dt *= 0.25
            continue
        change = float(np.max(np.abs(gn - g))) / float(np.max(np.abs(gn)))
        g = gn
        t += dt
        steps += 1
        _fd_rhs(g, a, q, inv_dz2, f)
        res = float(np.max(np.abs(f))) / (a * float(np.max(np.abs(g))))
        if res < tol_ss:
            break
        if dt >= dt_max and (change == 0.0 or (change < 1e-8 and change > 0.5 * last_change)):
            return FDResult("implicit", M, dz, g, steps, newton_its, t, res, True)
        last_change = change if dt >= dt_max else math.inf
        dt = min(dt * growth, dt_max)
    return FDResult("implicit", M, dz, g, steps, newton_its, t, res, res < tol_ss)


def fd_newton(a: float, b: float, H: float, z_top: float, M: int, g0: np.ndarray | None = None,
              tol: float = 1e-14, max_iter: int = 30) -> np.ndarray:
    """The discrete steady state itself (Newton on the FD equations), to tell the
    time-stepping error from the discretisation error."""
    z, q, dz = fd_problem_arrays(a, b, H, z_top, M)
    g = bagnold_initial(a, b, H, z_top, z) if g0 is None else g0.copy()
    inv_dz2 = 1.0 / (dz * dz)
    f = np.empty_like(g)
    for _ in range(max_iter):
        _fd_rhs(g, a, q, inv_dz2, f)
        delta = solve_banded((1, 1), _jac_banded(g, a, q, inv_dz2, math.inf), f,
                             overwrite_ab=True, check_finite=False)
        g = g + delta
        if float(np.max(np.abs(delta))) <= tol * float(np.max(np.abs(g))):
            break
    return g


def fd_observables(g: np.ndarray, dz: float, H: float, mu: float) -> tuple[float, float]:
    """``(Fr, g(0))`` of an FD profile: ``Fr = mu int_0^H z g dz / H^(3/2)`` (Eq. 20)
    by the trapezoidal rule (second order, like the scheme; g_M = 0)."""
    z = dz * np.arange(g.size)
    w = np.full(g.size, dz)
    w[0] = 0.5 * dz
    moment = float(w @ (z * g))
    return mu * moment / H**1.5, float(g[0])


# ---------------------------------------------------------------------------
# issue 11: single-point solve_bvp from the Bagnold profile, LU floor, thread modes
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BvpSingle:
    """One solve_bvp solve from the Bagnold profile."""

    ok: bool
    moment: float  # int_0^H z g dz
    g_surface: float
    nodes: int
    message: str


def bvp_single(a: float, b: float, H: float, z_top: float, *, tol: float, nodes: int = 60,
               max_nodes: int = 100000) -> BvpSingle:
    """``solve_bvp`` on one layer from the Bagnold profile (:func:`bagnold_initial`).

    Its best chance, as in :func:`bvp_continuation`: the smooth ``s = sqrt(z + z_top)``
    form with analytic Jacobians, and the unknown normalised by the Bagnold scale
    ``U = (a/b) sqrt(H + z_top)`` so that its tolerance is relative.  The initial
    mesh is uniform in ``s`` with ``nodes`` points, clustered towards the base
    by the map ``s = s0 + (s1 - s0) sin(pi t / 2)`` (the base layer is the
    sharpest feature)."""
    s0, s1 = math.sqrt(z_top), math.sqrt(H + z_top)
    t = np.linspace(0.0, 1.0, nodes)
    s = s0 + (s1 - s0) * np.sin(0.5 * math.pi * t)
    z = np.clip(s * s - z_top, 0.0, H)
    U = (a / b) * s1
    g = bagnold_initial(a, b, H, z_top, z) / U
    w = np.gradient(g, z)
    w[0] = 0.0
    fun, jac = _s_form(a, b * U)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve_bvp(fun, _bc, s, np.vstack([g, w]), fun_jac=jac, bc_jac=_bc_jac, tol=tol,
                        max_nodes=max_nodes)
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        return BvpSingle(False, math.nan, math.nan, sol.x.size, f"status {sol.status}: {sol.message}")
    G = sol.y[0]
    gmax = float(np.max(np.abs(G)))
    if gmax < 1e-6 or float(np.min(G[:-1])) < -max(tol, 1e-12) * gmax:
        return BvpSingle(False, math.nan, math.nan, sol.x.size, "left the flowing branch")
    return BvpSingle(True, _moment(sol, s0, s1, z_top, "s", U), U * float(G[0]), sol.x.size, "ok")


class LUCounter:
    """Counts the steady solvers' LU factorisations and solves while active.

    Patches ``CollocatedEquation.factor_jacobian`` (the one factorisation of the
    steady solvers' Newton and chord steps, block by block or dense:
    ``ngf_spectral.solvers.block_lu``; ``follow_branch``'s bordered corrector is not
    used by the timed calls) and counts the solves made with the factors it returns.
    :meth:`floor_s` replays the counted calls with the kernels alone."""

    def __init__(self) -> None:
        self.factor: dict[int, int] = {}
        self.solve: dict[tuple[int, int], int] = {}
        #: per structure (piece node counts): the structure, factorisations, solves by columns, blocks used
        self.calls: dict[tuple[int, ...], dict] = {}

    def __enter__(self) -> LUCounter:
        from ngf_spectral.solvers.block_lu import use_blocks
        from ngf_spectral.solvers.collocated import CollocatedEquation

        self._cls, self._f = CollocatedEquation, CollocatedEquation.factor_jacobian
        f0, counter = self._f, self

        def factor_jacobian(eq, u):
            st = eq.structure
            key = tuple(int(w) // 2 for w in st.width)
            rec = counter.calls.setdefault(key, dict(structure=st, factors=0, solves={}, blocks=use_blocks(st)))
            rec["factors"] += 1
            counter.factor[st.size] = counter.factor.get(st.size, 0) + 1
            lu = f0(eq, u)
            if lu is None:
                return None

            def solve(rhs, lu=lu):
                cols = 1 if rhs.ndim == 1 else rhs.shape[1]  # batched sweeps solve matrices
                rec["solves"][cols] = rec["solves"].get(cols, 0) + 1
                k = (rhs.shape[0], cols)
                counter.solve[k] = counter.solve.get(k, 0) + 1
                return lu(rhs)

            return solve

        CollocatedEquation.factor_jacobian = factor_jacobian
        return self

    def __exit__(self, *exc: object) -> None:
        self._cls.factor_jacobian = self._f

    def floor_s(self, kernels: str = "used") -> float:
        """Seconds the counted factorisations and solves take with the kernels alone (same
        sizes and structures, a random matrix of the structure with a dominant diagonal;
        minimum over repeats): ``kernels`` "used" (those the solver chose), "dense" (getrf/getrs
        at every call) or "blocks" (block LU at every call)."""
        from ngf_spectral.solvers.bvp import blas_capped

        return blas_capped(self._floor)(kernels)  # under the solvers' own BLAS policy

    def _floor(self, kernels: str) -> float:
        from ngf_spectral.solvers.block_lu import factor_blocks, factor_dense

        rng = np.random.default_rng(0)
        total = 0.0
        for rec in self.calls.values():
            st = rec["structure"]
            n = st.size
            A = np.where(st.pattern, rng.standard_normal((n, n)), 0.0) + n * np.eye(n)
            blocks = kernels == "blocks" or (kernels == "used" and rec["blocks"])
            B = st.blocks_of(A)
            src = B if blocks else A
            reps = max(3, int(2e7 / n**3))

            def fac(src=src, reps=reps, blocks=blocks, st=st):
                for _ in range(reps):
                    factor_blocks(st, src.copy()) if blocks else factor_dense(src.copy())

            tc, _ = timed(lambda src=src, reps=reps: [src.copy() for _ in range(reps)], budget_s=0.2)
            tf, _ = timed(fac, budget_s=0.3)
            total += rec["factors"] * max(tf.wall - tc.wall, 0.0) / reps  # the copy is not the kernel
            lu = factor_blocks(st, B.copy()) if blocks else factor_dense(A.copy())
            for cols, count in rec["solves"].items():
                rhs = rng.standard_normal(n) if cols == 1 else rng.standard_normal((n, cols))
                sreps = max(3, int(2e5 / n**2))

                def sol(lu=lu, rhs=rhs, sreps=sreps):
                    for _ in range(sreps):
                        lu(rhs)

                ts, _ = timed(sol, budget_s=0.2)
                total += count * ts.wall / sreps
        return total

    @property
    def factorisations(self) -> int:
        return sum(self.factor.values())

    @property
    def solves(self) -> int:
        """Solve calls (a batched call with several right-hand sides counts once)."""
        return sum(self.solve.values())


def thread_modes(script: str, argv: list[str]) -> list[dict]:
    """Run ``script --child`` twice, with BLAS at its default thread count and at
    one thread (OPENBLAS/OMP/MKL_NUM_THREADS), and return the two JSON records
    the children print on their last line."""
    import json
    import os
    import subprocess
    import sys

    out = []
    for mode in ("default", "1"):
        env = dict(os.environ)
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.pop(var, None)
            if mode == "1":
                env[var] = "1"
        print(f"\n#### BLAS threads: {mode} ####", flush=True)
        proc = subprocess.run([sys.executable, script, "--child", *argv], env=env, stdout=subprocess.PIPE,
                              text=True, check=True)
        lines = proc.stdout.rstrip().splitlines()
        print("\n".join(lines[:-1]), flush=True)
        rec = json.loads(lines[-1])
        rec["blas_threads"] = mode
        out.append(rec)
    return out
