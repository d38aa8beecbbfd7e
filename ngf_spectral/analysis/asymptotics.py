"""Asymptotics of the incline problem: onset, tall layers, profile shape, one Froude function.

The derivations are in ``derivations/03_asymptotics.py``; this module
implements their results and the high-precision evaluation of every constant.

Scaled problem (paper Eq. 18), ``k = 2/(5 beta)``, ``omega = pi/2``::

    g'' + omega^2 R^2 (g - k z^(-1/2) g^2) = 0,  g'(0) = 0,  g(1) = 0,
    Fr = R int_0^1 z g dz                                     (Eq. 20)

Two exact facts organise everything:

* ``g = G/k`` removes beta: ``Fr(R; beta) = beta F(R)`` with F universal, so
  every coefficient below is proportional to beta and every normalised profile
  is independent of it.
* With ``zeta = Lambda z``, ``Lambda = omega R`` and ``h = k Lambda^(1/2) g``,
  Eq. 18 becomes the parameter-free ``h'' + h - zeta^(-1/2) h^2 = 0`` on
  ``[0, Lambda]``: the free-surface inner problem is the whole problem.

Onset (R -> 1+, transcritical): solvability of the second-order problem on
``phi = cos(omega z)`` gives ``g ~ (R - 1) cos(omega z)/(k J3)`` and
``dFr/dR(1) = (2/pi - 4/pi^2)/(k J3)``, ``J3 = int_0^1 z^(-1/2) cos^3(omega z) dz
= (3/2) C(1) + C(sqrt 3)/(2 sqrt 3)`` (Fresnel C); the next coefficient from
the third-order solvability (Fresnel integrals and one quadrature).  For the
dimensional problem with Robin conditions and ``z_top`` the same argument
(with the boundary terms of the H-dependent Robin conditions) gives
:func:`onset_slope`.

Tall layers (R -> infinity): the outer solution is local (Bagnold, Eq. 12),
the base layer ``X = Lambda (1 - z)`` solves ``Y'' = Y^2 - Y`` with the first
integral ``Y'^2 = (1 - Y)^2 (2 Y + 1)/3``, i.e. ``1 - Y = (3/2) sech^2(X/2 + c)``,
``tanh c = 1/sqrt 3``; the surface layer ``zeta = Lambda z`` enters Fr only
once, at ``R^(-3/2)``.  The expansion::

    Fr = beta R - c0 + c1/R + c_{3/2}/R^(3/2) + c2/R^2 + c3/R^3 + ... + c6/R^6 + O(R^-7)

has ``c0 = 5 beta (3 - sqrt 3)/pi`` and ``c1 = beta (78 ln(3 - sqrt 3) - 6 sqrt 3 - 1)/pi^2``
in closed form; ``c_{3/2}`` is set by the surface inner problem and ``c2 .. c6``
by the linear base-layer problems of orders 2-6 (computed spectrally here) and
the outer series.

Units: as in the rest of the toolkit (lengths in d, g in sqrt(G/d)).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from types import MappingProxyType
from typing import TYPE_CHECKING

import mpmath as mp
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.incline import incline_problem, scaled_branch
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, Material, Rheology, make_rheology
from ngf_spectral.solvers.bvp import SteadyState
from ngf_spectral.solvers.continuation import Branch
from ngf_spectral.spectral import chebyshev as cheb

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "OnsetExpansion",
    "onset_expansion",
    "OnsetSlope",
    "onset_slope",
    "onset_slope_jop",
    "SurfaceLayer",
    "surface_layer",
    "BaseLayer",
    "base_layer",
    "TallLayerExpansion",
    "tall_layer_expansion",
    "fr_onset",
    "fr_tall",
    "eq18_branch",
    "beta_eff",
    "universal_froude",
    "surface_shear_rate_limit",
    "bagnold_deviation_prediction",
    "profile_deviation",
    "ProfileDeviation",
    "cosine_profile_deviation",
    "shape_measures",
    "CurvatureChange",
    "curvature_sign_change_R",
    "AsymptoticsComparison",
    "compare_with_numerics",
    "asymptotics_figure",
]

log = logging.getLogger(__name__)

_OMEGA = 0.5 * math.pi
_SQRT3 = math.sqrt(3.0)
#: tanh c = 1/sqrt(3): the base-layer solution is 1 - Y0 = (3/2) sech^2(X/2 + c)
_C_BASE = math.atanh(1.0 / _SQRT3)


def _frozen(d: Mapping[str, str]) -> Mapping[str, str]:
    return MappingProxyType(dict(d))


# =============================================================================
# Onset, R -> 1+
# =============================================================================
@dataclass(frozen=True)
class OnsetExpansion:
    """Weakly nonlinear expansion of Eq. 18 at the bifurcation ``R = 1``.

    With ``eps = R - 1``: ``Fr = slope eps + second eps^2 + O(eps^3)`` and
    ``g(z) = eps amplitude cos(pi z/2) + O(eps^2)``, ``g(0) = amplitude eps +
    amplitude_second eps^2 + O(eps^3)``.

    Attributes
    ----------
    beta : float
    slope : float
        ``dFr/dR`` at ``R = 1``.
    second : float
        Coefficient of ``(R - 1)^2`` in Fr.
    amplitude, amplitude_second : float
        Coefficients of the surface fluidity ``g(0)``.
    J3, M1 : float
        ``int_0^1 z^(-1/2) cos^3(pi z/2) dz`` and ``int_0^1 z cos(pi z/2) dz``.
    profile_rate : float
        ``sup_z |v/v(0) - (1 - sin(pi z/2))| / (R - 1)`` as ``R -> 1``: how fast the
        true normalised velocity leaves the slow-flow cosine profile.
    closed_forms : mapping of str to str
    digits : int
        Working precision (decimal digits) of the mpmath evaluation.
    error_estimate : float
        Largest relative change of the coefficients between ``digits`` and
        ``digits + 10`` (bounded below by double-precision rounding).
    """

    beta: float
    slope: float
    second: float
    amplitude: float
    amplitude_second: float
    J3: float
    M1: float
    profile_rate: float
    closed_forms: Mapping[str, str]
    digits: int
    error_estimate: float
    version: str = __version__

    def fr(self, R: float | np.ndarray) -> float | np.ndarray:
        """Two-term onset approximation of Fr(R)."""
        eps = np.asarray(R, dtype=float) - 1.0
        out = self.slope * eps + self.second * eps**2
        return float(out) if out.ndim == 0 else out


def _fresnel_cos_integral(n: int, x: mp.mpf) -> mp.mpf:
    """``int_0^x s^(-1/2) cos(n omega s) ds = (2/sqrt n) C(sqrt(n x))`` (omega = pi/2)."""
    return 2 / mp.sqrt(n) * mp.fresnelc(mp.sqrt(n * x))


def _fresnel_sin_integral(n: int, x: mp.mpf) -> mp.mpf:
    """``int_0^x s^(-1/2) sin(n omega s) ds = (2/sqrt n) S(sqrt(n x))``."""
    return 2 / mp.sqrt(n) * mp.fresnels(mp.sqrt(n * x))


@lru_cache(maxsize=8)
def _onset_universal(dps: int) -> dict[str, mp.mpf]:
    """Onset constants of Eq. 18 for ``k = 1`` (multiply by ``1/k = 5 beta/2``).

    ``eps = R - 1``; ``g = eps A1 phi + eps^2 (u_p + A2 phi) + ...``, phi = cos(omega z),
    ``u_p`` the particular solution of ``L u = -2 w^2 A1 phi + w^2 A1^2 z^(-1/2) phi^2``
    with ``u(0) = u'(0) = 0`` (variation of parameters; Fresnel integrals).
    """
    with mp.workdps(dps):
        w = mp.pi / 2
        J3 = mp.mpf(3) / 2 * mp.fresnelc(1) + mp.fresnelc(mp.sqrt(3)) / (2 * mp.sqrt(3))
        M1 = 2 / mp.pi - 4 / mp.pi**2
        A1 = 1 / J3

        def Ic(x: mp.mpf) -> mp.mpf:  # int_0^x s^-1/2 cos^3(w s) ds
            return (3 * _fresnel_cos_integral(1, x) + _fresnel_cos_integral(3, x)) / 4

        def Is(x: mp.mpf) -> mp.mpf:  # int_0^x s^-1/2 sin(w s) cos^2(w s) ds
            return (_fresnel_sin_integral(1, x) + _fresnel_sin_integral(3, x)) / 4

        def up(x: mp.mpf) -> mp.mpf:
            P = (mp.sin(w * x) * Ic(x) - mp.cos(w * x) * Is(x)) / w
            return -w * A1 * x * mp.sin(w * x) + w**2 * A1**2 * P

        # integrals with z = t^2 (removes the z^-1/2 singularity)
        I_phi = mp.quad(lambda t: 2 * t * mp.cos(w * t * t) * up(t * t), [0, 1])
        I_rho = mp.quad(lambda t: 2 * mp.cos(w * t * t) ** 2 * up(t * t), [0, 1])
        I_x = mp.quad(lambda t: 2 * t**3 * up(t * t), [0, 1])
        A2 = 2 * I_phi - 2 * A1 * I_rho - mp.mpf(3) / 2 * A1
        s1 = A1 * M1
        s2 = s1 + I_x + A2 * M1
        # first-order departure of the normalised velocity from 1 - sin(w z):
        # delta1(z) = (V_u(z) - (1 - sin w z) V_u(0)) / (A1 V_phi(0)), V_f(z) = int_z^1 f
        Vu0 = mp.quad(lambda t: 2 * t * up(t * t), [0, 1])
        Vphi0 = 2 / mp.pi

        def delta1(z: mp.mpf) -> mp.mpf:
            Vu = mp.quad(up, [z, 1])
            return (Vu - (1 - mp.sin(w * z)) * Vu0) / (A1 * Vphi0)

        zstar = mp.findroot(lambda z: -up(z) + w * mp.cos(w * z) * Vu0, mp.mpf("0.34"))
        rate = abs(delta1(zstar))
        return {"J3": J3, "M1": M1, "A1": A1, "A2": A2, "s1": s1, "s2": s2, "rate": rate,
                "zstar": zstar}


_ONSET_FORMS = {
    "slope": "dFr/dR(1) = (5 beta/2) (2/pi - 4/pi^2) / J3,  "
             "J3 = int_0^1 z^(-1/2) cos^3(pi z/2) dz = (3/2) C(1) + C(sqrt(3))/(2 sqrt(3))  "
             "[Fresnel C(x) = int_0^x cos(pi t^2/2) dt]",
    "amplitude": "g(z) ~ (5 beta/2) (R - 1) cos(pi z/2) / J3",
    "second": "s2 = s1 + int_0^1 z u_p dz + A2 M1,  A2 = 2 int phi u_p - 2 A1 int z^(-1/2) phi^2 u_p "
              "- (3/2) A1,  u_p = -(pi/2) A1 z sin(pi z/2) + (pi/2) A1^2 [sin(pi z/2) Ic(z) - "
              "cos(pi z/2) Is(z)] (k = 1 units; Ic, Is Fresnel), M1 = 2/pi - 4/pi^2",
    "profile_rate": "sup_z |delta1(z)|, delta1 = (V_u(z) - (1 - sin(pi z/2)) V_u(0)) / (A1 V_phi(0))",
}


def onset_expansion(beta: float = BETA_GLASS_BEADS, *, digits: int = 30) -> OnsetExpansion:
    """Onset coefficients of the scaled consistent problem (Eq. 18) at ``R = 1``.

    Parameters
    ----------
    beta : float
        Froude slope of Eq. 18 (> 0).  Every coefficient is proportional to it.
    digits : int
        mpmath working precision (20 to 60).

    Returns
    -------
    OnsetExpansion

    Examples
    --------
    >>> round(onset_expansion(0.136).slope, 12)
    0.062299090835
    """
    beta = check.positive("beta", beta)
    digits = check.integer("digits", digits, 20, 60)
    lo, hi = _onset_universal(digits), _onset_universal(digits + 10)
    keys = ("A1", "A2", "s1", "s2", "rate")
    err = max(float(abs(lo[q] - hi[q]) / abs(hi[q])) for q in keys)
    K = 2.5 * beta
    return OnsetExpansion(
        beta=beta, slope=K * float(hi["s1"]), second=K * float(hi["s2"]), amplitude=K * float(hi["A1"]),
        amplitude_second=K * float(hi["A2"]), J3=float(hi["J3"]), M1=float(hi["M1"]),
        profile_rate=float(hi["rate"]), closed_forms=_frozen(_ONSET_FORMS), digits=digits,
        error_estimate=float(max(err, 2.0 * np.finfo(float).eps)),
    )


def fr_onset(R: float | np.ndarray, beta: float = BETA_GLASS_BEADS) -> float | np.ndarray:
    """``Fr ~ s1 (R - 1) + s2 (R - 1)^2`` of Eq. 18 near onset (see :func:`onset_expansion`)."""
    return onset_expansion(beta).fr(R)


# -- the dimensional problem, any Robin BCs and z_top ------------------------------
@dataclass(frozen=True)
class OnsetSlope:
    """Onset of a dimensional layer ``g'' + a g - b g^2/sqrt(z + z_top) = 0`` as H passes H_stop.

    The Robin lengths are fixed (in d) while H varies.  With ``x = z/H`` the
    critical mode is ``phi(x) = cos(omega x - delta)`` (maximum 1), ``omega =
    sqrt(a) H_stop = pi - arctan(ell_s sqrt a) - arctan(ell_b sqrt a)``,
    ``delta = pi/2 - arctan(ell_s sqrt a)``, and ``g ~ amplitude (H/H_stop - 1) phi``.

    Attributes
    ----------
    hstop_over_d : float
        ``H_stop/d`` in closed form (``omega / sqrt a``).
    omega, delta : float
    slope_R : float
        ``dFr/d(H/H_stop)`` at onset (``Fr = mu int_0^H z g dz / H^(3/2)``, Eq. 20).
    slope_H : float
        ``dFr/d(H/d)`` at onset (``slope_R / H_stop``).
    amplitude : float
        Coefficient of ``(H/H_stop - 1) phi`` in g (units sqrt(G/d)).
    mu : float
        Friction ``tan theta`` multiplying the velocity (1 for a bare problem).
    z_top : float
    surface, base : str
    second_R : float or None
        Coefficient of ``(H/H_stop - 1)^2`` in Fr when the problem maps exactly
        onto Eq. 18 (paper BCs, ``z_top = 0``), else None.
    beta_eff : float or None
        The effective Froude slope of that map, else None.
    closed_form : str
    digits : int
    error_estimate : float
        Relative change between ``digits`` and ``digits + 10``.
    """

    hstop_over_d: float
    omega: float
    delta: float
    slope_R: float
    slope_H: float
    amplitude: float
    mu: float
    z_top: float
    surface: str
    base: str
    second_R: float | None
    beta_eff: float | None
    closed_form: str
    digits: int
    error_estimate: float
    version: str = __version__


def _atan_ell(ell: float, sa: mp.mpf) -> mp.mpf:
    return mp.pi / 2 if math.isinf(ell) else mp.atan(mp.mpf(ell) * sa)


def _onset_dimensional(a: float, b: float, z_top: float, ell_s: float, ell_b: float,
                       dps: int) -> tuple[mp.mpf, ...]:
    """``(H_c, omega, delta, A, M)`` with ``g ~ A eps phi``, ``Fr/mu ~ sqrt(H_c) A M eps``.

    Solvability on [0, 1] with H-dependent Robin conditions (Lagrange identity):
    ``A = [2 q int phi^2 + phi(1) phi'(1) - phi(0) phi'(0)] / (b H_c^2 int phi^3 (H_c x + z_top)^(-1/2))``,
    ``q = a H_c^2 = omega^2``.
    """
    with mp.workdps(dps):
        sa = mp.sqrt(mp.mpf(a))
        at_s, at_b = _atan_ell(ell_s, sa), _atan_ell(ell_b, sa)
        om = mp.pi - at_s - at_b
        dl = mp.pi / 2 - at_s
        Hc = om / sa

        def phi(x: mp.mpf) -> mp.mpf:
            return mp.cos(om * x - dl)

        def dphi(x: mp.mpf) -> mp.mpf:
            return -om * mp.sin(om * x - dl)

        I2 = mp.quad(lambda x: phi(x) ** 2, [0, 1])
        zt = mp.mpf(z_top)
        if zt == 0:
            I3 = mp.quad(lambda t: 2 * phi(t * t) ** 3, [0, 1]) / mp.sqrt(Hc)
        else:
            brk = sorted({mp.mpf(0), min(mp.sqrt(zt / Hc), mp.mpf("0.5")), mp.mpf(1)})
            I3 = mp.quad(lambda t: 2 * t * phi(t * t) ** 3 / mp.sqrt(Hc * t * t + zt), brk)
        A = (2 * om**2 * I2 + phi(1) * dphi(1) - phi(0) * dphi(0)) / (mp.mpf(b) * Hc**2 * I3)
        M = mp.quad(lambda x: x * phi(x), [0, 1])
        return Hc, om, dl, A, M


def onset_slope(problem: FluidityProblem, mu: float = 1.0, *, digits: int = 25) -> OnsetSlope:
    """Onset slope of Fr against H/H_stop for a dimensional problem family in H.

    Parameters
    ----------
    problem : FluidityProblem
        Gives ``a > 0``, ``b > 0``, ``z_top`` and the Robin conditions (their
        lengths fixed in d); ``problem.H`` is ignored.
    mu : float
        ``tan theta``: Fr is ``mu int_0^H z g dz / H^(3/2)`` (Eq. 20).
    digits : int
        mpmath precision (15 to 60).

    Raises
    ------
    ValueError
        ``a <= 0`` or ``b <= 0`` (no flowing branch), or Neumann at both ends
        (``H_stop = 0``: every layer flows).
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    mu = check.positive("mu", mu)
    digits = check.integer("digits", digits, 15, 60)
    if not problem.a > 0:
        raise ValueError(f"a = {problem.a!r} is outside the valid range (0, inf): g = 0 is stable at every H")
    if not problem.b > 0:
        raise ValueError(f"b = {problem.b!r} is outside the valid range (0, inf)")
    ls, lb = problem.surface.ell, problem.base.ell
    if math.isinf(ls) and math.isinf(lb):
        raise ValueError("surface = base = neumann: H_stop = 0 (every layer flows); no onset to expand")
    lo = _onset_dimensional(problem.a, problem.b, problem.z_top, ls, lb, digits)
    hi = _onset_dimensional(problem.a, problem.b, problem.z_top, ls, lb, digits + 10)
    Hc, om, dl, A, M = hi
    slope = float(mu * mp.sqrt(Hc) * A * M)
    slope_lo = float(mu * mp.sqrt(lo[0]) * lo[3] * lo[4])
    err = float(max(abs(slope - slope_lo) / abs(slope), 2.0 * np.finfo(float).eps))
    second = beff = None
    if problem.paper_bcs and problem.z_top == 0.0:
        beff = _beta_eff_ab(problem.a, problem.b, mu)
        second = beff / BETA_GLASS_BEADS * onset_expansion(BETA_GLASS_BEADS).second
    form = ("dFr/dR = mu sqrt(H_c) A int_0^1 x phi dx,  A = [2 omega^2 int phi^2 + phi(1) phi'(1) - "
            "phi(0) phi'(0)] / (b H_c^2 int_0^1 phi^3 (H_c x + z_top)^(-1/2) dx),  phi = cos(omega x - delta), "
            "omega = sqrt(a) H_c = pi - arctan(ell_s sqrt a) - arctan(ell_b sqrt a), "
            "delta = pi/2 - arctan(ell_s sqrt a)")
    return OnsetSlope(
        hstop_over_d=float(Hc), omega=float(om), delta=float(dl), slope_R=slope, slope_H=slope / float(Hc),
        amplitude=float(A), mu=mu, z_top=problem.z_top, surface=problem.surface.name, base=problem.base.name,
        second_R=second, beta_eff=beff, closed_form=form, digits=digits, error_estimate=err,
    )


