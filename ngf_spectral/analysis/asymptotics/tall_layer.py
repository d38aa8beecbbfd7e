"""Tall layers, R -> infinity: the matched expansion of Fr(R) of Eq. 18.

The outer solution is local (Bagnold, Eq. 12), the base layer
``X = Lambda (1 - z)`` solves ``Y'' = Y^2 - Y`` with the first integral
``Y'^2 = (1 - Y)^2 (2 Y + 1)/3``, i.e. ``1 - Y = (3/2) sech^2(X/2 + c)``,
``tanh c = 1/sqrt 3``; the surface layer ``zeta = Lambda z`` enters Fr only
once, at ``R^(-3/2)``.  The expansion::

    Fr = beta R - c0 + c1/R + c_{3/2}/R^(3/2) + c2/R^2 + c3/R^3 + ... + c6/R^6 + O(R^-7)

has ``c0 = 5 beta (3 - sqrt 3)/pi`` and ``c1 = beta (78 ln(3 - sqrt 3) - 6 sqrt 3 - 1)/pi^2``
in closed form; ``c_{3/2}`` is set by the surface inner problem and ``c2 .. c6``
by the linear base-layer problems of orders 2-6 (computed spectrally here) and
the outer series.  Derivation: ``derivations/03_asymptotics.py``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache, partial
from types import MappingProxyType
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics.constants import (
    C_BASE,
    frozen_forms,
)
from ngf_spectral.blas import blas_capped
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.rheology import BETA_GLASS_BEADS
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.newton import NEWTON_TOL_FLOOR, Solve, damped_newton
from ngf_spectral.spectral import chebyshev as cheb

__all__ = ["outer_coefficients", "SurfaceLayer", "surface_layer", "BaseLayer", "base_layer", "TallLayerExpansion", "tall_layer_expansion", "fr_tall"]

log = logging.getLogger(__name__)


def outer_coefficients(n: int) -> list[float]:
    """``a_m`` of the outer (and large-zeta surface) series ``h ~ sqrt(zeta) sum a_m zeta^(-2m)``.

    From ``h'' = sqrt(zeta) (q + q^2)``, ``q = sum_{m>=1} a_m zeta^(-2m)``:
    ``a_m = (4 (m-1)^2 - 1/4) a_{m-1} - sum_{i=1}^{m-1} a_i a_{m-i}``, ``a_0 = 1``
    (``a_1 = -1/4, a_2 = -1, a_3 = -65/4, ...``; divergent, optimal truncation
    error ~ e^(-zeta)).
    """
    a = [1.0]
    for m in range(1, n + 1):
        conv = sum(a[i] * a[m - i] for i in range(1, m))
        a.append((4.0 * (m - 1) ** 2 - 0.25) * a[m - 1] - conv)
    return a


@dataclass(frozen=True, repr=False, eq=False)
class SurfaceLayer(Result):
    """The free-surface inner problem ``h'' + h - zeta^(-1/2) h^2 = 0``, ``h'(0) = 0``, ``h ~ sqrt(zeta)``.

    Eq. 18 is exactly this equation on ``[0, Lambda]`` (``zeta = Lambda z``,
    ``Lambda = pi R/2``, ``h = k sqrt(Lambda) g``), so away from the base the
    Eq. 18 solution *is* ``h`` up to exponentially small terms.

    Attributes
    ----------
    h0 : float
        ``h(0)``: the surface fluidity is ``g(0) = h0/(k sqrt(Lambda))``.
    D : float
        ``int_0^inf zeta (h - sqrt(zeta) + zeta^(-3/2)/4) dzeta``, the surface
        layer's contribution to Fr (at order R^(-3/2)).
    L : float
        Truncation ``zeta <= L`` (the far condition is the optimally truncated
        outer series, error ~ e^(-L)).
    N : int
        Chebyshev degree (in ``s = sqrt(zeta)``).
    error_estimate : float
        Larger relative change of h0 and D against a solve with smaller L and N (or
        the relative Chebyshev tail of h, if larger).
    zeta, h : ndarray
        The solution at the collocation points.
    absolute_error : float
        The same comparison in absolute terms, ``max(|dh0|, |dD|, tail)``.
    """

    record_report = {"N": "L", "error_estimate": "N"}

    h0: float
    D: float
    L: float
    zeta: np.ndarray = field(repr=False)
    h: np.ndarray = field(repr=False)
    absolute_error: float = 0.0
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: a Newton failure raises ConvergenceError
        return {"converged": True,
                "message": f"surface inner problem on zeta <= {self.L:g}, N = {self.N}"}


@blas_capped
def _solve_surface(L: float, n: int) -> tuple[float, float, np.ndarray, np.ndarray, float]:
    """Newton on ``h_s = 2 s w``, ``w_s = 2 h^2 - 2 s h`` (``zeta = s^2``, ``w = dh/dzeta``).

    Unknowns ``[h; w]`` at the ``n + 1`` points; the row of the h equation at
    ``s = sqrt(L)`` holds the far condition (the optimally truncated outer
    series) and the row of the w equation at ``s = 0`` holds ``h'(0) = 0``.
    Solved by the package's damped Newton
    (:func:`ngf_spectral.solvers.newton.damped_newton`) to round-off: from
    ``sqrt(zeta + 0.45)`` it takes five full steps.
    """
    S = math.sqrt(L)
    s = cheb.cheb_points(n, 0.0, S)
    Dm = cheb.diff_matrix(n, 0.0, S)
    a = outer_coefficients(40)
    terms = [a[m] * L ** (0.5 - 2 * m) for m in range(len(a))]
    m_opt = int(np.argmin(np.abs(terms)))
    hL = float(sum(terms[:m_opt]))
    far_row, axis_row = n, n + 1  # h equation at s = S, w equation at s = 0

    def residual(x: np.ndarray) -> np.ndarray:
        h, w = x[: n + 1], x[n + 1 :]
        F = np.concatenate([Dm @ h - 2 * s * w, Dm @ w - 2 * h**2 + 2 * s * h])
        F[far_row] = h[n] - hL
        F[axis_row] = w[0]
        return F

    def jacobian(x: np.ndarray) -> np.ndarray:
        h = x[: n + 1]
        J = np.block([[Dm, -2 * np.diag(s)], [np.diag(-4 * h + 2 * s), Dm]])
        J[far_row, :] = 0.0
        J[far_row, n] = 1.0
        J[axis_row, :] = 0.0
        J[axis_row, n + 1] = 1.0
        return J

    h = np.sqrt(s**2 + 0.45)
    w = np.zeros_like(h)
    w[1:] = (Dm @ h)[1:] / (2 * s[1:])
    def factorize(x: np.ndarray) -> Solve:
        # numpy's LAPACK (gesv), not scipy's: D weights h by 2 s^3 (~540 at zeta = L), so
        # the last bits of h matter: scipy's getrf/getrs moves D by 1.4e-13 (more than its
        # error estimate, 8e-14), and flow_rule.GAMMA3_2 holds the digits of c_{3/2} from
        # numpy's.  A factorisation per solve costs nothing at this size.
        return partial(np.linalg.solve, jacobian(x))

    x, report = damped_newton(residual, factorize, np.concatenate([h, w]), tol=NEWTON_TOL_FLOOR, max_iter=40)
    h = x[: n + 1]
    if not (report.converged and np.all(h > 0)):
        last = report.step_history[-1] if report.step_history else math.inf
        raise ConvergenceError(f"surface inner problem: Newton did not converge at N = {n} (last step {last:.2e})",
                               best_iterate=h, zeta=s**2, suggestion="change L or n")
    tail_coef = float(np.max(np.abs(cheb.vals2coeffs(h)[-4:])))
    wq = cheb.clenshaw_curtis_weights(n, 0.0, S)
    inner = float(wq @ (2 * s**3 * (h - s) + 0.5))
    tail = sum(a[m] * L ** (2.5 - 2 * m) / (2 * m - 2.5) for m in range(2, m_opt))
    return float(h[0]), inner + tail, s**2, h, tail_coef


@lru_cache(maxsize=4)
def surface_layer(L: float = 42.0, n: int = 96) -> SurfaceLayer:
    """Solve the surface inner problem (Chebyshev collocation in ``s = sqrt(zeta)``).

    The error estimate compares with ``L - 6`` and ``3n/4``.
    """
    L = check.in_range("L", L, 20.0, 80.0)
    n = check.integer("n", n, 32, 400)
    h0, D, zeta, h, tail = _solve_surface(L, n)
    h0b, Db, *_ = _solve_surface(L - 6.0, (3 * n) // 4)
    log.debug("surface layer: h0 = %.15g, D = %.15g (L = %g, N = %d)", h0, D, L, n)
    err = max(abs(h0 - h0b), abs(D - Db), tail)
    rel = max(relative_error(h0 - h0b, h0), relative_error(D - Db, D), relative_error(tail, float(np.max(h))))
    return SurfaceLayer(h0=h0, D=D, L=L, N=n, error_estimate=rel, zeta=zeta, h=h, absolute_error=err)


@dataclass(frozen=True, repr=False, eq=False)
class BaseLayer(Result):
    """The base boundary layer ``X = Lambda (1 - z)`` to order ``Lambda^(-order)``.

    ``Y = Y0 + Y1/Lambda + Y2/Lambda^2 + ...`` solves ``Y'' + Y - (1 - X/Lambda)^(-1/2) Y^2 = 0``,
    ``Y(0) = 0``, ``Y`` matching the outer solution; ``W_n = Y_n - P_n(X)`` (``P_n``
    the outer polynomial) decays.  ``Y0 = 1 - (3/2) sech^2(X/2 + c)`` in closed form;
    each ``W_n`` solves ``L W_n = f_n`` with ``L = d^2/dX^2 + 1 - 2 Y0`` (the
    Pöschl--Teller operator of the translation mode ``Y0'``).

    Attributes
    ----------
    B : tuple of float
        ``B_n = int_0^inf (W_n - X W_{n-1}) dX``: the base layer adds
        ``(5 beta/pi) B_n Lambda^(-n)`` to Fr.  ``B_0 = -(3 - sqrt 3)`` and
        ``B_1 = 2/5 + (39/5) ln(3 - sqrt 3) - (3/5) sqrt 3`` exactly.
    X_max : float
        Truncation of the half-line.
    N : int
        Chebyshev degree on ``[0, X_max]``.
    error_estimate : tuple of float
        Per ``B_n``: relative change against a solve on a longer domain with higher N.
    X, W : ndarray
        The grid and the corrections ``W_0 .. W_order`` (rows).
    B_errors : tuple of float
        The same changes in absolute terms.
    """

    record_report = {"N": "X_max", "error_estimate": "N"}

    B: tuple[float, ...]
    X_max: float
    X: np.ndarray = field(repr=False)
    W: np.ndarray = field(repr=False)
    B_errors: tuple[float, ...] = ()
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: linear problems: one solve each
        return {"converged": True,
                "message": f"base-layer problems to order {len(self.B) - 1} on X <= {self.X_max:g}, N = {self.N}"}


def _binom(alpha: float, k: int) -> float:
    out = 1.0
    for i in range(k):
        out *= (alpha - i) / (i + 1)
    return out


def _outer_poly(n: int, X: np.ndarray, a: list[float]) -> np.ndarray:
    """``P_n(X)``: coefficient of ``Lambda^(-n)`` of ``sum_j a_j (1 - X/Lambda)^(1/2 - 2j) Lambda^(-2j)``."""
    out = np.zeros_like(X)
    for j in range(n // 2 + 1):
        k = n - 2 * j
        out += a[j] * _binom(0.5 - 2 * j, k) * (-X) ** k
    return out


@blas_capped
def _solve_base(order: int, X_max: float, n: int) -> tuple[list[float], np.ndarray, np.ndarray]:
    X = cheb.cheb_points(n, 0.0, X_max)
    D2 = cheb.diff_matrices(n, 0.0, X_max, 2)[1]
    wq = cheb.clenshaw_curtis_weights(n, 0.0, X_max)
    a = outer_coefficients(order + 2)
    mco = [_binom(-0.5, p) * (-1) ** p for p in range(order + 1)]  # (1 - x)^(-1/2)
    W0 = -1.5 / np.cosh(X / 2 + C_BASE) ** 2
    Y0 = 1.0 + W0
    Lop = D2 + np.diag(1.0 - 2.0 * Y0)
    Lop[0, :] = 0.0
    Lop[0, 0] = 1.0
    Lop[-1, :] = 0.0
    Lop[-1, -1] = 1.0
    Ws = [W0]
    Ps = [np.ones_like(X)]
    B = [float(wq @ W0)]
    for m in range(1, order + 1):
        Pm = _outer_poly(m, X, a)
        # L W_m = sum' m_p X^p (W_q W_r + W_q P_r + P_q W_r) + 2 W_0 P_m  (q, r < m): every term decays
        f = 2.0 * W0 * Pm
        for p in range(m + 1):
            for q in range(m):
                r = m - p - q
                if 0 <= r < m:
                    f = f + mco[p] * X**p * (Ws[q] * Ws[r] + Ws[q] * Ps[r] + Ps[q] * Ws[r])
        f[0] = -Pm[0]
        f[-1] = 0.0
        Wm = np.linalg.solve(Lop, f)
        Ws.append(Wm)
        Ps.append(Pm)
        B.append(float(wq @ Wm - wq @ (X * Ws[m - 1])))
    return B, X, np.array(Ws)


@lru_cache(maxsize=4)
def base_layer(order: int = 6, X_max: float = 80.0, n: int = 300) -> BaseLayer:
    """Solve the base-layer problems up to ``order`` (Chebyshev collocation on ``[0, X_max]``)."""
    order = check.integer("order", order, 0, 8)
    X_max = check.in_range("X_max", X_max, 30.0, 120.0)
    n = check.integer("n", n, 64, 600)
    B, X, W = _solve_base(order, X_max, n)
    B2, *_ = _solve_base(order, X_max + 12.0, int(1.25 * n))
    log.debug("base layer: B = %s (X_max = %g, N = %d)", B, X_max, n)
    err = tuple(max(abs(x - y), 1e-15 * max(1.0, abs(x))) for x, y in zip(B, B2, strict=True))
    rel = tuple(relative_error(e, x) for e, x in zip(err, B, strict=True))
    return BaseLayer(B=tuple(B), X_max=X_max, N=n, error_estimate=rel, X=X, W=W, B_errors=err)


@dataclass(frozen=True, repr=False, eq=False)
class TallLayerExpansion(Result):
    """``Fr = beta R - c0 + c1/R + c_{3/2}/R^(3/2) + c2/R^2 + ... + c6/R^6 + O(R^-7)`` (Eq. 18).

    In ``Lambda = pi R/2``::

        Fr = (5 beta/pi) [ (2/5) Lambda + B0 + (B1 - 1/2)/Lambda + D/Lambda^(3/2) + B2/Lambda^2
                           + (B3 + 2/3)/Lambda^3 + B4/Lambda^4 + (B5 + 65/14)/Lambda^5
                           + B6/Lambda^6 + O(Lambda^-7) ]

    ``B_n`` from the base layer (:class:`BaseLayer`); ``-1/2, 2/3, 65/14`` from
    the outer series integrated to the base (``-a_j/(2j - 5/2)`` with
    ``a_1, a_2, a_3 = -1/4, -1, -65/4``); ``D`` from the free-surface layer
    (:class:`SurfaceLayer`) -- the only non-integer power and the only place
    where the surface layer enters Fr.  No logarithms: every inner
    linearisation decays exponentially, so the layers overlap only through
    the algebraic outer series.

    Attributes
    ----------
    beta : float
    c0, c1, c3_2, c2, c3, c4, c5, c6 : float
        ``c0`` enters with a minus sign (``Fr = beta R - c0 + ...``).
    exponents : tuple of float
        Powers of R of the terms, ``(1, 0, -1, -1.5, -2, -3, -4, -5, -6)``.
    coefficients : tuple of float
        The matching coefficients ``(beta, -c0, c1, c3_2, c2, c3, c4, c5, c6)``.
    remainder_order : float
        The next term is ``O(R^remainder_order)`` (-7).
    surface_order : float
        Order at which the free-surface layer first (and only) enters Fr (-1.5).
    g_surface_coefficient : float
        ``g(0) sqrt(R) -> (5 beta/2) sqrt(2/pi) h0`` (exponentially accurate).
    closed_forms : mapping of str to str
    error_estimates : mapping of str to float
        Relative error of each coefficient.
    surface : SurfaceLayer
    base : BaseLayer

    The report: ``N`` is the larger of the two inner problems' degrees, ``error_estimate``
    the largest of ``error_estimates``.
    """

    beta: float
    c0: float
    c1: float
    c3_2: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    exponents: tuple[float, ...]
    coefficients: tuple[float, ...]
    remainder_order: float
    surface_order: float
    g_surface_coefficient: float
    closed_forms: Mapping[str, str]
    error_estimates: Mapping[str, float]
    surface: SurfaceLayer = field(repr=False)
    base: BaseLayer = field(repr=False)
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: the inner problems raise ConvergenceError on failure
        return {"N": max(self.surface.N, self.base.N),
                "converged": True,
                "message": f"tall-layer coefficients from the surface ({self.surface.N}) and base ({self.base.N}) layers",
                "error_estimate": max(self.error_estimates.values())}

    def fr(self, R: float | np.ndarray, n_terms: int | None = None) -> float | np.ndarray:
        """Partial sum of the first ``n_terms`` terms (all nine by default)."""
        Rv = check.real_array("R", R)
        if np.any(Rv <= 0):  # the expansion is in powers of 1/R
            raise ValueError(f"R = {float(Rv[Rv <= 0].ravel()[0])!r} is outside the valid range (0, inf)")
        n = len(self.exponents) if n_terms is None else check.integer("n_terms", n_terms, 1, len(self.exponents))
        out = sum(c * Rv**e for c, e in zip(self.coefficients[:n], self.exponents[:n], strict=True))
        out = np.asarray(out, dtype=float)
        return float(out) if out.ndim == 0 else out


_TALL_FORMS = {
    "c0": "5 beta (3 - sqrt(3)) / pi   [= (5 beta/pi) int_0^inf (1 - Y0) dX, 1 - Y0 = (3/2) sech^2(X/2 + artanh(1/sqrt 3))]",
    "c1": "beta (78 ln(3 - sqrt(3)) - 6 sqrt(3) - 1) / pi^2   [= (10 beta/pi^2) (B1 - 1/2)]",
    "c3_2": "5 beta (2/pi)^(3/2) D / pi,  D = int_0^inf zeta (h - sqrt(zeta) + zeta^(-3/2)/4) dzeta,  "
            "h'' + h - zeta^(-1/2) h^2 = 0, h'(0) = 0, h ~ sqrt(zeta)",
    "c2": "20 beta B2 / pi^3,  B2 = int_0^inf (W2 - X W1) dX (base layer, second order)",
    "c3": "40 beta (B3 + 2/3) / pi^4",
    "c4": "80 beta B4 / pi^5",
    "c5": "160 beta (B5 + 65/14) / pi^6",
    "c6": "320 beta B6 / pi^7",
    "g_surface": "g(0) ~ (5 beta/2) sqrt(2/(pi R)) h(0)",
    "B0": "-(3 - sqrt(3))",
    "B1": "2/5 + (39/5) ln(3 - sqrt(3)) - (3/5) sqrt(3)",
}

#: Powers of 1/Lambda carried in the expansion beyond the leading two terms.
_TALL_ORDERS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)


def tall_layer_expansion(beta: float = BETA_GLASS_BEADS) -> TallLayerExpansion:
    """Tall-layer expansion of Fr(R) for Eq. 18 (see :class:`TallLayerExpansion`).

    Examples
    --------
    >>> round(tall_layer_expansion(0.136).c0, 12)
    0.274448518928
    """
    beta = check.froude_slope("beta", beta)
    surf = surface_layer()
    base = base_layer()
    B, Berr = base.B, base.B_errors
    a = outer_coefficients(4)
    pref = 5.0 * beta / math.pi
    lam = 2.0 / math.pi  # 1/Lambda = (2/pi)/R
    import mpmath as mp  # here, not at import (0.1 s)

    with mp.workdps(30):
        r3 = 3 - mp.sqrt(3)
        c0 = float(5 * mp.mpf(beta) * r3 / mp.pi)
        c1 = float(mp.mpf(beta) * (78 * mp.log(r3) - 6 * mp.sqrt(3) - 1) / mp.pi**2)
    coef: dict[str, float] = {"c0": c0, "c1": c1}
    errs: dict[str, float] = {"c0": 1e-16 * c0, "c1": 1e-16 * abs(c1)}
    coef["c3_2"] = pref * lam**1.5 * surf.D
    errs["c3_2"] = pref * lam**1.5 * surf.absolute_error
    for n in (2, 3, 4, 5, 6):
        outer = -a[(n + 1) // 2] / (n + 1 - 2.5) if n % 2 else 0.0  # -a_j/(2j - 5/2), j = (n+1)/2
        coef[f"c{n}"] = pref * lam**n * (B[n] + outer)
        errs[f"c{n}"] = pref * lam**n * Berr[n]
    names = ("c1", "c3_2", "c2", "c3", "c4", "c5", "c6")
    return TallLayerExpansion(
        beta=beta, c0=coef["c0"], c1=coef["c1"], c3_2=coef["c3_2"], c2=coef["c2"], c3=coef["c3"], c4=coef["c4"],
        c5=coef["c5"], c6=coef["c6"],
        exponents=(1.0, 0.0) + tuple(-o for o in _TALL_ORDERS),
        coefficients=(beta, -c0) + tuple(coef[k] for k in names),
        remainder_order=-7.0, surface_order=-1.5,
        g_surface_coefficient=2.5 * beta * math.sqrt(2.0 / math.pi) * surf.h0,
        closed_forms=frozen_forms(_TALL_FORMS),
        error_estimates=MappingProxyType({k: relative_error(e, coef[k]) for k, e in errs.items()}),
        surface=surf, base=base,
    )


#: The measured bound on the remainder of the full nine-term sum at beta = 0.136: |Fr - sum| <
#: 20 R^-7 (tests/test_asymptotics.py, against the continuation); it scales with beta.
_REMAINDER_CONSTANT = 20.0


def fr_tall(R: float | np.ndarray, beta: float = BETA_GLASS_BEADS,
            n_terms: int | None = None, tol: float = 1e-3) -> float | np.ndarray:
    """Tall-layer approximation of Fr(R) of Eq. 18 (partial sum of :class:`TallLayerExpansion`).

    ``R = H/H_stop`` in ``[1, R_MAX]`` (an expansion for large R: below onset there is no flow to
    expand).  Refused (ValueError) where the partial sum's estimated relative error exceeds
    ``tol`` (default 1e-3): the full sum's remainder is below ``20 (beta/0.136) R^-7`` (measured),
    a shorter sum's is its first omitted term.  ``fr_tall(1.0)`` returned -1.88 (Fr is 0 there);
    the partial sum itself, without the check, is :meth:`TallLayerExpansion.fr`.
    """
    Rv = check.real_array("R", R)
    if np.any((Rv < 1) | (Rv > check.R_MAX)):
        bad = float(Rv[(Rv < 1) | (Rv > check.R_MAX)].ravel()[0])
        raise ValueError(f"R = {bad!r} is outside the valid range [1, {check.R_MAX:g}] of the tall-layer expansion")
    tol = check.in_range("tol", tol, 1e-16, 1.0)
    tall = tall_layer_expansion(beta)
    out = tall.fr(R if np.ndim(R) == 0 else Rv, n_terms)
    n = len(tall.exponents) if n_terms is None else int(n_terms)
    R_arr = np.asarray(Rv, dtype=float)
    if n >= len(tall.exponents):
        remainder = _REMAINDER_CONSTANT * (tall.beta / BETA_GLASS_BEADS) * R_arr ** tall.remainder_order
    else:
        remainder = np.abs(tall.coefficients[n] * R_arr ** tall.exponents[n])
    value = np.asarray(out, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(value > 0, remainder / np.abs(value), np.inf)
    if np.any(rel > tol):
        i = int(np.argmax((rel > tol).ravel()))
        r_bad, e_bad = float(R_arr.ravel()[i]), float(rel.ravel()[i])
        raise ValueError(f"R = {r_bad!r} is outside the range where the tall-layer expansion ({n} terms) is accurate "
                         f"to tol = {tol:g} (estimated relative error {e_bad:.2g}); use froude_curve there")
    return out
