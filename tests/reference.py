"""Independent high-precision reference for the steady fluidity problem (mpmath).

Nothing here imports ngf_spectral's numerics.  The problem is

    g_zz + a g - b g^2 / sqrt(z + z_top) = 0  on [0, H],   g_z(0) = 0,  g(H) = 0

(the paper's BCs; Eq. 18 is a = pi^2 R^2/4, b = a * 2/(5 beta), H = 1,
z_top = 0).  With ``x = sqrt(z + z_top)`` and the flux ``w = g_z`` it becomes

    g_x = 2 x w,      w_x = -2 (a x g - b g^2),

whose right-hand side is a *polynomial* in (x, g, w): the z^(-1/2) singularity
of the free surface (and the z^(3/2) term it puts into g(z)) is gone, and
the solution is analytic in x, also at x = 0 when z_top = 0.  (At z_top = 0
the Frobenius series of the brief, g = g0 + c3 s^3 + c4 s^4 + ... in
s = sqrt z, is exactly the Taylor series of this system about x = 0.)  The
moment m(x) = int_0^z z' g dz', m_x = 2 x (x^2 - z_top) g, is a third
component, so ``int_0^H z g dz = m(x1)`` comes with the solution.

Method: **shooting from the free surface** with a Taylor-series integrator
of order p (coefficients by the exact recursion of the polynomial system;
step from the coefficients' radius estimate, error ~ exp(-2 p) per step), at
``mp.dps = 20 + 0.7 R + 2 log10(1/(R - 1))`` digits -- shooting loses
~exp(pi R/2), i.e. 0.68 R digits, to the exponential dichotomy of the
linearisation about the outer solution, and 2 log10(1/(R - 1)) near onset,
where g0 ~ R - 1 and dg(H)/dg0 ~ R - 1.  The unknown g0 = g(0) is found without any input from the
package:

1. *Bracket by certified classification.*  A shot from g0 is an *undershoot*
   if g reaches 0 before the base, an *overshoot* if it ends with g(H) > 0 or
   if it enters the region ``g > g_loc = (a/b) x`` with ``g_z > dg_loc/dz``
   (there g_zz > 0 > g_loc,zz, so g - g_loc grows for ever and never returns
   to 0: a rigorous certificate, which also stops blowing-up shots early).
   g0 is scanned upwards from a tiny value (always an undershoot: the linear
   mode cos(pi R z/2) has a zero inside for R > 1) by doubling until the
   first overshoot; then bisection.  The positive solution is the unique
   g0 between the two classes; sign-changing solutions are undershoots by
   definition, the trivial one is excluded by the start, so neither can be
   returned.
2. *Polish by Newton* on g(H; g0) = 0 with the derivative from the
   variational equations, started from the bisection midpoint once the
   bracket is narrow enough for the linear regime, safeguarded to stay in
   the bracket; converged when |g(H)| itself is at its round-off floor
   (10^(-dps + 0.7 R + 3) times the natural scale a/b sqrt(H + z_top)).
3. *Verify*: g > 0 at every step point inside the layer.

The result's accuracy is ~1e-16 relative or better at every R it is asked
for (checked by :func:`self_check`: recomputing at +10 digits agrees to
1e-18 or better; and |g(H)| is at the round-off floor by construction).
Cost grows like R^2 (more steps per shot, more bisections); R <= 20 takes
about 2 s (more under load); larger R is tabulated in :data:`TABLE_FR`,
computed by this very code (``python tests/reference.py`` regenerates it;
``NGF_SLOW_REFERENCE=1`` makes the test suite recompute it).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import cache

import mpmath as mp

__all__ = ["RefSolution", "solve_reference", "eq18", "fr_eq18", "gsurf_eq18", "onset_amplitude",
           "TABLE_FR", "reference_fr", "RECOMPUTE_TABLE"]

#: recompute the tabulated large-R values in the test run (slow: ~minutes)
RECOMPUTE_TABLE = os.environ.get("NGF_SLOW_REFERENCE", "") not in ("", "0")


#: steps are exp(-STEP_DAMPING) times the estimated radius of convergence
STEP_DAMPING = 2.0


@dataclass(frozen=True)
class RefSolution:
    """High-precision solution: g(0), int_0^H z g dz, and the path (x, g, w) at step points."""

    g0: mp.mpf
    moment: mp.mpf
    xs: tuple
    gs: tuple
    ws: tuple
    dps: int
    shots: int


def _coeffs(c, g, w, m, a, b, zt, p, dg=None, dw=None):
    """Taylor coefficients (order p) about x = c of g, w, m (and of the variation dg, dw)."""
    G, W, M = [g], [w], [m]
    var = dg is not None
    DG, DW = ([dg], [dw]) if var else (None, None)
    two_a, two_b = 2 * a, 2 * b
    mc = (c**3 - zt * c, 3 * c**2 - zt, 3 * c, mp.mpf(1))  # (c+s)((c+s)^2 - zt)
    for n in range(p):
        gm1 = G[n - 1] if n >= 1 else 0
        wm1 = W[n - 1] if n >= 1 else 0
        sq = mp.fdot(G[: n + 1], G[n::-1])
        G.append(2 * (c * W[n] + wm1) / (n + 1))
        W.append(-(two_a * (c * G[n] + gm1) - two_b * sq) / (n + 1))
        mm = mc[0] * G[n]
        for j in range(1, 4):
            if n - j >= 0:
                mm += mc[j] * G[n - j]
        M.append(2 * mm / (n + 1))
        if var:
            dgm1 = DG[n - 1] if n >= 1 else 0
            dwm1 = DW[n - 1] if n >= 1 else 0
            lin = mp.fdot(G[: n + 1], DG[n::-1])
            DG.append(2 * (c * DW[n] + dwm1) / (n + 1))
            DW.append(-(two_a * (c * DG[n] + dgm1) - 2 * two_b * lin) / (n + 1))
    return G, W, M, DG, DW


def _horner(coeffs, h):
    acc = coeffs[-1]
    for cf in reversed(coeffs[:-1]):
        acc = acc * h + cf
    return acc


def _radius(series, scale, p):
    """Radius of convergence estimate from the last two coefficients."""
    r = mp.inf
    for j in (p - 1, p):
        cj = abs(series[j]) / scale
        if cj > 0:
            r = min(r, cj ** (-mp.mpf(1) / j))
    return r


def _shoot(g0, a, b, zt, x0, x1, p, mode, dps):
    """Integrate from x0 (g = g0, w = 0) to x1.

    mode "classify": stop at the first certificate; returns (+1 overshoot / -1 undershoot, None).
    mode "newton": integrate to the end with the variation; returns (g(x1), dg(x1)/dg0, path).
    """
    var = mode == "newton"
    x, g, w, m = x0, g0, mp.mpf(0), mp.mpf(0)
    dg, dw = (mp.mpf(1), mp.mpf(0)) if var else (None, None)
    damp = mp.exp(-STEP_DAMPING)  # step = damp * radius: truncation error ~ exp(-damping * p)
    xs, gs, ws = [x], [g], [w]
    ratio = a / b
    gscale = ratio * x1  # natural size of g (the local solution at the base)
    while x < x1:
        G, W, M, DG, DW = _coeffs(x, g, w, m, a, b, zt, p, dg, dw)
        rho = min(_radius(G, gscale, p), _radius(W, gscale * 2 * mp.sqrt(a) + abs(w), p))
        h = min(damp * rho, x1 - x)
        last = x + h >= x1 - mp.mpf(10) ** (-dps)
        if last:
            h = x1 - x
        g, w, m = _horner(G, h), _horner(W, h), _horner(M, h)
        if var:
            dg, dw = _horner(DG, h), _horner(DW, h)
        x = x1 if last else x + h
        xs.append(x)
        gs.append(g)
        ws.append(w)
        if mode == "classify":
            if g <= 0 and not last:
                return -1, None
            if g > ratio * x and w > ratio / (2 * x):
                return +1, None
            if last:
                return (+1 if g > 0 else -1), None
        elif abs(g) > 1e6 * gscale:
            return g, dg, None  # blew up: far from the root
    return g, dg, (xs, gs, ws, m)


def solve_reference(a: float, b: float, H: float, z_top: float = 0.0, digits: int = 0) -> RefSolution:
    """The positive steady state for Neumann surface / Dirichlet base (see module docstring),
    cached on the (normalised) arguments.  ``digits`` adds working precision (self-check)."""
    return _solve_cached(float(a), float(b), float(H), float(z_top), int(digits))


@cache
def _solve_cached(a: float, b: float, H: float, z_top: float, digits: int) -> RefSolution:
    if not (a > 0 and b > 0 and H > 0 and z_top >= 0):
        raise ValueError("need a, b, H > 0 and z_top >= 0")
    R = 2 * math.sqrt(a) * H / math.pi
    if R <= 1:
        raise ValueError(f"R = {R} <= 1: only g = 0")
    # near onset dg(H)/dg0 ~ (R - 1) and g0 ~ (R - 1): 2 log10(1/(R - 1)) more digits
    dps = 20 + int(math.ceil(0.7 * R)) + int(math.ceil(2 * max(0.0, -math.log10(R - 1)))) + digits
    with mp.workdps(dps):
        A, B, zt = mp.mpf(a), mp.mpf(b), mp.mpf(z_top)
        x0, x1 = mp.sqrt(zt), mp.sqrt(mp.mpf(H) + zt)
        p = max(16, int(1.15 * dps))
        shots = 0

        def classify(g0):
            nonlocal shots
            shots += 1
            return _shoot(g0, A, B, zt, x0, x1, p, "classify", dps)[0]

        # 1. bracket: scan upwards from a tiny g0 to the first overshoot
        lo = mp.mpf(10) ** (-6) * A / B * x1
        if classify(lo) != -1:
            raise RuntimeError("tiny g0 is not an undershoot: R too close to 1 for this scan")
        hi = 2 * lo
        while classify(hi) == -1:
            lo, hi = hi, 2 * hi
            if hi > 1e6 * A / B * x1:
                raise RuntimeError("no overshoot found")
        # bisect until the linear regime: growth ~ exp(pi R/2) of a g0 perturbation
        target = mp.mpf(10) ** (-(0.69 * R + 2))
        while (hi - lo) / hi > target:
            mid = (lo + hi) / 2
            if classify(mid) == -1:
                lo = mid
            else:
                hi = mid
        # 2. Newton polish with the variational derivative, kept inside [lo, hi]
        g0 = (lo + hi) / 2
        # Newton until g(H) is at its round-off floor: g(H) carries ~10^-dps exp(pi R/2)
        # noise; 10^(-dps + 0.7 R + 3) is safely above it and leaves an O(1e-17) error
        # in g near the base.  (Stopping on the *step* size instead is wrong here: the
        # quadratic constant of g(H; g0) is ~exp(pi R/2), so a 1e-25 step can leave
        # g(H) ~ 1e-10.)
        gH_tol = mp.mpf(10) ** (-(dps - 0.7 * R - 3)) * A / B * x1
        for _ in range(30):
            shots += 1
            gH, dgH, path = _shoot(g0, A, B, zt, x0, x1, p, "newton", dps)
            if path is not None and abs(gH) <= gH_tol:
                break
            if gH > 0:
                hi = min(hi, g0)
            else:
                lo = max(lo, g0)
            new = g0 - gH / dgH
            g0 = new if lo <= new <= hi else (lo + hi) / 2
        else:
            raise RuntimeError("Newton polish did not converge")
        xs, gs, ws, moment = path
        # 3. positivity inside the layer (the last point is the base, g = 0)
        if not all(gv > 0 for gv in gs[:-1]):
            raise RuntimeError("reference solution is not positive: wrong branch")
        return RefSolution(+g0, +moment, tuple(xs), tuple(gs), tuple(ws), dps, shots)


# -- Eq. 18 -------------------------------------------------------------------
def eq18(R: float, beta: float = 0.136) -> tuple[float, float, float]:
    """(a, b, H) of the scaled problem Eq. 18, computed here from the paper's formula."""
    a = math.pi**2 * R**2 / 4
    return a, a * 2 / (5 * beta), 1.0