def onset_slope_jop(
    material: Material,
    theta_deg: float,
    z_top: float = 0.0,
    *,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    rheology: str | Rheology = "jop",
    beta: float | None = None,
    B: float | None = None,
) -> OnsetSlope:
    """:func:`onset_slope` of the incline at ``theta_deg`` (Jop by default; any rheology).

    ``z_top = 0`` (the exact problem) is the default here, unlike the solvers.
    """
    rh = rheology if isinstance(rheology, Rheology) else make_rheology(rheology, material, beta=beta, B=B)
    problem = incline_problem(rh, theta_deg, 1.0, z_top=z_top, surface=parse_bc(surface), base=parse_bc(base))
    return onset_slope(problem, math.tan(math.radians(float(theta_deg))))


# =============================================================================
# Tall layers, R -> infinity
# =============================================================================
def _outer_coefficients(n: int) -> list[float]:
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


@dataclass(frozen=True)
class SurfaceLayer:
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
        Largest change of h0, D against a solve with smaller L and N.
    zeta, h : ndarray
        The solution at the collocation points.
    """

    h0: float
    D: float
    L: float
    N: int
    error_estimate: float
    zeta: np.ndarray = field(repr=False)
    h: np.ndarray = field(repr=False)
    version: str = __version__


def _solve_surface(L: float, n: int) -> tuple[float, float, np.ndarray, np.ndarray, float]:
    """Newton on ``h_s = 2 s w``, ``w_s = 2 h^2 - 2 s h`` (``zeta = s^2``, ``w = dh/dzeta``)."""
    S = math.sqrt(L)
    s = cheb.cheb_points(n, 0.0, S)
    Dm = cheb.diff_matrix(n, 0.0, S)
    a = _outer_coefficients(40)
    terms = [a[m] * L ** (0.5 - 2 * m) for m in range(len(a))]
    m_opt = int(np.argmin(np.abs(terms)))
    hL = float(sum(terms[:m_opt]))
    h = np.sqrt(s**2 + 0.45)
    w = np.zeros_like(h)
    w[1:] = (Dm @ h)[1:] / (2 * s[1:])
    last = math.inf
    for _ in range(40):
        F = np.concatenate([Dm @ h - 2 * s * w, Dm @ w - 2 * h**2 + 2 * s * h])
        J = np.block([[Dm, -2 * np.diag(s)], [np.diag(-4 * h + 2 * s), Dm]])
        J[n, :] = 0.0
        J[n, n] = 1.0
        F[n] = h[n] - hL
        J[n + 1, :] = 0.0
        J[n + 1, n + 1] = 1.0
        F[n + 1] = w[0]
        d = np.linalg.solve(J, -F)
        h += d[: n + 1]
        w += d[n + 1 :]
        step = float(np.max(np.abs(d)))
        if step < 1e-14 or (step > 0.5 * last and step < 1e-11):
            break
        last = step
    if not (np.all(h > 0) and step < 1e-9):
        raise ConvergenceError(f"surface inner problem: Newton did not converge at N = {n} (last step {step:.2e})",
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
    return SurfaceLayer(h0=h0, D=D, L=L, N=n, error_estimate=err, zeta=zeta, h=h)


@dataclass(frozen=True)
class BaseLayer:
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
        Per ``B_n``: change against a solve on a longer domain with higher N.
    X, W : ndarray
        The grid and the corrections ``W_0 .. W_order`` (rows).
    """

    B: tuple[float, ...]
    X_max: float
    N: int
    error_estimate: tuple[float, ...]
    X: np.ndarray = field(repr=False)
    W: np.ndarray = field(repr=False)
    version: str = __version__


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


