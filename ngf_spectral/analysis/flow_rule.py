"""A closed-form NGF flow rule: Fr(H/H_stop) of Eq. 18 in one formula, its bound and inverses.

The derivation is in ``derivations/04_flow_rule.py``.  With ``u = R^(-1/2)``,
``R = H/H_stop``::

    Fr_rule(R) = beta (R - 1) P(u) / S(u),    deg P = 7, deg S = 10, P(0) = S(0) = 1

Why this construction (a two-point rational approximation in ``u``):

* ``Fr(R; beta) = beta F(R)`` with F universal (``g = G/k`` removes beta from
  Eq. 18), so the rule is ``beta`` times one universal function and the
  beta-scaling is exact.
* The factor ``R - 1`` makes ``Fr(1) = 0`` exact (the bifurcation) and keeps
  the *relative* error finite at onset; ``Q = F/(R - 1)`` is smooth on
  ``[1, inf)`` and tends to 1.
* The tall-layer expansion ``F = R - gamma0 + gamma1/R + gamma_{3/2} R^(-3/2) + ...``
  (``gamma_j = c_j/beta``) is a power series in ``u`` (the surface layer's
  ``R^(-3/2)`` is ``u^3``), so ``u`` -- not ``1/R`` -- is the variable in which
  Q is regular at ``R = inf``; ``R in [1, inf)`` is ``u in (0, 1]``.
* A plain two-point Pade (all coefficients from the two expansions) is poor
  in between (max relative error 7e-2 for [3/3], worse and with poles for
  higher degrees: the tall series is divergent, c6 = -10 beta and growing).
  So the *numerator* (degree 7) is fixed by eight
  conditions from the asymptotics, and the ten free *denominator*
  coefficients are the relative-minimax fit to the continuation
  (:func:`fit_denominator`, a linear-programming bisection, ``S >= 0.01`` on
  ``[0, 1]``: no poles).  Ten is the fewest reaching the 1e-6 aim (measured
  maxima of the same fit: deg S = 7: 5.8e-6, 8: 4.5e-6, 9: 2.9e-6, 10: 6.1e-7,
  11: 3.6e-7).

The eight conditions (all exact in the rule, see :func:`numerator`):

* at ``u = 0`` (``R -> inf``): ``Q = 1 + (1 - gamma0) u^2 + (1 - gamma0 + gamma1) u^4
  + gamma_{3/2} u^5 + O(u^6)``, i.e. ``Fr_rule = beta R - c0 + c1/R + c_{3/2} R^(-3/2)
  + O(R^-2)`` with the tall-layer c0, c1 (closed forms) and c_{3/2};
* at ``u = 1`` (``R -> 1+``): ``Q(1) = sigma1`` and ``dQ/dR(1) = sigma2``, i.e.
  ``Fr_rule = s1 (R - 1) + s2 (R - 1)^2 + O((R - 1)^3)`` (onset slope in
  closed form, second coefficient from the solvability quadrature).

Error bound (what is proven and what is measured), relative, ``|Fr_rule/Fr - 1|``:

* measured: ``<= 6.05e-7`` (worst at R = 1.685) on 3196 points of
  ``[1 + 1e-6, 1e4]`` (dense in ``log(R - 1)`` and in ``u``, none of them a fit
  point; the fit itself reached 5.90e-7 on its 659 samples) against
  :func:`ngf_spectral.analysis.froude.froude_curve` at ``tol = 1e-12``, whose
  own error estimate is <= 1e-12 relative for ``R - 1 >= 1e-3`` and <= 1e-9
  below (an absolute floor ~5e-16 over ``Fr ~ 0.46 (R - 1)``): far below the
  rule's error wherever that is near the bound;
* for ``R > 1e4`` the rule and the nine-term tall-layer expansion agree to
  < 1e-13 relative (checked on 20000 points of ``u`` in [1e-8, 1e-2]); both are
  ``beta R - c0 + c1/R + c_{3/2} R^(-3/2) + O(R^-2)`` (the four tall-layer
  conditions are exact in the rule), and the expansion's remainder after
  nine terms is ``O(R^-7)``: its last term is ~1e-23 at R = 1e4;
* for ``R - 1 < 1e-6`` both the rule and Fr are ``s1 eps + s2 eps^2 + O(eps^3)``
  (the two onset conditions are exact in the rule), so the relative error
  is ``O(eps^2)``; its measured ``eps^2`` coefficient is <= 5e-5 on
  ``1e-3 <= eps <= 3e-2``, i.e. ~1e-16 at ``eps = 1e-6``.

:data:`REL_ERROR_BOUND` = 1e-6 is that measured maximum rounded up (a margin
of 1.65 for the unsampled gaps between the 3196 points, where the error is a
smooth function of u varying on scales much longer than the spacing, see the
figure).  It is a measured bound, not a theorem: the asymptotic expansions
themselves are derived, not proven.  Round-off: the coefficients alternate
in sign (condition number <= 820 on ``[0, 1]``), so the rule is evaluated to
~1e-13 relative.

Dimensional rule (z_top = 0, paper BCs, any rheology of the unified form):
``Fr(theta, H) = beta_eff(theta) F(H/H_stop(theta))`` exactly
(:func:`ngf_spectral.analysis.asymptotics.beta_eff`), hence the same
relative bound.  With the paper's ``z_top = d/2`` the layer is not of that
form; the difference is measured in :data:`Z_TOP_HALF_CORRECTION`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics import beta_eff
from ngf_spectral.analysis.froude import froude_curve
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, Rheology
from ngf_spectral.results import Result

__all__ = [
    "DENOMINATOR",
    "REL_ERROR_BOUND",
    "SIGMA2",
    "GAMMA3_2",
    "Z_TOP_HALF_CORRECTION",
    "FlowRuleConstants",
    "flow_rule_constants",
    "numerator",
    "flow_rule",
    "flow_rule_error_bound",
    "flow_rule_derivative",
    "FlowRuleInverse",
    "flow_rule_inverse",
    "DimensionalFlowRule",
    "flow_rule_dimensional",
    "ImpliedLayer",
    "flow_rule_implied",
    "flow_rule_sympy",
    "flow_rule_function",
    "FlowRuleComparison",
    "comparison_grid",
    "flow_rule_comparison",
    "fit_denominator",
]

#: Degree of P (fixed by the eight asymptotic conditions) and of S (fitted).
DEGREE = 7
DEN_DEGREE = 10

#: Denominator ``S(u) = sum_j S_j u^j``, ``S_0 = 1``: the ten fitted constants
#: (relative minimax of the rule against the continuation, :func:`fit_denominator`
#: with ``ratio = 1.002``, on 600 points of [1 + 1e-6, 1e4] at tol 1e-12 plus the
#: nine-term tall-layer expansion at 59 points of (1e4, 1e12]).  Stated to 17 digits.
DENOMINATOR: tuple[float, ...] = (
    1.0,
    -6.865095076654898,
    18.082358832366015,
    -18.121705390828886,
    -9.381828093183113,
    45.24635266734169,
    -56.38743519099961,
    45.85575399212601,
    -32.696735990113055,
    19.622965159259305,
    -4.794715898259526,
)

#: Relative error bound of :func:`flow_rule` on ``R in (1, inf)`` (measured; module docstring).
REL_ERROR_BOUND: float = 1e-6

#: ``d^2 Fr/dR^2 (1) / (2 beta)``: the onset second coefficient per unit beta
#: (no closed form; from :func:`ngf_spectral.analysis.asymptotics.onset_expansion`,
#: mpmath at 40 digits; 16 digits stated).
SIGMA2: float = -0.0690503753271433

#: ``c_{3/2}/beta = 5 (2/pi)^(3/2) D/pi`` with D from the free-surface inner problem
#: (:func:`ngf_spectral.analysis.asymptotics.surface_layer`, error ~6e-14).
GAMMA3_2: float = 0.5221161446683158

#: Measured ``max |Fr(z_top = d/2)/Fr_rule - 1|`` for glass beads (Jop rheology),
#: theta in {22.5, 24, 26, 28, 30} deg and H/d in {12, 20, 30, 50, 80} (the paper's
#: Fig. 5 ranges), by :func:`ngf_spectral.analysis.incline.solve_incline` at tol 1e-11:
#: 8.51e-2 at (22.5 deg, 12 d), falling roughly like 1/H to 5.2e-3 - 5.5e-3 at 80 d;
#: z_top = d/2 always *raises* Fr.  (At z_top = 0 the same 25 solves agree with the
#: rule to <= 5.9e-7, inside the bound.)
Z_TOP_HALF_CORRECTION: float = 0.086


# =============================================================================
# The constants
# =============================================================================
@dataclass(frozen=True, repr=False, eq=False)
class FlowRuleConstants(Result):
    """Everything that defines the rule, per unit beta (``Fr = beta F``).

    Attributes
    ----------
    sigma1 : float
        Onset slope ``dF/dR(1) = (5/2)(2/pi - 4/pi^2)/J3``, ``J3 = (3/2) C(1) + C(sqrt 3)/(2 sqrt 3)``.
    sigma2 : float
        Onset second coefficient (stated digits, :data:`SIGMA2`).
    gamma0 : float
        ``c0/beta = 5 (3 - sqrt 3)/pi``.
    gamma1 : float
        ``c1/beta = (78 ln(3 - sqrt 3) - 6 sqrt 3 - 1)/pi^2``.
    gamma3_2 : float
        ``c_{3/2}/beta`` (stated digits, :data:`GAMMA3_2`).
    numerator, denominator : tuple of float
        ``P_0 .. P_7`` and ``S_0 .. S_10`` (ascending powers of ``u = R^(-1/2)``).
    N : int
        Degree of S (the number of fitted constants); P has degree 7.
    rel_error_bound : float
    worst_R : float
        Where the measured relative error is largest.
    closed_forms : mapping of str to str
    converged : bool
        Always True (nothing iterative at evaluation); kept for the common report.
    message : str
    error_estimate : float
        Equal to ``rel_error_bound`` (relative).
    """

    record_report = {"N": "denominator", "converged": "closed_forms", "message": "converged", "error_estimate": "message"}

    sigma1: float
    sigma2: float
    gamma0: float
    gamma1: float
    gamma3_2: float
    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    rel_error_bound: float
    worst_R: float
    closed_forms: Mapping[str, str]
    version: str = __version__


_CLOSED_FORMS = {
    "rule": "Fr_rule(R) = beta (R - 1) P(u)/S(u),  u = R^(-1/2)",
    "sigma1": "(5/2)(2/pi - 4/pi^2)/J3,  J3 = (3/2) C(1) + C(sqrt(3))/(2 sqrt(3))  [Fresnel C]",
    "gamma0": "5 (3 - sqrt(3))/pi",
    "gamma1": "(78 ln(3 - sqrt(3)) - 6 sqrt(3) - 1)/pi^2",
    "gamma3_2": "5 (2/pi)^(3/2) D/pi,  D = int_0^inf zeta (h - sqrt(zeta) + zeta^(-3/2)/4) dzeta",
    "sigma2": "second-order solvability at onset (quadrature; see asymptotics.onset_expansion)",
    "numerator": "P_i = sum_j S_j q_(i-j) (i <= 5), q = (1, 0, 1 - gamma0, 0, 1 - gamma0 + gamma1, gamma3_2); "
                 "P_6 = 7a - b, P_7 = b - 6a, a = sigma1 S(1) - sum_(i<=5) P_i, "
                 "b = sigma1 S'(1) - 2 sigma2 S(1) - sum_(i<=5) i P_i",
}

#: Where the measured relative error is largest (module docstring).
WORST_R: float = 1.685


def _closed_form_constants() -> tuple[float, float, float]:
    """``sigma1, gamma0, gamma1`` from their closed forms (mpmath, 30 digits)."""
    import mpmath as mp  # here, not at import (0.1 s)

    with mp.workdps(30):
        J3 = mp.mpf(3) / 2 * mp.fresnelc(1) + mp.fresnelc(mp.sqrt(3)) / (2 * mp.sqrt(3))
        sigma1 = mp.mpf(5) / 2 * (2 / mp.pi - 4 / mp.pi**2) / J3
        r3 = 3 - mp.sqrt(3)
        gamma0 = 5 * r3 / mp.pi
        gamma1 = (78 * mp.log(r3) - 6 * mp.sqrt(3) - 1) / mp.pi**2
        return float(sigma1), float(gamma0), float(gamma1)


def numerator(denominator: tuple[float, ...] | np.ndarray, sigma1: float, sigma2: float, gamma0: float,
              gamma1: float, gamma3_2: float) -> np.ndarray:
    """``P_0 .. P_7`` fixed by the eight asymptotic conditions, given ``S``.

    ``P - Q S = O(u^6)`` at ``u = 0`` (six conditions: the tall-layer series of
    ``Q = F/(R - 1)`` through ``u^5``) and ``P(1) = sigma1 S(1)``,
    ``P'(1) = sigma1 S'(1) + Q'(1) S(1)`` with ``Q'(1) = dQ/du = -2 sigma2``
    (``dR/du = -2`` at ``u = 1``).
    """
    S = np.asarray(denominator, dtype=float)
    if S.shape != (DEN_DEGREE + 1,) or S[0] != 1.0:
        raise ValueError(f"denominator must be {DEN_DEGREE + 1} coefficients with S_0 = 1, got {denominator!r}")
    q = np.array([1.0, 0.0, 1.0 - gamma0, 0.0, 1.0 - gamma0 + gamma1, gamma3_2])
    P = np.zeros(DEGREE + 1)
    for i in range(6):
        P[i] = sum(S[j] * q[i - j] for j in range(i + 1))
    idx = np.arange(DEGREE + 1)
    jdx = np.arange(DEN_DEGREE + 1)
    a = sigma1 * S.sum() - P[:6].sum()
    b = sigma1 * (jdx * S).sum() - 2.0 * sigma2 * S.sum() - (idx[:6] * P[:6]).sum()
    P[6], P[7] = 7.0 * a - b, b - 6.0 * a
    return P


@lru_cache(maxsize=1)
def flow_rule_constants() -> FlowRuleConstants:
    """The constants of the rule (see :class:`FlowRuleConstants`)."""
    sigma1, gamma0, gamma1 = _closed_form_constants()
    P = numerator(DENOMINATOR, sigma1, SIGMA2, gamma0, gamma1, GAMMA3_2)
    return FlowRuleConstants(
        sigma1=sigma1, sigma2=SIGMA2, gamma0=gamma0, gamma1=gamma1, gamma3_2=GAMMA3_2,
        numerator=tuple(float(p) for p in P), denominator=DENOMINATOR, N=DEN_DEGREE,
        rel_error_bound=REL_ERROR_BOUND, worst_R=WORST_R, closed_forms=MappingProxyType(dict(_CLOSED_FORMS)),
        converged=True, message="closed form; bound measured against the continuation (module docstring)",
        error_estimate=REL_ERROR_BOUND,
    )


# =============================================================================
# The rule
# =============================================================================
def _horner(c: tuple[float, ...] | np.ndarray, u: np.ndarray) -> np.ndarray:
    out = np.full_like(u, c[-1])
    for a in c[-2::-1]:
        out = out * u + a
    return out


def _universal(R: np.ndarray) -> np.ndarray:
    """``F(R) = Fr_rule/beta`` (R >= 1, inf allowed)."""
    k = flow_rule_constants()
    with np.errstate(divide="ignore"):
        u = 1.0 / np.sqrt(R)
    Q = _horner(k.numerator, u) / _horner(k.denominator, u)
    with np.errstate(invalid="ignore"):
        return np.where(R == 1.0, 0.0, (R - 1.0) * Q)


def _universal_derivative(R: np.ndarray) -> np.ndarray:
    """``dF/dR`` of the rule (exact derivative of the rational form)."""
    k = flow_rule_constants()
    u = 1.0 / np.sqrt(R)
    P, S = np.asarray(k.numerator), np.asarray(k.denominator)
    dP = np.arange(1, DEGREE + 1) * P[1:]
    dS = np.arange(1, DEN_DEGREE + 1) * S[1:]
    p, s = _horner(P, u), _horner(S, u)
    dQdu = (_horner(dP, u) * s - p * _horner(dS, u)) / s**2
    return p / s + (R - 1.0) * dQdu * (-0.5 * u**3)


def _check_R(R: Any) -> np.ndarray:
    Rv = check.real_array("R", R)
    if np.any(Rv < 1.0):
        bad = float(Rv[Rv < 1.0].ravel()[0])
        raise ValueError(f"R = {bad!r} is outside the valid range [1, inf) (R = H/H_stop; Fr = 0 for R <= 1)")
    return Rv


def _out(x: np.ndarray, like: Any) -> float | np.ndarray:
    """A float for scalar input, else the array."""
    return float(np.asarray(x).reshape(-1)[0]) if np.ndim(like) == 0 else x


def flow_rule(R: float | np.ndarray | list[float], beta: float = BETA_GLASS_BEADS) -> float | np.ndarray:
    """The closed-form flow rule ``Fr_rule(R) = beta (R - 1) P(u)/S(u)``, ``u = R^(-1/2)`` (Eq. 18, 20).

    Parameters
    ----------
    R : float or array_like
        ``H/H_stop >= 1`` (finite).
    beta : float
        Froude slope of Eq. 18 (> 0); the rule is proportional to it.

    Returns
    -------
    float or ndarray
        ``Fr`` with relative error <= :data:`REL_ERROR_BOUND` against Eq. 18.

    Examples
    --------
    >>> round(flow_rule(10.0), 6)
    1.097543
    """
    beta = check.positive("beta", beta)
    Rv = _check_R(R)
    return _out(beta * _universal(Rv), R)


def flow_rule_error_bound(R: float | np.ndarray | list[float],
                          beta: float = BETA_GLASS_BEADS) -> float | np.ndarray:
    """Absolute error bound of :func:`flow_rule`: ``REL_ERROR_BOUND * Fr_rule(R)``.

    (``|Fr - Fr_rule| <= eps Fr`` and ``Fr_rule = Fr (1 +- eps)``; using
    ``Fr_rule`` instead of Fr changes the bound by a factor ``1 +- 1e-6``.)
    """
    fr = np.asarray(flow_rule(R, beta), dtype=float)
    return _out(REL_ERROR_BOUND * fr / (1.0 - REL_ERROR_BOUND), R)


def flow_rule_derivative(R: float | np.ndarray | list[float],
                         beta: float = BETA_GLASS_BEADS) -> float | np.ndarray:
    """``dFr_rule/dR`` (exact derivative of the rational form; > 0.45 beta for every R >= 1, measured)."""
    beta = check.positive("beta", beta)
    Rv = _check_R(R)
    return _out(beta * _universal_derivative(Rv), R)


# =============================================================================
# Inverse: R from Fr
# =============================================================================
@dataclass(frozen=True, repr=False, eq=False)
class FlowRuleInverse(Result):
    """``R`` with ``Fr_rule(R) = Fr`` (the rule is strictly increasing, so R is unique).

    Attributes
    ----------
    Fr, R : ndarray or float
    error_bound : ndarray or float
        Bound on ``|R - R_true|`` from the rule's bound alone:
        ``eps Fr / (dFr_rule/dR)`` (to first order in eps), ``R_true`` the exact
        Eq. 18 inverse of the same Fr.
    beta : float
    N : int
        Newton iterations used.
    converged : bool
    message : str
    error_estimate : ndarray or float
        ``|Fr_rule(R) - Fr|/Fr`` at the answer (round-off level).
    """

    record_report = {"N": "beta", "converged": "N", "message": "converged", "error_estimate": "message"}

    Fr: float | np.ndarray
    R: float | np.ndarray
    error_bound: float | np.ndarray
    beta: float
    version: str = __version__


def _invert_universal(target: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """Solve ``F(R) = target >= 0``: safeguarded Newton in R on the bracket ``[1, target + gamma0 + 1]``.

    ``F(R) > R - gamma0`` for all R (measured; ``F - (R - gamma0) -> gamma1/R > 0``), so
    ``F(target + gamma0) > target``: the bracket always holds the root.
    """
    k = flow_rule_constants()
    lo = np.ones_like(target)
    hi = target + k.gamma0 + 1.0  # the margin 1 beats round-off in F at huge R
    R = np.where(target < 1.0, 1.0 + target / k.sigma1, target + k.gamma0 - k.gamma1 / (target + k.gamma0))
    R = np.clip(R, lo, hi)
    R[target == 0.0] = 1.0
    active = target > 0.0
    it = 0
    while np.any(active) and it < 100:
        it += 1
        Ra, ta = R[active], target[active]
        f = _universal(Ra) - ta
        la = np.where(f < 0, Ra, lo[active])
        ha = np.where(f > 0, Ra, hi[active])
        dF = _universal_derivative(Ra)
        Rn = Ra - f / dF
        Rn = np.where((Rn > la) & (Rn < ha), Rn, 0.5 * (la + ha))
        # stop at the rule's own round-off, ~1e-13 relative in F (alternating coefficients,
        # condition <= 820), i.e. ~1e-13 F/F' in R, or at a few ulps of R
        fin = (np.abs(Rn - Ra) <= 5e-13 * ta / dF + 4.0 * np.finfo(float).eps * Rn) | (
            ha - la <= 4.0 * np.finfo(float).eps * ha)
        R[active], lo[active], hi[active] = Rn, la, ha
        idx = np.flatnonzero(active)
        active[idx[fin]] = False
    ok = not np.any(active)
    return R, it, ok


#: Below this Fr/beta the inverse is the onset series (R - 1 below ~1e-8: its next term is under an ulp of R).
_SERIES_T = 1e-8


def flow_rule_inverse(Fr: float | np.ndarray | list[float], beta: float = BETA_GLASS_BEADS) -> FlowRuleInverse:
    """``R = H/H_stop`` from a Froude number: the inverse of :func:`flow_rule`.

    Parameters
    ----------
    Fr : float or array_like
        Froude numbers ``>= 0`` (``Fr = 0`` gives ``R = 1``, the onset).
    beta : float

    Examples
    --------
    >>> round(flow_rule_inverse(flow_rule(3.0)).R, 12)
    3.0
    """
    beta = check.positive("beta", beta)
    Fv = check.real_array("Fr", Fr)
    if np.any(Fv < 0):
        bad = float(Fv[Fv < 0].ravel()[0])
        raise ValueError(f"Fr = {bad!r} is outside the valid range [0, inf)")
    with np.errstate(over="ignore"):
        t = np.atleast_1d(Fv / beta).astype(float).ravel()  # any shape (a 2-D input gave an IndexError)
    if not np.all(t <= 1e300):  # R ~ Fr/beta must stay a double (it returned R = inf)
        bad = float(Fv.ravel()[~(t <= 1e300)][0])
        raise ValueError(f"Fr = {bad!r} is outside the valid range [0, {1e300 * beta:.3g}] (Fr/beta <= 1e300)")
    R, n, ok = _invert_universal(t)
    k = flow_rule_constants()
    # Just above onset, R - 1 = t/sigma1 - (sigma2/sigma1) (t/sigma1)^2 + ...: the one rounding of
    # 1 + t/sigma1 is monotone in t and within its bound, where Newton's stop left R a few ulps off
    # (flow_rule_inverse(1e-300) gave 1 + 4.4e-16 with a bound of 1.6e-305; 1e-16 gave more than 1e-30)
    near = t <= _SERIES_T
    if np.any(near):
        x = t[near] / k.sigma1
        R[near] = 1.0 + (x - k.sigma2 / k.sigma1 * x * x)
    dF = _universal_derivative(R)
    # the rule's own error, the series' truncation near onset, and the rounding of R itself
    bound = REL_ERROR_BOUND * t / dF / (1.0 - REL_ERROR_BOUND) + np.where(t > 0, np.spacing(R), 0.0)  # Fr = 0: R = 1
    if np.any(near):
        x = t[near] / k.sigma1
        bound[near] += 4.0 * abs(k.sigma2 / k.sigma1) ** 2 * x**3
    with np.errstate(invalid="ignore", divide="ignore"):
        resid = np.where(t > 0, np.abs(_universal(R) - t) / t, 0.0)
    msg = "converged" if ok else "Newton did not reach round-off for some Fr"
    shape = np.shape(Fv)
    R, bound, resid = R.reshape(shape), bound.reshape(shape), resid.reshape(shape)
    return FlowRuleInverse(Fr=_out(Fv, Fr), R=_out(R, Fr), error_bound=_out(bound, Fr),
                           beta=beta, N=n, converged=ok, message=msg, error_estimate=_out(resid, Fr))


# =============================================================================
# Dimensional rule and the experimentalist's inverse
# =============================================================================
@dataclass(frozen=True, repr=False, eq=False)
class DimensionalFlowRule(Result):
    """``Fr(theta, H) = beta_eff(theta) F(H/H_stop(theta))`` for ``z_top = 0`` and the paper's BCs.

    Attributes
    ----------
    theta_deg : float
    H_over_d, R, Fr, error_bound : ndarray or float
        ``R = H/H_stop``; ``Fr = 0`` and ``error_bound = 0`` for ``H <= H_stop`` (rest).
    hstop_over_d : float
        Closed-form ``H_stop/d`` of the rheology (Eq. 11).
    beta_eff : float
    rheology : str
    N : int
    converged : bool
    message : str
    error_estimate : float
        The relative bound :data:`REL_ERROR_BOUND`.
    """

    record_report = {"N": "rheology", "converged": "N", "message": "converged", "error_estimate": "message"}

    theta_deg: float
    H_over_d: float | np.ndarray
    R: float | np.ndarray
    Fr: float | np.ndarray
    error_bound: float | np.ndarray
    hstop_over_d: float
    beta_eff: float
    rheology: str
    version: str = __version__


def flow_rule_dimensional(rheology: Rheology, theta_deg: float,
                          H_over_d: float | np.ndarray | list[float]) -> DimensionalFlowRule:
    """The flow rule for a layer at ``theta_deg`` (z_top = 0, paper BCs, any unified rheology).

    The incline maps exactly onto Eq. 18 with ``beta -> beta_eff(theta)``
    (:func:`ngf_spectral.analysis.asymptotics.beta_eff`), so
    ``Fr = (beta_eff/beta) Fr_rule(H/H_stop) = beta_eff F(H/H_stop)`` with the
    same relative bound.  The paper's ``z_top = d/2`` changes Fr by up to
    :data:`Z_TOP_HALF_CORRECTION` (relative, measured) in the Fig. 5 ranges.

    Parameters
    ----------
    rheology : Rheology
    theta_deg : float
        Inside the rheology's flowing range ``(theta_1, theta_2)``.
    H_over_d : float or array_like
        Thicknesses in d (> 0).
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    lo, hi = rheology.theta_range_deg
    theta = check.in_range("theta_deg", theta_deg, lo, hi, lo_open=True, hi_open=True)
    be = float(beta_eff(rheology, theta))
    Hv = check.real_array("H_over_d", H_over_d)
    if np.any(Hv <= 0):
        bad = float(Hv[Hv <= 0].ravel()[0])
        raise ValueError(f"H_over_d = {bad!r} is outside the valid range (0, inf)")
    hs = float(rheology.hstop(theta))
    R = Hv / hs
    fr = be * _universal(np.maximum(R, 1.0))
    bound = REL_ERROR_BOUND * fr / (1.0 - REL_ERROR_BOUND)
    return DimensionalFlowRule(theta_deg=theta, H_over_d=_out(Hv, H_over_d), R=_out(R, H_over_d),
                               Fr=_out(fr, H_over_d), error_bound=_out(bound, H_over_d), hstop_over_d=hs,
                               beta_eff=be, rheology=rheology.name, N=DEN_DEGREE, converged=True,
                               message="closed form (z_top = 0, paper BCs)", error_estimate=REL_ERROR_BOUND)


