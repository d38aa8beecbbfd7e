"""Onset of flow, R -> 1+: the transcritical bifurcation of Eq. 18 and of the incline.

Solvability of the second-order problem on ``phi = cos(omega z)`` gives
``g ~ (R - 1) cos(omega z)/(k J3)`` and ``dFr/dR(1) = (2/pi - 4/pi^2)/(k J3)``,
``J3 = int_0^1 z^(-1/2) cos^3(omega z) dz = (3/2) C(1) + C(sqrt 3)/(2 sqrt 3)``
(Fresnel C); the next coefficient from the third-order solvability (Fresnel
integrals and one quadrature).  For the dimensional problem with Robin
conditions and ``z_top`` the same argument (with the boundary terms of the
H-dependent Robin conditions) gives :func:`onset_slope`.  Derivation:
``derivations/03_asymptotics.py``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics.constants import (
    beta_eff_from_coefficients,
    frozen_forms,
)
from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, Material, Rheology, resolve_rheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.static_layer import static_hstop

if TYPE_CHECKING:  # mpmath is imported where a closed form is evaluated (0.1 s at import otherwise)
    import mpmath as mp

__all__ = ["OnsetExpansion", "onset_expansion", "OnsetSlope", "onset_slope", "onset_slope_jop", "fr_onset",
           "ONSET_UNIVERSAL", "ONSET_UNIVERSAL_DIGITS", "onset_universal_constants"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, repr=False, eq=False)
class OnsetExpansion(Result):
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

    record_report = {"error_estimate": "digits"}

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
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # N: closed forms (mpmath quadrature), no discretisation
        return {"N": 0,
                "converged": True,
                "message": f"closed forms at {self.digits} digits"}

    def fr(self, R: float | np.ndarray) -> float | np.ndarray:
        """Two-term onset approximation of Fr(R)."""
        eps = check.real_array("R", R) - 1.0
        out = self.slope * eps + self.second * eps**2
        return float(out) if out.ndim == 0 else out


def _fresnel_cos_integral(n: int, x: mp.mpf) -> mp.mpf:
    """``int_0^x s^(-1/2) cos(n omega s) ds = (2/sqrt n) C(sqrt(n x))`` (omega = pi/2)."""
    import mpmath as mp

    return 2 / mp.sqrt(n) * mp.fresnelc(mp.sqrt(n * x))


def _fresnel_sin_integral(n: int, x: mp.mpf) -> mp.mpf:
    """``int_0^x s^(-1/2) sin(n omega s) ds = (2/sqrt n) S(sqrt(n x))``."""
    import mpmath as mp

    return 2 / mp.sqrt(n) * mp.fresnels(mp.sqrt(n * x))


@lru_cache(maxsize=8)
def _onset_universal(dps: int) -> dict[str, mp.mpf]:
    """Onset constants of Eq. 18 for ``k = 1`` (multiply by ``1/k = 5 beta/2``).

    ``eps = R - 1``; ``g = eps A1 phi + eps^2 (u_p + A2 phi) + ...``, phi = cos(omega z),
    ``u_p`` the particular solution of ``L u = -2 w^2 A1 phi + w^2 A1^2 z^(-1/2) phi^2``
    with ``u(0) = u'(0) = 0`` (variation of parameters; Fresnel integrals).
    """
    import mpmath as mp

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


def onset_universal_constants(digits: int) -> dict[str, float]:
    """The onset constants of Eq. 18 (k = 1 units) evaluated now in mpmath at ``digits``, as doubles.

    ``J3, M1, A1, A2, s1, s2, rate, zstar`` (see :func:`onset_expansion`): what
    :data:`ONSET_UNIVERSAL` stores.  About 0.8 s at 30 digits.
    """
    digits = check.integer("digits", digits, 15, 80)
    return {k: float(v) for k, v in _onset_universal(digits).items()}


#: Working precision at which :data:`ONSET_UNIVERSAL` was evaluated.
ONSET_UNIVERSAL_DIGITS = 40

#: ``onset_universal_constants(40)``, stored: universal numbers (no parameter enters them), so a
#: first call need not pay the ~1.6 s of mpmath quadrature (issue 23).  Their relative change
#: from 40 to 50 digits is below 5e-31 (so every double here is the correctly rounded value,
#: up to the rare double rounding); tests/test_asymptotics.py recomputes them in mpmath.
ONSET_UNIVERSAL: Mapping[str, float] = MappingProxyType({
    "J3": 1.262521038389834,
    "M1": 0.23133503779823025,
    "A1": 0.7920660088764602,
    "A2": -1.1938711303582863,
    "s1": 0.1832326201021293,
    "s2": -0.027620150130857318,
    "rate": 0.07020951173910281,
    "zstar": 0.3400915309429635,
})
#: Largest relative change of the stored coefficients between 40 and 50 digits (measured).
_ONSET_UNIVERSAL_CHANGE = 5e-31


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
        mpmath working precision (20 to 60).  Up to :data:`ONSET_UNIVERSAL_DIGITS`
        (40) the stored values are used (evaluated at 40 digits, so at least as
        precise as asked; ``digits`` of the result then says 40); above it the
        closed forms are evaluated at ``digits`` and ``digits + 10``.

    Returns
    -------
    OnsetExpansion

    Examples
    --------
    >>> round(onset_expansion(0.136).slope, 12)
    0.062299090835
    """
    beta = check.froude_slope("beta", beta)
    digits = check.integer("digits", digits, 20, 60)
    if digits <= ONSET_UNIVERSAL_DIGITS:
        hi: Mapping[str, float] = ONSET_UNIVERSAL
        digits, err = ONSET_UNIVERSAL_DIGITS, _ONSET_UNIVERSAL_CHANGE
    else:
        lo_mp, hi_mp = _onset_universal(digits), _onset_universal(digits + 10)
        keys = ("A1", "A2", "s1", "s2", "rate")
        err = max(float(abs(lo_mp[q] - hi_mp[q]) / abs(hi_mp[q])) for q in keys)
        hi = {k: float(v) for k, v in hi_mp.items()}
    K = 2.5 * beta
    return OnsetExpansion(
        beta=beta, slope=K * hi["s1"], second=K * hi["s2"], amplitude=K * hi["A1"],
        amplitude_second=K * hi["A2"], J3=hi["J3"], M1=hi["M1"],
        profile_rate=hi["rate"], closed_forms=frozen_forms(_ONSET_FORMS), digits=digits,
        error_estimate=float(max(err, 2.0 * np.finfo(float).eps)),
    )