def _solve_base(order: int, X_max: float, n: int) -> tuple[list[float], np.ndarray, np.ndarray]:
    X = cheb.cheb_points(n, 0.0, X_max)
    D2 = cheb.diff_matrices(n, 0.0, X_max, 2)[1]
    wq = cheb.clenshaw_curtis_weights(n, 0.0, X_max)
    a = _outer_coefficients(order + 2)
    mco = [_binom(-0.5, p) * (-1) ** p for p in range(order + 1)]  # (1 - x)^(-1/2)
    W0 = -1.5 / np.cosh(X / 2 + _C_BASE) ** 2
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
    return BaseLayer(B=tuple(B), X_max=X_max, N=n, error_estimate=err, X=X, W=W)


@dataclass(frozen=True)
class TallLayerExpansion:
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
        Absolute error of each coefficient.
    surface : SurfaceLayer
    base : BaseLayer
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

    def fr(self, R: float | np.ndarray, n_terms: int | None = None) -> float | np.ndarray:
        """Partial sum of the first ``n_terms`` terms (all nine by default)."""
        Rv = np.asarray(R, dtype=float)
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
    beta = check.positive("beta", beta)
    surf = surface_layer()
    base = base_layer()
    B, Berr = base.B, base.error_estimate
    a = _outer_coefficients(4)
    pref = 5.0 * beta / math.pi
    lam = 2.0 / math.pi  # 1/Lambda = (2/pi)/R
    with mp.workdps(30):
        r3 = 3 - mp.sqrt(3)
        c0 = float(5 * mp.mpf(beta) * r3 / mp.pi)
        c1 = float(mp.mpf(beta) * (78 * mp.log(r3) - 6 * mp.sqrt(3) - 1) / mp.pi**2)
    coef: dict[str, float] = {"c0": c0, "c1": c1}
    errs: dict[str, float] = {"c0": 1e-16 * c0, "c1": 1e-16 * abs(c1)}
    coef["c3_2"] = pref * lam**1.5 * surf.D
    errs["c3_2"] = pref * lam**1.5 * surf.error_estimate
    for n in (2, 3, 4, 5, 6):
        outer = -a[(n + 1) // 2] / (n + 1 - 2.5) if n % 2 else 0.0  # -a_j/(2j - 5/2), j = (n+1)/2
        coef[f"c{n}"] = pref * lam**n * (B[n] + outer)
        errs[f"c{n}"] = pref * lam**n * Berr[n]
    names = ("c1", "c3_2", "c2", "c3", "c4", "c5", "c6")
    return TallLayerExpansion(
        beta=beta, **coef,
        exponents=(1.0, 0.0) + tuple(-o for o in _TALL_ORDERS),
        coefficients=(beta, -c0) + tuple(coef[k] for k in names),
        remainder_order=-7.0, surface_order=-1.5,
        g_surface_coefficient=2.5 * beta * math.sqrt(2.0 / math.pi) * surf.h0,
        closed_forms=_frozen(_TALL_FORMS), error_estimates=MappingProxyType(errs),
        surface=surf, base=base,
    )


def fr_tall(R: float | np.ndarray, beta: float = BETA_GLASS_BEADS,
            n_terms: int | None = None) -> float | np.ndarray:
    """Tall-layer approximation of Fr(R) of Eq. 18 (partial sum of :class:`TallLayerExpansion`)."""
    return tall_layer_expansion(beta).fr(R, n_terms)


# =============================================================================
# One universal Froude function (z_top = 0)
# =============================================================================
def _beta_eff_ab(a: float, b: float, mu: float) -> float:
    return 0.2 * math.pi * mu * math.sqrt(a) / b


def beta_eff(rheology: Rheology, theta_deg: float | np.ndarray) -> float | np.ndarray:
    """Effective Froude slope mapping the incline (``z_top = 0``, paper BCs) onto Eq. 18.

    With ``x = z/H``, ``H = R H_stop`` and ``g = (a/b) sqrt(H) G`` the steady
    problem becomes ``G'' + (pi^2/4) R^2 (G - x^(-1/2) G^2) = 0`` for *every*
    rheology of the unified form, so that
    ``Fr(theta, H) = (beta_eff/beta) Fr_Eq18(H/H_stop; beta)`` with

    ``beta_eff = (pi/5) mu sqrt(a)/b = (2/5) I_loc(mu) sqrt(phi cos theta) H_stop/d``

    (the tall-layer slope of the Bagnold flow).  The consistent rheology with
    exact B has ``beta_eff = beta`` at every angle; the Jop rheology has
    ``(pi A/5) (sqrt(Delta mu)/b) sqrt(phi cos theta) sqrt((mu - mu_s)/(mu2 - mu))``.

    Parameters
    ----------
    rheology : Rheology
    theta_deg : float or array
        Angles strictly inside the flowing range ``(theta_1, theta_2)``.
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    th = np.atleast_1d(np.asarray(theta_deg, dtype=float))
    lo, hi = rheology.theta_range_deg
    out = np.empty_like(th)
    for i, t in enumerate(th):
        if not lo < t < hi:
            raise ValueError(f"theta_deg = {t!r} is outside the valid range ({lo:.6g}, {hi:.6g}) "
                             f"of the {rheology.name} rheology")
        a, b = rheology.steady_coefficients(float(t))
        out[i] = _beta_eff_ab(a, b, math.tan(math.radians(float(t))))
    return float(out[0]) if np.ndim(theta_deg) == 0 else out


_BRANCHES: dict[tuple[float, float], list[Branch]] = {}


def eq18_branch(R_max: float = 1.0e3, beta: float = BETA_GLASS_BEADS, tol: float = 1e-10) -> Branch:
    """A flowing branch of Eq. 18 from R = 1 to at least ``R_max``, computed once and reused.

    Branches are kept per ``(beta, tol)``; a call is served by the shortest
    stored branch that reaches ``R_max`` (so one branch to 1e4 serves every
    later request).  The branch is shared: do not modify it.
    """
    R_max = check.in_range("R_max", R_max, 1.0, 1e5, lo_open=True)
    beta = check.positive("beta", beta)
    tol = check.tolerance("tol", tol)
    stored = _BRANCHES.setdefault((beta, tol), [])
    reach = [b for b in stored if b.points[-1].parameter >= R_max * (1 - 1e-12)]
    if reach:
        return min(reach, key=lambda b: b.points[-1].parameter)
    log.debug("computing the Eq. 18 branch to R = %g (beta = %g, tol = %g)", R_max, beta, tol)
    br = scaled_branch(R_max, beta, tol)
    stored.append(br)
    return br


def _branch_for(R_max: float, beta: float, branch: Branch | None) -> Branch:
    if branch is not None:
        if branch.points[-1].parameter < R_max * (1 - 1e-12):
            raise ValueError(f"branch ends at R = {branch.points[-1].parameter:g} < R = {R_max:g}")
        return branch
    stored = [b for b in _BRANCHES.get((beta, 1e-10), []) if b.points[-1].parameter >= R_max * (1 - 1e-12)]
    if stored:
        return min(stored, key=lambda b: b.points[-1].parameter)
    top = next((r for r in (10.0, 1e2, 1e3, 1e4, 1e5) if r >= R_max), None)
    if top is None:
        raise ValueError(f"R = {R_max!r} is outside the valid range [1, 1e5]")
    return eq18_branch(top, beta)


def universal_froude(rheology: Rheology, theta_deg: float, H_over_d: float | np.ndarray,
                     *, branch: Branch | None = None) -> float | np.ndarray:
    """``(beta_eff/beta) Fr_Eq18(H/H_stop)``: the incline's Fr at ``z_top = 0`` from the universal curve."""
    Hs = np.atleast_1d(np.asarray(H_over_d, dtype=float))
    hs = float(rheology.hstop(theta_deg))
    R = Hs / hs
    beta = BETA_GLASS_BEADS
    br = _branch_for(float(np.max(R)), beta, branch)
    fr18 = np.array([0.0 if r <= 1.0 else r * br.solve_at(float(r)).first_moment() for r in R])
    out = beta_eff(rheology, theta_deg) / beta * fr18
    return float(out[0]) if np.ndim(H_over_d) == 0 else out


def surface_shear_rate_limit(rheology: Rheology, theta_deg: float) -> float:
    """Surface shear rate ``mu g(0)`` of a tall layer (``H -> inf``, ``z_top = 0``), in sqrt(G/d).

    ``mu a^(3/4) h0 / b`` with h0 of :func:`surface_layer`: finite and independent
    of H, whereas the Bagnold profile has zero shear rate at the surface.
    """
    a, b = rheology.steady_coefficients(theta_deg)
    mu = math.tan(math.radians(float(theta_deg)))
    return mu * a**0.75 * surface_layer().h0 / b


# =============================================================================
# Profile shape: slow-flow cosine, Bagnold, curvature
# =============================================================================
def _normalised_velocity(st: SteadyState) -> tuple[np.ndarray, Callable[[float], float]]:
    V = st.integral_to_base()
    V0 = float(V[0])

    def at(z: float) -> float:
        return float(st.mesh.evaluate(V, np.array([z]))[0]) / V0

    return V / V0, at


def _sup_deviation(st: SteadyState, ref: Callable[[np.ndarray], np.ndarray]) -> tuple[float, float]:
    """``sup_z |v(z)/v(0) - ref(z/H)|`` (nodes, then refined between neighbours)."""
    v, at = _normalised_velocity(st)
    H = st.problem.H
    x = st.z / H
    dev = np.abs(v - ref(x))
    i = int(np.argmax(dev))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]
    res = minimize_scalar(lambda t: -abs(at(t * H) - float(ref(np.array([t]))[0])), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-12})
    best = max(float(dev[i]), float(-res.fun))
    return best, float(res.x if -res.fun >= dev[i] else x[i])