@dataclass(frozen=True, repr=False, eq=False)
class ImpliedLayer(Result):
    """What a measured ``(<v>, H, theta)`` implies through the flow rule.

    Attributes
    ----------
    v_mean, H_over_d, theta_deg : float
        The measurement (``<v>`` in ``sqrt(G d)``, H in d).
    Fr : float
        ``<v>/sqrt(G H)``.
    R : float
        Implied ``H/H_stop``.
    hstop_over_d : float
        Implied ``H_stop/d`` (= H/R).
    A : float
        Implied nonlocal amplitude (the other material parameters as given).
    R_error_bound, hstop_error_bound, A_error_bound : float
        Bounds propagated from the rule's relative bound alone (first order; the
        measurement's own errors are not included).
    N : int
        Root-finding iterations for A.
    converged : bool
    message : str
    error_estimate : float
        Relative residual ``|Fr_rule/Fr - 1|`` at the answer.
    """

    record_report = {"N": "A_error_bound", "converged": "N", "message": "converged", "error_estimate": "message"}

    v_mean: float
    H_over_d: float
    theta_deg: float
    Fr: float
    R: float
    hstop_over_d: float
    A: float
    R_error_bound: float
    hstop_error_bound: float
    A_error_bound: float
    version: str = __version__


def _with_A(rheology: Rheology, A: float) -> Rheology:
    """The same rheology (type, own constants, B choice) with the material's ``A`` replaced.

    A fresh copy whose material is swapped, as before rheologies were read-only: not
    ``with_parameters(A=A)``, which rebuilds from ``parameters()`` and so would drop the
    constants of a user's class that does not return them.  The copy is this function's own
    until returned, so writing past the seal (``object.__setattr__``) changes nothing anyone holds.
    """
    rh = copy.copy(rheology)
    object.__setattr__(rh, "material", rheology.material.replace(A=A))
    return rh


