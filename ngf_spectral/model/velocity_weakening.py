"""A non-monotone (velocity-weakening) local rheology and its dynamics (issue 13).

The local law
-------------
Jop's law (Eq. 3) minus a smooth bump ::

    mu_loc(I) = mu_s + Delta mu I/(I0 + I) - alpha x/(1 + x)^2,    x = I/I_w,

which starts at ``mu_s`` (I = 0), dips to its minimum ``mu_m = mu_s - delta_mu``
at some ``I_m`` in ``(0, I_w)`` and rises to ``mu2`` as ``I -> inf`` (the bump
decays like ``I_w/I``).  Where the form comes from: it is *our* choice, not a
law from the literature.  The paper (Sec. 5) notes data with a negative
initial slope of ``mu_loc`` (Dijksman et al. 2011; Kuwano et al. 2013) and
issue 13 cites DeGiuli & Wyart (2017) for a minimum of ``mu(I)``; we only
borrow the qualitative shape, keep the rational form of Jop's law and add the
smallest rational bump ``x/(1 + x)^2`` (zero at 0, one maximum 1/4 at ``x =
1``, decaying at infinity).  Two parameters:

* ``delta_mu`` -- depth of the minimum below ``mu_s`` (>= 0); ``alpha`` is
  solved from ``min mu_loc = mu_s - delta_mu`` (a scalar root, to round-off).
* ``width`` -- the weakening scale ``I_w = width * delta_mu / b``: the bump
  lives where Jop's law has risen by about ``delta_mu``.  Tying ``I_w`` to
  ``delta_mu`` makes the family continuous at ``delta_mu = 0``: the
  perturbation is at most ``alpha/4 = O(delta_mu)`` for every I, so
  ``delta_mu -> 0`` tends to Jop's law uniformly (and ``delta_mu = 0`` *is*
  it, ``alpha = 0`` exactly).

The dynamics
------------
With ``I_g = mu g sqrt(rho_s d^2/P)`` (design notes, section 1) ::

    t0 dg/dt = A^2 d^2 g_zz + Pf(mu, I_g) g (mu - mu_loc(I_g)),
    Pf(mu, I) = b (I0 + I)/(mu2 - mu) > 0.

For Jop's law ``mu - mu_loc(I_g) = (mu2 - mu)(I_loc - I_g)/(I0 + I_g)``
exactly, so the prefactor makes this Eq. 7 term for term at ``delta_mu = 0``
(derived in :mod:`ngf_spectral.symbolic.velocity_weakening`).  Homogeneous
fixed points: ``g = 0`` and ``mu_loc(I_g) = mu``; a fixed point is stable when
``mu_loc'(I_g) > 0``, so for ``mu_m < mu < mu_s`` rest is stable, the lower
branch unstable, the upper branch stable (local bistability).  The
linearisation about rest is ``Pf(mu, 0)(mu - mu_s) = Jop's source`` for every
``delta_mu``: the loss of stability of rest -- H_start -- is Eq. 11.

In the solver's variables (lengths in d, g in sqrt(G/d), ``s = sqrt(z + z_top)``,
``I = c_I g/s`` with ``c_I = mu/sqrt(phi cos theta)``) the steady equation is
``g_zz + f(g, s) = 0`` with ::

    f = K g h(I),   h(I) = (I0 + I)(mu - mu_loc(I)),   K = b/(A^2 (mu2 - mu)),
    df/dg = K (h + I h'),     d2f/dg2 = K (c_I/s)(2 h' + I h'').
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.local_term import LocalTerm
from ngf_spectral.model.rheology import ArrayLike, JopRheology, Material

__all__ = ["VelocityWeakeningRheology", "VelocityWeakeningTerm", "bump_amplitude"]


def _scalar_or_array(x: np.ndarray) -> float | np.ndarray:
    return float(x) if x.ndim == 0 else x


def _mu_parts(I: np.ndarray, mu_s: float, dmu: float, I0: float, alpha: float, Iw: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mu_loc, mu_loc', mu_loc'')`` at ``I >= 0``.

    Written in the ratios ``I0/(I0 + I)`` and ``1/(1 + I/I_w)``: powers of ``I0 + I`` or ``I_w``
    overflowed (``Iw**2`` at b = 1e-300, where I0 ~ 1e299) or vanished (b = 1e300) for legal b.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        # the derivatives are ~1/I0 and ~1/I0^2 and may leave the doubles for extreme b (the
        # solvers work at canonical b, analysis.hysteresis.canonical_scale); mu_loc refuses them
        s = I0 + I
        t = I0 / s
        jop = dmu * I / s
        jop1 = dmu * t / s
        jop2 = -2.0 * dmu * t / s / s
        if alpha == 0.0:
            return mu_s + jop, jop1, jop2
        x = I / Iw
        q = 1.0 / (1.0 + x)
        bump = x * q * q
        bump1 = (1.0 - x) * q**3 / Iw
        bump2 = (2.0 * x - 4.0) * q**4 / Iw / Iw
        return mu_s + jop - alpha * bump, jop1 - alpha * bump1, jop2 - alpha * bump2


def _minimum(mu_s: float, dmu: float, I0: float, alpha: float, Iw: float) -> tuple[float, float]:
    """``(I_m, mu_m)``: the global minimum of mu_loc, which lies in ``[0, I_w]``.

    Beyond ``I_w`` both parts of the law rise.  Usually mu_loc' < 0 < mu_loc'(I_w) at ``I = 0+``
    and the minimum is the one root of mu_loc' in ``(0, I_w)``; a wide bump (``width delta_mu``
    large against ``Delta mu``) can instead start with a positive slope and dip later, where
    that bracket fails (brentq's "f(a) and f(b) must have different signs" for legal
    ``delta_mu = 0.2, width = 20``): the minimum is then bracketed on a grid first.
    """
    from scipy.optimize import brentq

    def d1(i: float) -> float:
        return float(_mu_parts(np.array(i), mu_s, dmu, I0, alpha, Iw)[1])

    def value(i: float) -> float:
        return float(_mu_parts(np.array(i), mu_s, dmu, I0, alpha, Iw)[0])

    grid = Iw * np.linspace(0.0, 1.0, 257)
    vals = _mu_parts(grid, mu_s, dmu, I0, alpha, Iw)[0]
    k = int(np.argmin(vals))
    if d1(0.0) < 0.0 < d1(Iw):
        Im = brentq(d1, 0.0, Iw, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
        if value(Im) <= vals[k]:  # the one interior minimum (the usual case)
            return Im, value(Im)
    if k == 0:  # no dip: the minimum is mu_s at rest
        return 0.0, float(vals[0])
    lo, hi = grid[k - 1], grid[min(k + 1, grid.size - 1)]
    if d1(lo) < 0.0 < d1(hi):
        Im = brentq(d1, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
        return Im, value(Im)
    return float(grid[k]), float(vals[k])


def bump_amplitude(material: Material, delta_mu: float, width: float) -> tuple[float, float, float]:
    """``(alpha, I_w, I_m)`` with ``min mu_loc = mu_s - delta_mu`` (all 0 for ``delta_mu = 0``).

    ``alpha`` lies in ``(0, 4 (Delta mu + delta_mu)]``: near 0 the minimum is
    ``mu_s`` itself (at rest, or just above for a narrow bump, which dips once
    ``alpha > b I_w``); at the upper end ``mu_loc(I_w) <= mu_s - delta_mu``.
    Brent's root of ``min mu_loc(alpha) - (mu_s - delta_mu)``, to a few ulps,
    bracketed by ``(b I_w, hi]`` when that holds (a narrow bump) and by
    ``(0, hi]`` otherwise: a wide bump (``width delta_mu`` large against
    ``Delta mu``) has ``b I_w > hi``, and dips with a positive slope at rest.
    """
    from scipy.optimize import brentq

    if delta_mu == 0.0:
        return 0.0, 0.0, 0.0
    m = material
    # The law depends on I only through I/I0 (I_w/I0 = width delta_mu/Delta mu): solved in units
    # of I0 = Delta mu/b, so that any legal b (1e-300 overflowed (I0 + I)^3, 1e300 put I_w below
    # brentq's xtol) gives the same alpha, and I_w, I_m scale with I0.
    I0 = m.I0
    Iw = width * delta_mu / m.delta_mu  # in units of I0

    def excess(alpha: float) -> float:
        return _minimum(m.mu_s, m.delta_mu, 1.0, alpha, Iw)[1] - (m.mu_s - delta_mu)

    lo, hi = m.delta_mu * Iw * (1.0 + 1e-9), 4.0 * (m.delta_mu + delta_mu)
    if not (lo < hi and excess(lo) > 0.0):
        lo = 0.0
    alpha = brentq(excess, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    return alpha, Iw * I0, _minimum(m.mu_s, m.delta_mu, 1.0, alpha, Iw)[0] * I0


@dataclass(frozen=True)
class VelocityWeakeningTerm(LocalTerm):
    """``f(g, s) = K g (I0 + I)(mu - mu_loc(I))``, ``I = c_I g/s`` (see the module notes).

    All coefficients are fixed at one angle: ``mu = tan theta``, ``K = b/(A^2 (mu2 - mu))``,
    ``c_I = mu/sqrt(phi cos theta)`` and the law's ``mu_s, Delta mu, I0, alpha, I_w``.
    """

    mu: float
    K: float
    c_I: float
    mu_s: float
    dmu: float
    I0: float
    alpha: float
    Iw: float

    def _h(self, I: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m0, m1, m2 = _mu_parts(I, self.mu_s, self.dmu, self.I0, self.alpha, self.Iw)
        e = self.mu - m0
        return (self.I0 + I) * e, e - (self.I0 + I) * m1, -2.0 * m1 - (self.I0 + I) * m2

    def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        g = np.asarray(g, dtype=float)
        return self.K * g * self._h(self.c_I * g / s)[0]

    def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        I = self.c_I * np.asarray(g, dtype=float) / s
        h, h1, _ = self._h(I)
        return self.K * (h + I * h1)

    def dgg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        I = self.c_I * np.asarray(g, dtype=float) / s
        _, h1, h2 = self._h(I)
        return self.K * (self.c_I / np.asarray(s, dtype=float)) * (2.0 * h1 + I * h2)


class VelocityWeakeningRheology(JopRheology):
    """Jop's law with a velocity-weakening dip of depth ``delta_mu`` (issue 13; module notes).

    ``delta_mu = 0`` is :class:`JopRheology` exactly (same local term, same
    numbers).  As a :class:`Rheology`: the source ``k I_loc`` (linearisation
    about rest) is Jop's for every ``delta_mu`` -- :meth:`hstop` is therefore
    Eq. 11, which for this law is **H_start**, the loss of stability of rest;
    :meth:`I_loc` is the *stable (upper)* branch of the inverse; the steady
    nonlinearity is :meth:`local_term`.

    Parameters
    ----------
    material : Material
    delta_mu : float
        Depth of the minimum below ``mu_s``, in ``[0, mu_s)``.
    width : float
        ``I_w b/delta_mu``, in ``[0.05, 20]`` (default 1).
    """

    name = "weakening"

    def __init__(self, material: Material, delta_mu: float = 0.0, width: float = 1.0) -> None:
        super().__init__(material)
        self.delta_mu = check.in_range("delta_mu", delta_mu, 0.0, material.mu_s, hi_open=True)
        self.width = check.in_range("width", width, 0.05, 20.0)
        self.alpha, self.I_w, self.I_m = bump_amplitude(material, self.delta_mu, self.width)

    def parameters(self) -> dict[str, float]:
        return {"delta_mu": self.delta_mu, "width": self.width}

    @property
    def subcritical_onset(self) -> bool:
        """Every ``delta_mu > 0`` is subcritical at every angle of the flowing range (module notes of
        :mod:`ngf_spectral.analysis.hysteresis`); ``delta_mu = 0`` is Jop's law."""
        return self.delta_mu > 0

    def upper_branch_start(self, theta_deg: float, z_top: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """The local upper-branch profile ``g = s I_u/c_I``, ``s = sqrt(z + z_top)``, the law's start
        for Newton on its stable flowing branch (None when ``delta_mu = 0``)."""
        if not self.subcritical_onset:
            return None
        lt = self.local_term(theta_deg)
        assert lt is not None
        scale = self.I_branches(math.tan(math.radians(theta_deg)))[1] / lt.c_I
        return lambda z: scale * np.sqrt(np.asarray(z, dtype=float) + z_top)

    @property
    def mu_m(self) -> float:
        """Minimum friction ``mu_s - delta_mu``: ``theta_stop(inf) = arctan mu_m``."""
        return self.material.mu_s - self.delta_mu

    @property
    def theta_stop_inf_deg(self) -> float:
        """``arctan mu_m`` in degrees: thick flowing layers stop below it."""
        return math.degrees(math.atan(self.mu_m))

    @property
    def theta_start_inf_deg(self) -> float:
        """``arctan mu_s`` in degrees: thick layers at rest start above it."""
        return self.theta_range_deg[0]

    def mu_loc(self, I: ArrayLike, derivative: int = 0) -> float | np.ndarray:
        """``mu_loc(I)`` (or its first/second derivative) for ``I >= 0``."""
        i = check.real_array("I", I)
        if np.any(~np.isfinite(i) | (i < 0)):
            raise ValueError(f"I = {float(i[~np.isfinite(i) | (i < 0)].ravel()[0])!r} is outside the valid range [0, inf)")
        derivative = check.integer("derivative", derivative, 0, 2)
        m = self.material
        out = np.asarray(_mu_parts(i, m.mu_s, m.delta_mu, m.I0, self.alpha, self.I_w)[derivative])
        if not np.all(np.isfinite(out)):
            raise ValueError(f"derivative {derivative} of mu_loc is beyond the doubles for b = {m.b!r} "
                             f"(it scales like b^{derivative}): evaluate it in I/I0 at moderate b")
        return _scalar_or_array(out)

    def _branch(self, mu: float, upper: bool) -> float:
        from scipy.optimize import brentq

        m = self.material

        def r(i: float) -> float:
            return float(_mu_parts(np.array(i), m.mu_s, m.delta_mu, m.I0, self.alpha, self.I_w)[0]) - mu

        if upper:
            lo, hi = self.I_m, max(2.0 * self.I_m, m.I0)
            while r(hi) < 0:
                hi *= 4.0
        else:
            lo, hi = 0.0, self.I_m
        if r(self.I_m) >= 0.0:
            # mu within rounding of mu_m: both branches meet at I_m (theta = arctan(mu_m), whose tan
            # rounds an ulp above mu_m, leaked brentq's "f(a) and f(b) must have different signs")
            return float(self.I_m)
        # xtol relative to the bracket: I itself is ~1e-301 for b = 1e300
        return brentq(r, lo, hi, xtol=max(1e-300 * hi, np.finfo(float).tiny), rtol=4 * np.finfo(float).eps, maxiter=500)

    def I_branches(self, mu: float) -> tuple[float, float]:
        """``(I_lower, I_upper)``: the homogeneous fixed points ``mu_loc(I) = mu``.

        ``I_lower`` (unstable) exists for ``mu_m < mu < mu_s`` (else nan);
        ``I_upper`` (stable) for ``mu_m < mu < mu2``.
        """
        mu = check.in_range("mu", mu, self.mu_m, self.mu_max, lo_open=True, hi_open=True)
        if self.delta_mu == 0.0:
            return math.nan, float(super().I_loc(mu)) if mu > self.material.mu_s else math.nan
        lower = self._branch(mu, False) if mu < self.material.mu_s else math.nan
        return lower, self._branch(mu, True)

    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        """Upper (stable) branch of the inverse of ``mu_loc``, for ``mu_s < mu < mu2``."""
        m = self._check_mu(mu)
        if self.delta_mu == 0.0:
            return super().I_loc(m)
        out = np.array([self._branch(float(v), True) for v in m.ravel()]).reshape(m.shape)
        return _scalar_or_array(out)

    def k(self, mu: ArrayLike) -> float | np.ndarray:
        """``source/I_loc`` so that ``k I_loc`` is the linearisation about rest (Jop's)."""
        m = self._check_mu(mu)
        if self.delta_mu == 0.0:
            return super().k(m)
        return self._finite("k", m, np.asarray(self.source(m)) / np.asarray(self.I_loc(m)))

    def local_term(self, theta_deg: float) -> VelocityWeakeningTerm | None:
        """The steady nonlinearity at ``theta_deg``; None for ``delta_mu = 0`` (Jop's quadratic, bit for bit)."""
        if self.delta_mu == 0.0:
            return None
        theta = check.angle_deg("theta_deg", theta_deg)
        mu = math.tan(math.radians(theta))
        m = self.material
        if not mu < m.mu2:
            raise ValueError(f"theta_deg = {theta!r} is outside the valid range (0, {self.theta_range_deg[1]:.6g}) "
                             "of the weakening rheology")
        K = m.b / (m.A**2 * (m.mu2 - mu))
        c_I = mu / math.sqrt(m.phi * math.cos(math.radians(theta)))
        return VelocityWeakeningTerm(mu, K, c_I, m.mu_s, m.delta_mu, m.I0, self.alpha, self.I_w)