def _bagnold(x: np.ndarray) -> np.ndarray:
    return 1.0 - np.asarray(x) ** 1.5


def _cosine(x: np.ndarray) -> np.ndarray:
    return 1.0 - np.sin(_OMEGA * np.asarray(x))


def profile_deviation(state: SteadyState, reference: str = "bagnold") -> float:
    """``sup_z |v(z)/v(0) - u_ref(z/H)|`` of a steady state (Eq. 18 or dimensional, no slip).

    Parameters
    ----------
    state : SteadyState
    reference : {"bagnold", "cosine"}
        ``1 - (z/H)^(3/2)`` (Eq. 12) or ``1 - sin(pi z/2H)`` (slow flows).
    """
    refs = {"bagnold": _bagnold, "cosine": _cosine}
    if reference not in refs:
        raise ValueError(f"reference = {reference!r} is not one of bagnold, cosine")
    return _sup_deviation(state, refs[reference])[0]


def bagnold_deviation_prediction(R: float) -> float:
    """Predicted ``sup |v/v(0) - (1 - (z/H)^(3/2))|`` of Eq. 18 (and of any z_top = 0 incline).

    Composite of the outer (Bagnold) velocity and the base-layer deficit
    ``Phi(X) = int_0^X (1 - Y0) = 3 (tanh(X/2 + c) - 1/sqrt 3)``:
    ``dev(X) = (3/(2 Lambda)) [m0 (1 - (1 - X/Lambda)^(3/2)) - Phi(X)] / (1 - 3 m0/(2 Lambda))``,
    ``m0 = 3 - sqrt 3``.  Leading order ``3 (3 - sqrt 3)/(pi R)``; error
    ``O(log R / R^2)``.
    """
    R = check.in_range("R", R, 2.0, math.inf)
    L = _OMEGA * R
    m0 = 3.0 - _SQRT3

    def dev(X: float) -> float:
        Phi = 3.0 * (math.tanh(0.5 * X + _C_BASE) - 1.0 / _SQRT3)
        return abs(1.5 / L * (m0 * (1.0 - (1.0 - X / L) ** 1.5) - Phi) / (1.0 - 1.5 * m0 / L))

    Xs = np.linspace(0.0, min(L, 80.0), 4001)
    vals = np.array([dev(X) for X in Xs])
    i = int(np.argmax(vals))
    res = minimize_scalar(lambda X: -dev(X), bounds=(Xs[max(i - 1, 0)], Xs[min(i + 1, Xs.size - 1)]),
                          method="bounded", options={"xatol": 1e-12})
    return max(float(vals[i]), float(-res.fun))