def fr_onset(R: float | np.ndarray, beta: float = BETA_GLASS_BEADS) -> float | np.ndarray:
    """``Fr ~ s1 (R - 1) + s2 (R - 1)^2`` of Eq. 18 near onset (see :func:`onset_expansion`).

    ``R = H/H_stop`` in ``[0, R_MAX]``; ``Fr = 0`` for ``R <= 1`` (no flow below onset).
    """
    Rv = np.asarray(check.real_array("R", R), dtype=float)
    if np.any((Rv < 0) | (Rv > check.R_MAX)):
        bad = float(Rv[(Rv < 0) | (Rv > check.R_MAX)].ravel()[0])
        raise ValueError(f"R = {bad!r} is outside the valid range [0, {check.R_MAX:g}]")
    out = np.where(Rv > 1.0, np.asarray(onset_expansion(beta).fr(np.maximum(Rv, 1.0))), 0.0)
    return float(out) if out.ndim == 0 else out


# -- the dimensional problem, any Robin BCs and z_top ------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class OnsetSlope(Result):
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

    record_report = {"error_estimate": "digits"}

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
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # N: closed forms (mpmath), no discretisation
        return {"N": 0,
                "converged": True,
                "message": f"closed forms at {self.digits} digits"}


def _boundary_phase(ell: float, sa: mp.mpf) -> mp.mpf:
    """``arccot(ell sqrt a) = arctan(1/(ell sqrt a))``: 0 for Neumann, pi/2 for Dirichlet.

    Written without ``pi/2 - arctan(ell sqrt a)``, which cancels every digit once
    ``ell sqrt a`` exceeds 10^digits (``asymptotics --base robin:1e300`` divided by zero).
    """
    import mpmath as mp

    if math.isinf(ell):
        return mp.mpf(0)
    if ell == 0:
        return mp.pi / 2
    return mp.atan(1 / (mp.mpf(ell) * sa))


