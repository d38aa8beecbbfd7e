"""Independent shooting reference for the velocity-weakening layer (issue 20).

Nothing here imports ngf_spectral's numerics: the law is written out again from
its definition (model/velocity_weakening.py's module notes) ::

    mu_loc(I) = mu_s + Dmu I/(I0 + I) - alpha x/(1 + x)^2,    x = I/I_w,  I_w = width delta_mu/b,

with ``alpha`` found here (bounded Brent on ``min mu_loc = mu_s - delta_mu``), and the steady
problem ``g'' + f(g, s) = 0``, ``f = K g (I0 + I)(mu - mu_loc(I))``, ``I = c_I g/s``,
``s = sqrt(z + z_top)``, ``K = b/(A^2 (mu2 - mu))``, ``c_I = mu/sqrt(phi cos theta)``; Neumann at
the surface, ``g + ell g' = 0`` at the base (ell = 0: Dirichlet).

Method: **shooting from the free surface** in ``x = sqrt(z + z_top)``, where the system
``g_x = 2 x w, w_x = -2 x f`` is regular also at ``z_top = 0`` (``x f`` is finite as
``x -> 0``), by scipy's DOP853 at rtol 1e-12.  Carried along: the Froude moment
``int z g dz`` and the variational solution ``v = dg/dg0`` (``v'' + f_g v = 0``, ``v(0) = 1``,
``v'(0) = 0``).  A shot from ``g0 = g(0)`` ends at the first depth where the base
condition holds: ``depth(g0)``.  The flowing states of a layer H are the roots of
``depth(g0) = H`` (bracketed on a log grid of g0, a shot that never meets the base counting as
the deepest, then Brent); H_stop is the minimum of
``depth`` (bounded Brent around the grid's minimum).  Stability by Sturm's comparison:
the state is stable (leading growth rate < 0) iff ``v`` has no zero in ``[0, H)`` and
``v + ell v'`` is positive at the base.

Its limit: one shot from the surface amplifies its local errors into the profile by up to
``max |v| g0/max |g|`` (:attr:`Shot.amplification`), 1.2e12 for the upper state of a wide bump
(delta_mu 0.25, width 20, 24 deg, z_top 0.5, H = H_start), whose Fr is then 0.2 % off; the root
g0 stays good to ~rtol.  :meth:`Layer.segment_shots` (multiple shooting of a given profile) checks
such a state instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

#: a float or an array of them: the law's formulas are plain arithmetic and take either
FloatOrArray = TypeVar("FloatOrArray", float, np.ndarray)

#: DOP853's relative tolerance of every shot.
RTOL = 1e-12


@dataclass(frozen=True)
class Law:
    mu_s: float
    mu2: float
    b: float
    A: float
    phi: float
    delta_mu: float
    width: float

    # cached: read at every step of every shot (a frozen dataclass still takes cached_property)
    @cached_property
    def I0(self) -> float:
        return (self.mu2 - self.mu_s) / self.b

    @cached_property
    def Iw(self) -> float:
        return self.width * self.delta_mu / self.b

    # Plain arithmetic: a float gives a float (a shot's right-hand side: faster than through 0-d
    # arrays), an array gives an array (bump's grid).
    def mu_loc(self, I: FloatOrArray, alpha: float) -> FloatOrArray:
        x = I / self.Iw
        return self.mu_s + (self.mu2 - self.mu_s) * I / (self.I0 + I) - alpha * x / (1.0 + x) ** 2

    def dmu_loc(self, I: FloatOrArray, alpha: float) -> FloatOrArray:
        x = I / self.Iw
        return (self.mu2 - self.mu_s) * self.I0 / (self.I0 + I) ** 2 - alpha * (1.0 - x) / (1.0 + x) ** 3 / self.Iw


def bump(law: Law) -> float:
    """``alpha`` with ``min_I mu_loc = mu_s - delta_mu`` (the minimum lies below I_w)."""
    def minimum(alpha: float) -> float:
        grid = law.Iw * np.linspace(0.0, 1.0, 4001)
        k = int(np.argmin(law.mu_loc(grid, alpha)))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        r = minimize_scalar(lambda i: float(law.mu_loc(np.array(i), alpha)), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-14 * law.Iw})
        return min(float(r.fun), float(law.mu_loc(grid[k], alpha)))

    target = law.mu_s - law.delta_mu
    return brentq(lambda a: minimum(a) - target, 1e-12, 4.0 * (law.mu2 - law.mu_s + law.delta_mu), xtol=1e-15,
                  rtol=1e-14)


@dataclass(frozen=True)
class Shot:
    depth: float  # inf: the base condition is never met
    moment: float
    v_zero_inside: bool
    base_v: float
    #: ``max |v| g0 / max |g|`` over the shot: how much a relative error (a perturbation of g0, or
    #: DOP853's local error of relative size rtol) can grow into the profile and its moment.  The
    #: root g0 stays good to about rtol whatever this is (depth(g0) steepens with it), but Fr is only
    #: good to about ``amplification * rtol`` (rtol = 1e-12 here).
    amplification: float = math.nan


class Layer:
    """One law at one angle with its BCs: shots, states and the fold."""

    def __init__(self, law: Law, theta_deg: float, z_top: float = 0.5, ell_base: float = 0.0) -> None:
        self.law, self.z_top, self.ell = law, z_top, ell_base
        self.alpha = bump(law)
        th = math.radians(theta_deg)
        self.mu = math.tan(th)
        self.K = law.b / (law.A**2 * (law.mu2 - self.mu))
        self.c = self.mu / math.sqrt(law.phi * math.cos(th))

    def _xf(self, g: float, x: float) -> tuple[float, float]:
        """``(x f, x f_g)``, finite at ``x = 0``."""
        law, a = self.law, self.alpha
        gp = max(g, 0.0)
        # x I = c g; with x = 0 and g > 0, I = inf: mu_loc -> mu2 (the bump decays)
        I = self.c * gp / x if x > 0 else (math.inf if gp > 0 else 0.0)
        if math.isinf(I):
            m, dm = law.mu2, 0.0
            h_over_I = self.mu - law.mu2
            xf = self.K * g * self.c * gp * h_over_I
            xfg = self.K * 2.0 * self.c * gp * h_over_I
            return xf, xfg
        m = law.mu_loc(I, a)
        dm = law.dmu_loc(I, a)
        h = (law.I0 + I) * (self.mu - m)
        dh = (self.mu - m) - (law.I0 + I) * dm
        return self.K * g * h * x, self.K * (h + I * dh) * x

    def _integrate(self, g0: float, z_max: float, dense: bool) -> Any:  # scipy's OdeResult
        """The DOP853 shot from the surface with ``g(0) = g0`` (scipy's result, stopped at the base
        or at a runaway); ``dense``: with its interpolant (only :meth:`shoot` samples the profile:
        the steps, and so the depth and moment, are the same either way)."""
        zt, ell = self.z_top, self.ell

        def rhs(x: float, y: np.ndarray) -> list[float]:
            g, w, m, v, vw = y
            xf, xfg = self._xf(g, x)
            return [2 * x * w, -2 * xf, 2 * x * (x * x - zt) * g, 2 * x * vw, -2 * xfg * v]

        def base(x: float, y: np.ndarray) -> float:
            return float(y[0] + ell * y[1])
        base.terminal = True  # type: ignore[attr-defined]
        base.direction = -1  # type: ignore[attr-defined]

        def runaway(x: float, y: np.ndarray) -> float:  # g grows past any flowing state: no base hit
            return float(y[0] - 1e3 * max(g0, 1.0))
        runaway.terminal = True  # type: ignore[attr-defined]

        x0, x1 = math.sqrt(zt), math.sqrt(z_max + zt)
        return solve_ivp(rhs, (x0, x1), [g0, 0.0, 0.0, 1.0, 0.0], method="DOP853", rtol=RTOL, atol=1e-14 * g0,
                         events=(base, runaway), dense_output=dense)

    def depth(self, g0: float, z_max: float) -> float:
        """:attr:`Shot.depth` of :meth:`shoot` alone (what the root and fold searches need)."""
        sol = self._integrate(g0, z_max, dense=False)
        if not sol.t_events[0].size:
            return math.inf
        xb = float(sol.t_events[0][0])
        return xb * xb - self.z_top

    def shoot(self, g0: float, z_max: float) -> Shot:
        zt, ell = self.z_top, self.ell
        sol = self._integrate(g0, z_max, dense=True)
        if not sol.t_events[0].size:
            return Shot(math.inf, math.nan, False, math.nan)
        xb = float(sol.t_events[0][0])
        y = sol.y_events[0][0]
        xs = np.linspace(math.sqrt(zt), xb, 400)
        g_v = sol.sol(xs)
        v = g_v[3]
        amplification = float(np.max(np.abs(v)) * g0 / np.max(np.abs(g_v[0])))
        return Shot(xb * xb - zt, float(y[2]), bool(np.any(v[:-1] <= 0.0)), float(y[3] + ell * y[4]), amplification)

    def g_scale(self) -> float:
        """g of the homogeneous upper state at the base of a unit layer (sets the g0 grid)."""
        law = self.law
        I = brentq(lambda i: float(law.mu_loc(np.array(i), self.alpha)) - self.mu, law.Iw, 1e8 * law.I0)
        return I / self.c

    def states(self, H: float, n: int = 240) -> list[tuple[float, float, bool]]:
        """``[(g0, Fr, stable)]`` of every flowing state of the layer H found on the g0 grid."""
        gs = self.g_scale() * math.sqrt(H + self.z_top)
        g0s = gs * np.logspace(-6, 1.5, n)
        z_max = 1.5 * H + 5.0

        def excess(g: float) -> float:  # depth - H, capped: a shot that never meets the base counts as z_max
            return min(self.depth(g, z_max), z_max) - H

        d = np.array([excess(float(g)) for g in g0s])
        out = []
        for k in range(n - 1):
            a, b = d[k], d[k + 1]
            if a * b < 0:
                g0 = brentq(excess, g0s[k], g0s[k + 1], xtol=1e-14 * g0s[k], rtol=1e-13)
                s = self.shoot(g0, 1.5 * H + 5.0)
                fr = self.mu * s.moment / H**1.5
                out.append((g0, fr, (not s.v_zero_inside) and s.base_v > 0))
        return out

    def amplification(self, g0: float, H: float) -> float:
        """:attr:`Shot.amplification` of the state at ``g0`` of the layer H (``RTOL`` times it bounds
        the relative error of its Fr)."""
        return self.shoot(g0, 1.5 * H + 5.0).amplification

    def segment_shots(self, z: np.ndarray, g: np.ndarray, w: np.ndarray) -> tuple[float, float]:
        """A state given at depths ``z[0] = 0 < ... < z[-1] = H`` (``g``, ``w = dg/dz`` there), checked
        by multiple shooting: from each ``(g_i, w_i)`` a DOP853 shot (rtol 1e-13) to ``z_{i+1}``.
        Returns ``(defect, moment)``: the largest mismatch of a shot's ``g`` or ``w`` with the next
        point's (relative to ``max |g|``, and to ``max |w|``), and ``int_0^H z g dz`` summed over the
        shots.  Short segments keep each shot's amplification small where one shot from the surface
        amplifies its local errors by :attr:`Shot.amplification` (1e12 at delta_mu 0.25, width 20).
        """
        zt = self.z_top

        def rhs(x: float, y: np.ndarray) -> list[float]:
            xf, _ = self._xf(y[0], x)
            return [2 * x * y[1], -2 * xf, 2 * x * (x * x - zt) * y[0]]

        defect, moment = 0.0, 0.0
        g_scale, w_scale = float(np.max(np.abs(g))), float(np.max(np.abs(w)))
        for k in range(len(z) - 1):
            x0, x1 = math.sqrt(z[k] + zt), math.sqrt(z[k + 1] + zt)
            sol = solve_ivp(rhs, (x0, x1), [g[k], w[k], 0.0], method="DOP853", rtol=1e-13, atol=1e-16 * g_scale)
            end = sol.y[:, -1]
            defect = max(defect, abs(end[0] - g[k + 1]) / g_scale, abs(end[1] - w[k + 1]) / w_scale)
            moment += float(end[2])
        return defect, moment

    def fold_between(self, g_lo: float, g_hi: float, z_max: float) -> float:
        """The minimum of depth(g0) for g0 between two states of one layer (lower and upper branch)."""
        r = minimize_scalar(lambda lg: self.depth(math.exp(lg), z_max), bounds=(math.log(g_lo), math.log(g_hi)),
                            method="bounded", options={"xatol": 1e-11})
        return float(r.fun)

    def hstop(self, H_guess: float) -> float:
        """The minimum of depth(g0) (the fold), from a grid around the branch of a layer ~H_guess."""
        gs = self.g_scale() * math.sqrt(H_guess + self.z_top)
        g0s = gs * np.logspace(-6, 1.5, 200)
        d = np.array([self.depth(float(g), 50.0 * H_guess + 50.0) for g in g0s])
        k = int(np.argmin(d))
        lo, hi = math.log(g0s[max(k - 1, 0)]), math.log(g0s[min(k + 1, g0s.size - 1)])
        r = minimize_scalar(lambda lg: self.depth(math.exp(lg), 50.0 * H_guess + 50.0), bounds=(lo, hi),
                            method="bounded", options={"xatol": 1e-10})
        return float(r.fun)