def _fr_eq18_live(R: float, beta: float = 0.136, digits: int = 0) -> mp.mpf:
    sol = solve_reference(*eq18(R, beta), 0.0, digits)
    with mp.workdps(sol.dps):
        return mp.mpf(R) * sol.moment


def fr_eq18(R: float, beta: float = 0.136) -> float:
    """Fr(R) = R int_0^1 z g dz of Eq. 18 (live mpmath computation); Fr(1) = 0."""
    if R == 1:
        return 0.0
    return float(_fr_eq18_live(R, beta))


def gsurf_eq18(R: float, beta: float = 0.136) -> float:
    """g(0) of Eq. 18 (live)."""
    return float(solve_reference(*eq18(R, beta), 0.0).g0)


#: Fr of Eq. 18 (beta = 0.136) at large R, by solve_reference (25 digits
#: printed; the computation carried 20 + 0.7 R digits).  Regenerate with
#: ``python tests/reference.py``.
TABLE_FR: dict[float, str] = {
    20.0: "2.451243248140541244407309",  # 6 s, 74 shots, dps 34, g(1) = -3.03e-24
    50.0: "6.527714595194704660365454",  # 28 s, 143 shots, dps 55, g(1) = 2.27e-23
    100.0: "13.32660398786368961429912",  # 178 s, 256 shots, dps 90, g(1) = -2.02e-25
}