def flow_rule_implied(v_mean: float, H_over_d: float, theta_deg: float, rheology: Rheology) -> ImpliedLayer:
    """``H_stop`` and ``A`` implied by a measured mean velocity, thickness and angle.

    Solves ``Fr = <v>/sqrt(H) = beta_eff(theta; A) F(H/H_stop(theta; A))`` for A (the
    other parameters of ``rheology.material`` fixed), by bisection in ``log A``
    polished with the secant method.  For the linear and Jop rheologies
    ``beta_eff`` and ``H_stop`` are both proportional to A, so
    ``Fr = (H beta_eff/H_stop) F(R)/R`` and the answer is unique because
    ``F(R)/R`` is increasing; for the consistent rheology (exact B)
    ``beta_eff = beta`` and ``H_stop`` is proportional to A, unique because F is
    increasing.  The bracket assumes ``H_stop`` proportional to A, true for the
    three built-in rheologies (``H_stop = (pi A/2)/sqrt(source)`` with a source
    independent of A); a user rheology without it may get a bracketing error.

    Error propagation: ``|d ln Fr / d ln A|`` at the answer converts the rule's
    relative bound into a bound on ``ln A``; ``H_stop`` and R inherit
    ``|d ln H_stop/d ln A|`` times that.

    Raises
    ------
    ValueError
        Non-positive ``v_mean`` or ``H_over_d``, an angle outside the flowing
        range, or an Fr above the Bagnold limit ``beta_eff H/H_stop`` of every A.
    """
    from scipy.optimize import brentq

    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    v = check.positive("v_mean", v_mean)
    H = check.positive("H_over_d", H_over_d)
    lo_th, hi_th = rheology.theta_range_deg
    theta = check.in_range("theta_deg", theta_deg, lo_th, hi_th, lo_open=True, hi_open=True)
    Fr = v / math.sqrt(H)
    A0 = rheology.material.A

    def fr_of(logA: float) -> float:
        rh = _with_A(rheology, A0 * math.exp(logA))
        return float(flow_rule_dimensional(rh, theta, H).Fr)

    def f(logA: float) -> float:
        fr = fr_of(logA)
        # Fr = 0 at and below onset: any negative value keeps the sign (a clamp at 1e-300 lay above
        # v_mean = 1e-300's Fr, and the bracket below stopped at R - 1 ~ 1e-15, where Fr ~ 1e-17)
        return math.log(fr) - math.log(Fr) if fr > 0 else -1e3

    # small A: H_stop -> 0, Fr -> the Bagnold value (largest); A at H_stop = H: Fr = 0
    hi = math.log(H / float(rheology.hstop(theta)))  # H_stop(A0 e^hi) = H (H_stop is prop. to A)
    lo = hi - 5.0
    while f(lo) < 0:
        lo -= 5.0
        if A0 * math.exp(lo) < 1e-80:  # F(R)/R -> 1: Fr has reached its Bagnold limit long before
            raise ValueError(f"v_mean = {v!r} is outside the valid range: Fr = {Fr:.6g} exceeds the Bagnold "
                             f"limit of the {rheology.name} rheology at theta_deg = {theta!r}, H_over_d = {H!r}")
    # up to onset itself (R = 1, Fr = 0): a target Fr below ~1e-17 lies within 1e-15 of it in ln A;
    # hi is H_stop = H up to rounding, so step past it until the layer is static (Fr = 0)
    for _ in range(8):
        if f(hi) < 0:
            break
        hi += 4e-16 * max(1.0, abs(hi))
    x, res = brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, full_output=True)
    A = A0 * math.exp(x)
    rh = _with_A(rheology, A)
    hs = float(rh.hstop(theta))
    R = H / hs
    h = 1e-6
    dlnFr = (f(x + h) - f(x - h)) / (2 * h)
    dlnHs = (math.log(float(_with_A(rheology, A0 * math.exp(x + h)).hstop(theta)))
             - math.log(float(_with_A(rheology, A0 * math.exp(x - h)).hstop(theta)))) / (2 * h)
    dlnA = REL_ERROR_BOUND / abs(dlnFr)
    resid = abs(fr_of(x) / Fr - 1.0)
    return ImpliedLayer(v_mean=v, H_over_d=H, theta_deg=theta, Fr=Fr, R=R, hstop_over_d=hs, A=A,
                        R_error_bound=R * abs(dlnHs) * dlnA, hstop_error_bound=hs * abs(dlnHs) * dlnA,
                        A_error_bound=A * dlnA, N=res.iterations, converged=bool(res.converged),
                        message=res.flag, error_estimate=resid)


