"""Benchmark of ngf_spectral.solvers.eigen: time per eigen-solve and per stopping height.

Run as ``python benchmarks/bench_eigen.py`` (about 5-15 s).  BLAS is pinned to
one thread, timings are the minimum over several repeats of
``time.perf_counter`` batches.  Every timed result is checked against an
independent reference (closed form, or mpmath roots of the Robin
characteristic equation at 30 digits) and its error is printed with it.

Baselines measured in the same run:

* a second-order finite-difference solver (uniform grid, ghost-point Neumann
  condition, ``scipy.linalg.eigh_tridiagonal`` for the leading eigenvalue
  only) at the grid needed for 1e-6 and 1e-10 relative error on the leading
  eigenvalue -- and, since plain FD in double precision cannot reach 1e-10,
  the same with one Richardson extrapolation (h, h/2);
* the closed-form Eq. 11 (``JopRheology.hstop``, and the bare formula).

Target: ``hstop_chebyshev`` (the Chebyshev eigen route to H_stop, the independent check of
``hstop_general``'s closed form; see bench_hstop.py) for general (Robin) BCs under 5 ms on one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import mpmath as mp  # noqa: E402
import numpy as np  # noqa: E402
from scipy.linalg import eigh_tridiagonal  # noqa: E402

import ngf_spectral.solvers.eigen as eigen_mod  # noqa: E402
from ngf_spectral.model.problem import FluidityProblem, RobinBC  # noqa: E402
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology  # noqa: E402
from ngf_spectral.solvers.eigen import hstop_chebyshev, mesh_eigenvalues, spectrum  # noqa: E402
from ngf_spectral.spectral.collocation import Mesh  # noqa: E402

HSTOP_TARGET_S = 5e-3
A_COEF, H_LAYER = 3.0, 1.0  # scaled problem, R = H/H_stop = 1.10
ELL_S, ELL_B = 0.5, 0.2  # the Robin case


# ---------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------
def best_time(fn: Callable[[], object], repeat: int = 9, min_batch_s: float = 0.02) -> float:
    """Seconds per call: min over ``repeat`` batches, each batch >= ``min_batch_s``."""
    fn()  # warm caches (piece matrices are lru-cached in the library)
    number = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_batch_s or number >= 1 << 14:
            break
        number *= 2 if dt <= 0 else max(2, min(16, int(1.5 * min_batch_s / dt)))
    best = dt / number
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


# ---------------------------------------------------------------------------
# references
# ---------------------------------------------------------------------------
def _ab(ell: float) -> tuple[mp.mpf, mp.mpf]:
    if math.isinf(ell):
        return mp.mpf(0), mp.mpf(1)
    e = mp.mpf(ell)
    return 1 / (1 + e), e / (1 + e)


def _G(k, H, ell_s: float, ell_b: float):
    """Robin characteristic function (derivation in tests/test_eigen.py)."""
    a_s, b_s = _ab(ell_s)
    a_b, b_b = _ab(ell_b)
    return (a_b * a_s - b_b * b_s * k**2) * H * mp.sinc(k * H) + (a_b * b_s + b_b * a_s) * mp.cos(k * H)


def robin_lam1(H: float, ell_s: float, ell_b: float) -> float:
    with mp.workdps(30):
        Hm = mp.mpf(H)
        k = mp.findroot(lambda x: _G(x, Hm, ell_s, ell_b), (mp.mpf(0), mp.pi / Hm), solver="anderson")
        return float(k**2)


def robin_hstop(a: float, ell_s: float, ell_b: float) -> float:
    with mp.workdps(30):
        k = mp.sqrt(mp.mpf(a))
        H = mp.findroot(lambda h: _G(k, h, ell_s, ell_b), (mp.mpf(0), mp.pi / k), solver="anderson")
        return float(H)


def rel(got: float, exact: float, scale: float | None = None) -> float:
    return abs(got - exact) / max(abs(exact), scale or 0.0)


# ---------------------------------------------------------------------------
# finite-difference baseline
# ---------------------------------------------------------------------------
def fd_leading(a: float, H: float, M: int) -> float:
    """sigma_max of g'' + a g, g'(0) = 0, g(H) = 0, second-order FD with M intervals.

    Unknowns g_0..g_{M-1} (g_M = 0); the ghost point g_{-1} = g_1 gives the
    row (2 g_1 - 2 g_0)/h^2, symmetrised by scaling g_0 by sqrt(2).  The
    matrix is h^2 (-D2) = tridiag(-1, 2, -1) with e_0 = -sqrt(2); only its
    smallest eigenvalue is computed (LAPACK stebz bisection).
    """
    h = H / M
    d = np.full(M, 2.0)
    e = np.full(M - 1, -1.0)
    e[0] = -math.sqrt(2.0)
    mu = eigh_tridiagonal(d, e, eigvals_only=True, select="i", select_range=(0, 0))[0]
    return a - mu / h**2


def fd_richardson(a: float, H: float, M: int) -> float:
    return (4 * fd_leading(a, H, 2 * M) - fd_leading(a, H, M)) / 3


# ---------------------------------------------------------------------------
def main() -> int:
    t_start = time.perf_counter()
    a, H = A_COEF, H_LAYER
    p_def = FluidityProblem(a=a, b=1.0, H=H)
    p_rob = FluidityProblem(a=a, b=1.0, H=H, surface=RobinBC(ELL_S), base=RobinBC(ELL_B))
    exact_def = a - (math.pi / (2 * H)) ** 2
    exact_def3 = np.array([a - ((2 * k + 1) * math.pi / (2 * H)) ** 2 for k in range(3)])
    exact_rob = a - robin_lam1(H, ELL_S, ELL_B)
    hstop_def = math.pi / (2 * math.sqrt(a))
    hstop_rob = robin_hstop(a, ELL_S, ELL_B)
    scale = 1 / H**2

    rows: list[tuple[str, str, float, str]] = []  # (what, N / grid, seconds, error)

    def add(what: str, grid: str, seconds: float, err: float | str) -> None:
        rows.append((what, grid, seconds, err if isinstance(err, str) else f"{err:.1e}"))

    # --- spectrum (adaptive: two resolutions, eigenvectors) -----------------
    s = spectrum(p_def, modes=3)
    add("spectrum, default BCs, modes=3", f"N={s.N}", best_time(lambda: spectrum(p_def, modes=3)),
        float(np.max(np.abs(s.growth_rates - exact_def3) / np.maximum(np.abs(exact_def3), scale))))
    s = spectrum(p_def, modes=1)
    add("spectrum, default BCs, modes=1", f"N={s.N}", best_time(lambda: spectrum(p_def, modes=1)),
        rel(s.leading, exact_def, scale))
    s = spectrum(p_rob, modes=1)
    add("spectrum, Robin BCs, modes=1", f"N={s.N}", best_time(lambda: spectrum(p_rob, modes=1)),
        rel(s.leading, exact_rob, scale))

    # --- mesh_eigenvalues at the smallest n reaching 1e-12 ------------------
    for label, prob, exact in (("default", p_def, exact_def), ("Robin", p_rob, exact_rob)):
        for n in range(4, 41):
            v, _ = mesh_eigenvalues(Mesh(prob, [0.0, 1.0], n, "linear"), None, 0.0, vectors=False)
            if rel(v[0].real, exact, scale) < 1e-12:
                break
        mesh = Mesh(prob, [0.0, 1.0], n, "linear")
        err = rel(mesh_eigenvalues(mesh, None, 0.0, vectors=False)[0][0].real, exact, scale)
        add(f"mesh_eigenvalues, {label}, mesh reused", f"n={n}",
            best_time(lambda m=mesh: mesh_eigenvalues(m, None, 0.0, vectors=False)), err)
        add(f"mesh_eigenvalues, {label}, new Mesh", f"n={n}",
            best_time(lambda pr=prob, nn=n: mesh_eigenvalues(Mesh(pr, [0.0, 1.0], nn, "linear"),
                                                             None, 0.0, vectors=False)), err)

    # --- stopping heights ----------------------------------------------------
    def solves(prob: FluidityProblem) -> int:
        """Eigen-solves made by one hstop_chebyshev call (counted by wrapping the helper)."""
        orig = eigen_mod.leading_static_eigenvalue
        count = [0]

        def counted(*args, **kw):
            count[0] += 1
            return orig(*args, **kw)

        eigen_mod.leading_static_eigenvalue = counted
        try:
            hstop_chebyshev(prob)
        finally:
            eigen_mod.leading_static_eigenvalue = orig
        return count[0]

    t_hdef = best_time(lambda: hstop_chebyshev(p_def))
    add("hstop_chebyshev, default BCs", f"n=16 x{solves(p_def)}", t_hdef, rel(hstop_chebyshev(p_def), hstop_def))
    t_hrob = best_time(lambda: hstop_chebyshev(p_rob))
    add(f"hstop_chebyshev, Robin {ELL_S:g}/{ELL_B:g}", f"n=16 x{solves(p_rob)}", t_hrob, rel(hstop_chebyshev(p_rob), hstop_rob))
    p_rob2 = FluidityProblem(a=a, b=1.0, H=H, surface=RobinBC(4.0), base=RobinBC(4.0))
    t_hrob2 = best_time(lambda: hstop_chebyshev(p_rob2))
    add("hstop_chebyshev, Robin 4/4", f"n=16 x{solves(p_rob2)}", t_hrob2,
        rel(hstop_chebyshev(p_rob2), robin_hstop(a, 4.0, 4.0)))

    jop = JopRheology(GLASS_BEADS)
    mat = GLASS_BEADS
    theta = 25.0

    def eq11_bare() -> float:
        t = math.tan(math.radians(theta))
        return math.pi * mat.A / 2 * math.sqrt((mat.mu2 - t) / ((mat.mu2 - mat.mu_s) * (t - mat.mu_s)))

    t_eq11 = best_time(lambda: jop.hstop(theta))
    add("Eq. 11, JopRheology.hstop (validated)", "-", t_eq11, rel(float(jop.hstop(theta)), eq11_bare()))
    t_eq11_bare = best_time(eq11_bare)
    add("Eq. 11, bare math formula", "-", t_eq11_bare, "ref")
    a_gb, _ = jop.steady_coefficients(theta)
    p_gb = FluidityProblem(a=a_gb, b=1.0, H=10.0, kappa=mat.A**2)
    add("hstop_chebyshev, glass beads 25 deg", f"n=16 x{solves(p_gb)}", best_time(lambda: hstop_chebyshev(p_gb)),
        rel(hstop_chebyshev(p_gb), float(jop.hstop(theta))))

    # --- finite-difference baseline -----------------------------------------
    c_fd = rel(fd_leading(a, H, 1000), exact_def) * 1000**2  # error ~ c/M^2
    fd_rows = {}
    for target in (1e-6, 1e-10):
        M = int(math.ceil(math.sqrt(c_fd / target) * 1.02))
        err = rel(fd_leading(a, H, M), exact_def)
        if M <= 200_000:
            t = best_time(lambda MM=M: fd_leading(a, H, MM), repeat=3)
        else:
            t = float("nan")
        fd_rows[target] = (M, t, err)
        note = "" if err <= target else " NOT MET"
        add(f"FD2 eigh_tridiagonal, target {target:.0e}{note}", f"M={M}", t, err)
    # the best plain FD can do in double precision
    scan = [(M, rel(fd_leading(a, H, M), exact_def)) for M in (3000, 6000, 10_000, 20_000, 40_000)]
    M_best, e_best = min(scan, key=lambda r: r[1])
    add("FD2 eigh_tridiagonal, best error (M scan)", f"M={M_best}",
        best_time(lambda: fd_leading(a, H, M_best), repeat=3), e_best)
    for M in (25, 50, 100, 200, 400):
        err = rel(fd_richardson(a, H, M), exact_def)
        if err < 1e-10:
            break
    add("FD2 + Richardson (h, h/2), target 1e-10", f"M={M},{2 * M}",
        best_time(lambda: fd_richardson(a, H, M)), err)

    # --- table ------------------------------------------------------------
    M6, t_fd6, _ = fd_rows[1e-6]
    print(f"ngf_spectral.solvers.eigen benchmark  (g'' + a g, a = {a:g}, H = {H:g}; "
          f"Robin ell_s = {ELL_S:g}, ell_b = {ELL_B:g}; 1 BLAS thread; min of repeats)")
    print("errors: relative to max(|sigma|, 1/H^2) for eigenvalues, relative for H_stop;")
    print("references: closed forms, mpmath (30 digits) for Robin.  'x k' = eigen-solves per call;")
    print("/FD 1e-6 and /Eq.11: time relative to the FD solve at 1e-6 and to JopRheology.hstop.")
    print()
    head = f"{'what':<46} {'N / grid':>13} {'time':>10} {'error':>8} {'/FD 1e-6':>9} {'/Eq.11':>7}"
    print(head)
    print("-" * len(head))
    for what, grid, sec, err in rows:
        tm = "n/a" if not math.isfinite(sec) else (f"{sec * 1e3:.3f} ms" if sec >= 1e-4 else f"{sec * 1e6:.2f} us")
        r_fd = f"{sec / t_fd6:.2f}" if math.isfinite(sec) else "n/a"
        r_eq = f"{sec / t_eq11:.0f}" if math.isfinite(sec) else "n/a"
        print(f"{what:<46} {grid:>13} {tm:>10} {err:>8} {r_fd:>9} {r_eq:>7}")
    print()
    worst = max(t_hdef, t_hrob, t_hrob2)
    verdict = "PASS" if worst < HSTOP_TARGET_S else "FAIL"
    print(f"target hstop_chebyshev (general BCs) < {HSTOP_TARGET_S * 1e3:g} ms on one core: "
          f"worst {worst * 1e3:.2f} ms -> {verdict}")
    print(f"FD2 needs M = {M6} intervals for 1e-6 ({t_fd6 * 1e3:.2f} ms); "
          f"1e-10 is below its double-precision round-off floor (best {e_best:.1e} at M = {M_best}).")
    print(f"total benchmark time {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