@dataclass(frozen=True)
class ProfileDeviation:
    """How the normalised velocity ``v/v(0)`` of Eq. 18 departs from the two limits.

    Attributes
    ----------
    R : ndarray
    cosine : ndarray
        ``sup |v/v(0) - (1 - sin(pi z/2H))|`` (slow-flow profile; paper Sec. 4).
    bagnold : ndarray
        ``sup |v/v(0) - (1 - (z/H)^(3/2))|`` (Eq. 12).
    cosine_onset_rate : float
        Predicted ``cosine/(R - 1)`` as ``R -> 1`` (weakly nonlinear theory).
    cosine_tall_limit : float
        ``sup |sin(pi x/2) - x^(3/2)|``: the ``R -> inf`` limit of ``cosine``.
    bagnold_prediction : ndarray
        :func:`bagnold_deviation_prediction` (nan for R < 2).
    N : ndarray of int
    error_estimate : ndarray
        Relative error estimates of the underlying solutions.
    """

    R: np.ndarray
    cosine: np.ndarray
    bagnold: np.ndarray
    cosine_onset_rate: float
    cosine_tall_limit: float
    bagnold_prediction: np.ndarray
    N: np.ndarray
    error_estimate: np.ndarray
    version: str = __version__


def _sin_minus_bagnold_sup() -> float:
    res = minimize_scalar(lambda x: -(math.sin(_OMEGA * x) - x**1.5), bounds=(0.0, 1.0), method="bounded",
                          options={"xatol": 1e-13})
    return float(-res.fun)