# =============================================================================
# SymPy form
# =============================================================================
def flow_rule_sympy(beta: Any = None, digits: int = 17) -> Any:
    """The rule as a SymPy expression in the symbol ``R`` (and ``beta`` unless a number is given).

    Coefficients are Floats with ``digits`` significant digits (17 reproduces
    the double-precision coefficients; evaluated in another operation order
    the result agrees with :func:`flow_rule` to ~1e-13 relative, the
    round-off of a sum of alternating coefficients).  ``sympy.latex`` of it is printed in
    ``derivations/04_flow_rule.py``.
    """
    import sympy as sp

    digits = check.integer("digits", digits, 4, 30)
    k = flow_rule_constants()
    R = sp.Symbol("R", positive=True)
    u = sp.Symbol("u", positive=True)
    b = sp.Symbol("beta", positive=True) if beta is None else sp.Float(check.positive("beta", beta), digits)

    def poly(c: tuple[float, ...]) -> Any:
        out = sp.Float(c[-1], digits)
        for a in c[-2::-1]:
            out = out * u + sp.Float(a, digits)
        return out

    expr = b * (R - 1) * poly(k.numerator) / poly(k.denominator)
    return expr.subs(u, 1 / sp.sqrt(R))


@lru_cache(maxsize=4)
def flow_rule_function(beta: float = BETA_GLASS_BEADS) -> Callable[[np.ndarray], np.ndarray]:
    """``sympy.lambdify`` of :func:`flow_rule_sympy` (numpy backend): vectorised, no input checks."""
    import sympy as sp

    beta = check.positive("beta", beta)
    expr = flow_rule_sympy(beta)
    R = next(s for s in expr.free_symbols if s.name == "R")
    fn: Callable[[np.ndarray], np.ndarray] = sp.lambdify(R, expr, modules="numpy", cse=True)
    return fn