def _onset_dimensional(a: float, b: float, z_top: float, ell_s: float, ell_b: float,
                       dps: int) -> tuple[mp.mpf, ...]:
    """``(H_c, omega, delta, A, M)`` with ``g ~ A eps phi``, ``Fr/mu ~ sqrt(H_c) A M eps``.

    Solvability on [0, 1] with H-dependent Robin conditions (Lagrange identity):
    ``A = [2 q int phi^2 + phi(1) phi'(1) - phi(0) phi'(0)] / (b H_c^2 int phi^3 (H_c x + z_top)^(-1/2))``,
    ``q = a H_c^2 = omega^2``.
    """
    import mpmath as mp

    with mp.workdps(dps):
        sa = mp.sqrt(mp.mpf(a))
        ph_s, ph_b = _boundary_phase(ell_s, sa), _boundary_phase(ell_b, sa)
        om = ph_s + ph_b
        dl = ph_s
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
    import mpmath as mp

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
    static_hstop(problem)  # the one underflow policy for H_stop (Robin lengths ~1e300 at both ends)
    lo = _onset_dimensional(problem.a, problem.b, problem.z_top, ls, lb, digits)
    hi = _onset_dimensional(problem.a, problem.b, problem.z_top, ls, lb, digits + 10)
    Hc, om, dl, A, M = hi
    slope = float(mu * mp.sqrt(Hc) * A * M)
    slope_lo = float(mu * mp.sqrt(lo[0]) * lo[3] * lo[4])
    values = (float(Hc), slope, slope / float(Hc) if float(Hc) > 0 else math.inf, float(A))
    if not all(math.isfinite(v) and v != 0 for v in values):
        # e.g. Robin lengths ell sqrt(a) ~ 1e300 at both ends: H_stop ~ 1/(ell a) underflows
        raise ValueError(f"the onset expansion leaves the doubles for this layer (H_stop = {float(Hc):.3g}, "
                         f"ell_s = {ls!r}, ell_b = {lb!r}): valid range ell sqrt(a) <= 1e300 at one end at least")
    err = float(max(abs(slope - slope_lo) / abs(slope), 2.0 * np.finfo(float).eps))
    second = beff = None
    if problem.paper_bcs and problem.z_top == 0.0:
        beff = beta_eff_from_coefficients(problem.a, problem.b, mu)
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
    rheology: str | Rheology | None = None,
    beta: float | None = None,
    B: float | None = None,
) -> OnsetSlope:
    """:func:`onset_slope` of the incline at ``theta_deg`` (Jop by default; any rheology).

    ``z_top = 0`` (the exact problem) is the default here, unlike the solvers.
    """
    rh = resolve_rheology(material, rheology, beta=beta, B=B)
    problem = incline_problem(rh, theta_deg, 1.0, z_top=z_top, surface=parse_bc(surface), base=parse_bc(base))
    if not problem.a > 0:  # named in the user's terms, not by the problem's coefficient a
        raise ValueError(f"theta_deg = {float(theta_deg)!r} is at or below theta_1 = {rh.theta_range_deg[0]:.6g} "
                         "deg: g = 0 is stable at every H, there is no onset to expand")
    return onset_slope(problem, math.tan(math.radians(float(theta_deg))))