def cosine_profile_deviation(R: float | np.ndarray | list[float], *, beta: float = BETA_GLASS_BEADS,
                             branch: Branch | None = None) -> ProfileDeviation:
    """Departure of the Eq. 18 profiles from the cosine (slow) and Bagnold (tall) shapes.

    Parameters
    ----------
    R : array_like
        Values of ``H/H_stop > 1`` (up to 1e5).
    beta : float
        Irrelevant for normalised profiles (kept to choose the cached branch).
    branch : Branch, optional
        A branch of Eq. 18 reaching ``max(R)`` (default: the cached :func:`eq18_branch`).
    """
    Rv = np.atleast_1d(np.asarray(R, dtype=float))
    if Rv.ndim != 1 or Rv.size == 0 or not np.all(np.isfinite(Rv)) or np.any(Rv <= 1.0):
        raise ValueError(f"R = {R!r} is outside the valid range (1, 1e5]")
    br = _branch_for(float(np.max(Rv)), beta, branch)
    cos_dev, bag_dev, pred = np.empty_like(Rv), np.empty_like(Rv), np.full_like(Rv, np.nan)
    N = np.zeros(Rv.size, dtype=int)
    err = np.empty_like(Rv)
    for i, r in enumerate(Rv):
        st = br.solve_at(float(r))
        cos_dev[i] = _sup_deviation(st, _cosine)[0]
        bag_dev[i] = _sup_deviation(st, _bagnold)[0]
        if r >= 2.0:
            pred[i] = bagnold_deviation_prediction(float(r))
        N[i], err[i] = st.N, st.error_estimate
    return ProfileDeviation(R=Rv, cosine=cos_dev, bagnold=bag_dev,
                            cosine_onset_rate=onset_expansion(beta).profile_rate,
                            cosine_tall_limit=_sin_minus_bagnold_sup(), bagnold_prediction=pred,
                            N=N, error_estimate=err)