# =============================================================================
# Checking against the continuation, and fitting
# =============================================================================
@dataclass(frozen=True, repr=False, eq=False)
class FlowRuleComparison(Result):
    """The rule against the continuation of Eq. 18 on a set of R.

    Attributes
    ----------
    R, Fr_continuation, Fr_rule : ndarray
    rel_error : ndarray
        ``|Fr_rule/Fr - 1|``.
    continuation_error : ndarray
        Relative error estimate of each continuation value.
    worst_R, worst_error : float
    bound : float
        :data:`REL_ERROR_BOUND`.
    beta : float
    N : int
        Number of points.
    converged : bool
        Every point within the bound.
    message : str
    error_estimate : float
        Largest relative error estimate of the continuation.
    """

    record_report = {"N": "beta", "converged": "N", "message": "converged", "error_estimate": "message"}

    R: np.ndarray
    Fr_continuation: np.ndarray
    Fr_rule: np.ndarray
    rel_error: np.ndarray
    continuation_error: np.ndarray
    worst_R: float
    worst_error: float
    bound: float
    beta: float
    version: str = __version__


def comparison_grid(n: int = 400, R_max: float = 1e4) -> np.ndarray:
    """``n`` points of ``(1, R_max]``: half log-spaced in ``R - 1`` from 1e-6 to 1, half uniform in u."""
    n = check.integer("n", n, 4, 100000)
    R_max = check.in_range("R_max", R_max, 2.0, check.R_MAX)
    eps = np.geomspace(1e-6, 1.0, n // 2, endpoint=False)
    u = np.linspace(R_max**-0.5, 1.0, n - n // 2, endpoint=False)
    return np.unique(np.concatenate([1.0 + eps, 1.0 / u**2]))


def flow_rule_comparison(R: np.ndarray | list[float] | None = None, *, beta: float = BETA_GLASS_BEADS,
                         tol: float = 1e-12) -> FlowRuleComparison:
    """Evaluate the rule and :func:`ngf_spectral.analysis.froude.froude_curve` on ``R``.

    Parameters
    ----------
    R : array_like, optional
        Values ``> 1`` (default :func:`comparison_grid` with 400 points, ~4 s).
    beta : float
    tol : float
        Tolerance of the continuation.
    """
    Rv = comparison_grid() if R is None else np.atleast_1d(check.real_array("R", R))
    if Rv.ndim != 1 or Rv.size == 0 or np.any(Rv <= 1.0):
        raise ValueError(f"R = {R!r} is outside the valid range (1, {check.R_MAX:g}]")
    curve = froude_curve(Rv, beta=beta, tol=tol)
    rule = np.asarray(flow_rule(Rv, beta), dtype=float)
    rel = np.abs(rule / curve.Fr - 1.0)
    cerr = curve.error_estimate  # relative already (the one meaning)
    i = int(np.argmax(rel))
    ok = bool(np.all(rel <= REL_ERROR_BOUND))
    return FlowRuleComparison(R=Rv, Fr_continuation=curve.Fr, Fr_rule=rule, rel_error=rel, continuation_error=cerr,
                              worst_R=float(Rv[i]), worst_error=float(rel[i]), bound=REL_ERROR_BOUND, beta=beta,
                              N=int(Rv.size), converged=ok,
                              message="within the bound" if ok else "bound exceeded",
                              error_estimate=float(np.max(cerr)))


def fit_denominator(R: np.ndarray, F: np.ndarray, *, constants: FlowRuleConstants | None = None,
                    S_min: float = 1e-2, ratio: float = 1.01) -> tuple[np.ndarray, float]:
    """Relative-minimax denominator ``S`` for samples ``F(R)`` (per unit beta), numerator by :func:`numerator`.

    For a trial level ``d``, ``|P(u_i) - Q_i S(u_i)| <= d Q_i S(u_i)`` is linear in
    the coefficients (``P`` is linear in ``S``), so feasibility is a linear
    program (scipy ``linprog``/HiGHS); bisection on ``d`` gives the minimax
    (Cheney--Loeb style).  ``S >= S_min`` on ``[0, 1]`` keeps the rule free of poles.

    Returns
    -------
    S : ndarray
        ``S_0 .. S_10`` (``S_0 = 1``).
    level : float
        The attained max relative error on the samples.
    """
    from scipy.optimize import linprog

    k = constants or flow_rule_constants()
    Rv, Fv = np.asarray(R, dtype=float), np.asarray(F, dtype=float)
    if Rv.shape != Fv.shape or Rv.ndim != 1 or np.any(Rv <= 1.0) or np.any(Fv <= 0.0):
        raise ValueError("R and F must be 1-D arrays of the same length with R > 1, F > 0")
    u = Rv**-0.5
    Q = Fv / (Rv - 1.0)
    n = DEN_DEGREE
    # P = M_P s + p0 with s = (S_1 .. S_10): numerator() is affine in s; build it column by column
    base = numerator(np.eye(n + 1)[0], k.sigma1, k.sigma2, k.gamma0, k.gamma1, k.gamma3_2)
    cols = [numerator(np.eye(n + 1)[0] + np.eye(n + 1)[j], k.sigma1, k.sigma2, k.gamma0, k.gamma1,
                      k.gamma3_2) - base for j in range(1, n + 1)]
    MP = np.array(cols).T
    V = np.vander(u, n + 1, increasing=True)
    Vp = V[:, : DEGREE + 1]
    ug = np.linspace(0.0, 1.0, 2001)
    Vg = np.vander(ug, n + 1, increasing=True)
    Pl, P0 = Vp @ MP, Vp @ base  # P(u_i) = Pl s + P0
    Sl = V[:, 1:]  # S(u_i) = 1 + Sl s

    def feasible(d: float) -> np.ndarray | None:
        # rows divided by d: the slack is then O(1), not O(d), so HiGHS's absolute
        # feasibility tolerance does not swamp levels d ~ 1e-6 (it did: the fit stalled at 5e-6)
        A1 = (Pl - (1 + d) * Q[:, None] * Sl) / d
        b1 = ((1 + d) * Q - P0) / d
        A2 = (-Pl + (1 - d) * Q[:, None] * Sl) / d
        b2 = (P0 - (1 - d) * Q) / d
        A3 = -Vg[:, 1:]
        b3 = np.full(ug.size, 1.0 - S_min)
        res = linprog(np.zeros(n), A_ub=np.vstack([A1, A2, A3]), b_ub=np.concatenate([b1, b2, b3]),
                      bounds=[(-1e4, 1e4)] * n, method="highs",
                      options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
        return res.x if res.status == 0 else None

    lo, hi, best = 0.0, 1.0, feasible(1.0)
    if best is None:
        raise ValueError("no pole-free denominator reaches 100% relative error on these samples")
    while hi > ratio * lo:
        mid = math.sqrt(lo * hi) if lo > 0 else hi / 10
        x = feasible(mid)
        if x is None:
            lo = mid
        else:
            hi, best = mid, x
    S = np.concatenate([[1.0], best])
    P = numerator(S, k.sigma1, k.sigma2, k.gamma0, k.gamma1, k.gamma3_2)
    level = float(np.max(np.abs(_horner(P, u) / _horner(S, u) / Q - 1.0)))
    return S, level