def reference_fr(R: float, beta: float = 0.136) -> float:
    """Fr(R): tabulated for beta = 0.136 when available (unless RECOMPUTE_TABLE), else live."""
    if beta == 0.136 and R in TABLE_FR and not RECOMPUTE_TABLE:
        return float(mp.mpf(TABLE_FR[R]))
    return fr_eq18(R, beta)


# -- weakly nonlinear onset ---------------------------------------------------
def onset_amplitude(R: float, beta: float = 0.136) -> float:
    """c = lambda_1 int phi^2 / (b int phi^3 / sqrt z) for phi = cos(pi z/2), Eq. 18.

    lambda_1 = a - pi^2/4 is the eigenvalue of g'' + a g on phi; the integrals
    by mpmath quadrature (the second with z = s^2, which removes the
    endpoint singularity)."""
    with mp.workdps(30):
        a = mp.pi**2 * mp.mpf(R) ** 2 / 4
        b = a * 2 / (5 * mp.mpf(beta))
        lam1 = a - mp.pi**2 / 4
        i2 = mp.quad(lambda z: mp.cos(mp.pi * z / 2) ** 2, [0, 1])
        i3 = mp.quad(lambda s: 2 * mp.cos(mp.pi * s**2 / 2) ** 3, [0, 1])
        return float(lam1 * i2 / (b * i3))


def self_check(R: float, beta: float = 0.136) -> float:
    """|Fr(dps) - Fr(dps + 10)|: the reference's own error estimate."""
    return float(abs(_fr_eq18_live(R, beta) - _fr_eq18_live(R, beta, digits=10)))


if __name__ == "__main__":  # regenerate TABLE_FR
    import time

    for R in (20.0, 50.0, 100.0):
        t = time.time()
        sol = solve_reference(*eq18(R), 0.0)
        with mp.workdps(sol.dps):
            print(f"    {R!r}: \"{mp.nstr(R * sol.moment, 25)}\",  # {time.time() - t:.0f} s, "
                  f"{sol.shots} shots, dps {sol.dps}, g(1) = {mp.nstr(sol.gs[-1], 3)}", flush=True)