def shape_measures(state: SteadyState) -> tuple[float, float]:
    """Two signed curvature measures of the normalised profile ``u(x) = v(xH)/v(0)``.

    * ``chord``: ``int_0^1 (u - (1 - x)) dx = <v>/v_s - 1/2 = int x g / int g - 1/2``
      (> 0 concave down as in Bagnold, < 0 concave up as the cosine; -> 1/2 - 2/pi
      at onset, 1/10 for Bagnold);
    * ``quadratic``: the least-squares coefficient c of ``u - (1 - x) ~ c x (1 - x)``.

    (The mean of ``v''`` is useless: it equals ``mu g(0)/H > 0`` for every profile.)
    """
    H = state.problem.H
    g = state.g
    chord = state.first_moment() / (H * state.integral(g)) - 0.5
    u, _ = _normalised_velocity(state)
    x = state.z / H
    wts = x * (1 - x)
    quad = state.integral((u - (1 - x)) * wts) / state.integral(wts * wts)
    return float(chord), float(quad)


@dataclass(frozen=True)
class CurvatureChange:
    """Where the normalised Eq. 18 profile turns from concave up to concave down.

    Attributes
    ----------
    R_chord : float
        Root of the ``chord`` measure of :func:`shape_measures` (``<v> = v_s/2``).
    R_quadratic : float
        Root of the ``quadratic`` measure.
    xtol : float
        Root-finding tolerance in R.
    N : int
        Resolution of the solution at ``R_chord``.
    error_estimate : float
        ``xtol`` plus the effect of the solutions' error on the roots.
    """

    R_chord: float
    R_quadratic: float
    xtol: float
    N: int
    error_estimate: float
    version: str = __version__


def curvature_sign_change_R(*, beta: float = BETA_GLASS_BEADS, branch: Branch | None = None,
                            xtol: float = 1e-10) -> CurvatureChange:
    """Locate the sign changes of :func:`shape_measures` along the Eq. 18 branch (brentq in ``[1.05, 20]``)."""
    xtol = check.in_range("xtol", xtol, 1e-13, 1e-2)
    br = _branch_for(20.0, beta, branch)
    cache: dict[float, SteadyState] = {}

    def st(r: float) -> SteadyState:
        if r not in cache:
            cache[r] = br.solve_at(r, 1e-12)
        return cache[r]

    roots = []
    for k in range(2):
        roots.append(brentq(lambda r, k=k: shape_measures(st(r))[k], 1.05, 20.0, xtol=xtol))
    s = st(roots[0])
    # d(measure)/dR at the root converts the solution error into an error in R
    h = 1e-4
    slope = (shape_measures(br.solve_at(roots[0] + h, 1e-12))[0] - shape_measures(br.solve_at(roots[0] - h, 1e-12))[0]) / (2 * h)
    err = xtol + s.error_estimate / max(abs(slope), 1e-300)
    return CurvatureChange(R_chord=float(roots[0]), R_quadratic=float(roots[1]), xtol=xtol, N=s.N,
                           error_estimate=float(err))


# =============================================================================
# Numerics against asymptotics, and the figure
# =============================================================================
@dataclass(frozen=True)
class AsymptoticsComparison:
    """Continuation of Eq. 18 against the onset and tall-layer expansions.

    Attributes
    ----------
    beta : float
    R_onset, Fr_onset : ndarray
        Numerical ``Fr`` near onset (``R - 1`` small).
    R_tall, Fr_tall : ndarray
        Numerical ``Fr`` for tall layers.
    remainders : ndarray
        Shape ``(9, len(R_tall))``: ``Fr - (partial sum of j + 1 terms)`` of the
        tall-layer expansion.
    onset : OnsetExpansion
    tall : TallLayerExpansion
    deviation : ProfileDeviation
    curvature : CurvatureChange
    R_shape, shape : ndarray
        Samples of :func:`shape_measures` (columns chord, quadratic) against R.
    error_estimate : ndarray
        Absolute error estimates of ``Fr_tall``.
    """

    beta: float
    R_onset: np.ndarray
    Fr_onset: np.ndarray
    R_tall: np.ndarray
    Fr_tall: np.ndarray
    remainders: np.ndarray
    onset: OnsetExpansion
    tall: TallLayerExpansion
    deviation: ProfileDeviation
    curvature: CurvatureChange
    R_shape: np.ndarray
    shape: np.ndarray
    error_estimate: np.ndarray
    version: str = __version__


def compare_with_numerics(beta: float = BETA_GLASS_BEADS, *, R_max: float = 1e4,
                          branch: Branch | None = None) -> AsymptoticsComparison:
    """Evaluate the Eq. 18 branch at onset and tall-layer points and the expansions there."""
    beta = check.positive("beta", beta)
    R_max = check.in_range("R_max", R_max, 20.0, 1e5)
    br = _branch_for(R_max, beta, branch)
    R_on = 1.0 + np.geomspace(1e-4, 0.3, 12)
    R_tall = np.geomspace(5.0, R_max, 25)
    fr_on = np.array([r * br.solve_at(float(r), 1e-12).first_moment() for r in R_on])
    fr_t, err = np.empty_like(R_tall), np.empty_like(R_tall)
    for i, r in enumerate(R_tall):
        s = br.solve_at(float(r), 1e-12)
        fr_t[i] = r * s.first_moment()
        err[i] = abs(fr_t[i]) * max(s.error_estimate, 1e-15)
    tall = tall_layer_expansion(beta)
    rem = np.array([fr_t - tall.fr(R_tall, j + 1) for j in range(len(tall.exponents))])
    R_dev = np.array([1.01, 1.1, 1.5, 2, 3, 5, 10, 20, 50, 100, 300, 1000, 3000, 1e4])
    dev = cosine_profile_deviation(R_dev[R_dev <= R_max], beta=beta, branch=br)
    R_shape = np.geomspace(1.02, 20.0, 30)
    shape = np.array([shape_measures(br.solve_at(float(r))) for r in R_shape])
    return AsymptoticsComparison(beta=beta, R_onset=R_on, Fr_onset=fr_on, R_tall=R_tall, Fr_tall=fr_t,
                                 remainders=rem, onset=onset_expansion(beta), tall=tall, deviation=dev,
                                 curvature=curvature_sign_change_R(beta=beta, branch=br), R_shape=R_shape,
                                 shape=shape, error_estimate=err)


def asymptotics_figure(cmp: AsymptoticsComparison) -> Figure:
    """Four panels: onset, tall-layer remainders, profile deviations, the measured curvature change.

    Takes an :class:`AsymptoticsComparison` and returns a matplotlib Figure
    (Agg backend; nothing is written to disk).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8.5), layout="constrained")
    ax = fig.subplots(2, 2)
    on, tall = cmp.onset, cmp.tall
    eps = cmp.R_onset - 1
    a = ax[0, 0]
    a.plot(eps, cmp.Fr_onset / eps, "o", label="continuation")
    a.plot(eps, on.slope + on.second * eps, "-", label=r"$s_1 + s_2 (R-1)$")
    a.axhline(on.slope, ls=":", color="k", label=rf"$s_1 = {on.slope:.6f}$")
    a.set_xscale("log")
    a.set_xlabel("R - 1")
    a.set_ylabel("Fr / (R - 1)")
    a.set_title("onset (Eq. 18)")
    a.legend(fontsize=8)
    a = ax[0, 1]
    labels = [r"$\beta R$", r"$-c_0$", r"$c_1/R$", r"$c_{3/2}/R^{3/2}$", r"$c_2/R^2$", r"$c_3/R^3$",
              r"$c_4/R^4$", r"$c_5/R^5$", r"$c_6/R^6$"]
    floor = np.maximum(cmp.error_estimate, 1e-14)
    for j in range(len(tall.exponents)):
        r = np.abs(cmp.remainders[j])
        keep = r > 3 * floor
        a.loglog(cmp.R_tall[keep], r[keep], "o-", ms=3, label=f"after {labels[j]}")
    a.loglog(cmp.R_tall, floor, "k:", label="numerical error")
    a.set_xlabel("R = H/H_stop")
    a.set_ylabel("|Fr - partial sum|")
    a.set_title("tall layers: remainders of the expansion")
    a.legend(fontsize=7, ncol=2)
    a = ax[1, 0]
    d = cmp.deviation
    a.loglog(d.R - 1, d.cosine, "o-", label=r"from $1 - \sin(\pi z/2H)$")
    near = d.R - 1 <= 1.0
    a.loglog(d.R[near] - 1, d.cosine_onset_rate * (d.R[near] - 1), ":", label="onset rate")
    a.loglog(d.R - 1, d.bagnold, "s-", label=r"from $1 - (z/H)^{3/2}$")
    ok = np.isfinite(d.bagnold_prediction)
    a.loglog(d.R[ok] - 1, d.bagnold_prediction[ok], "--", label="base-layer prediction")
    a.axhline(d.cosine_tall_limit, color="gray", lw=0.8)
    a.set_xlabel("R - 1")
    a.set_ylabel("sup |v/v(0) - reference|")
    a.set_title("profile shape: slow-flow and Bagnold limits")
    a.legend(fontsize=8)
    a = ax[1, 1]
    Rs, meas = cmp.R_shape, cmp.shape
    a.semilogx(Rs, meas[:, 0], label=r"$\langle v\rangle/v_s - 1/2$")
    a.semilogx(Rs, meas[:, 1], label=r"quadratic coefficient $c$")
    a.axhline(0, color="k", lw=0.8)
    a.axvline(cmp.curvature.R_chord, color="C0", ls=":")
    a.axvline(cmp.curvature.R_quadratic, color="C1", ls=":")
    a.set_xlabel("R = H/H_stop")
    a.set_ylabel("curvature measure (> 0: concave down)")
    a.set_title(f"curvature change at R = {cmp.curvature.R_chord:.3f} / {cmp.curvature.R_quadratic:.3f}")
    a.legend(fontsize=8)
    return fig
