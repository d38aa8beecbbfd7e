"""One universal Froude function: every rheology of the unified form maps onto Eq. 18 (z_top = 0).

With ``x = z/H``, ``H = R H_stop`` and ``g = (a/b) sqrt(H) G`` the steady
incline problem becomes Eq. 18 with an effective slope ``beta_eff(theta)``;
:func:`eq18_branch` computes (and shares) the branch of Eq. 18 that all of
them use.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.asymptotics.constants import (
    beta_eff_from_coefficients,
)
from ngf_spectral.analysis.asymptotics.tall_layer import surface_layer
from ngf_spectral.analysis.incline import scaled_branch
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, Rheology
from ngf_spectral.solvers.continuation import Branch

__all__ = ["eq18_branch", "branch_reaching", "beta_eff", "universal_froude", "surface_shear_rate_limit"]

log = logging.getLogger(__name__)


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
    # validated as every public number is: "24" was read as 24.0, 10**400 overflowed
    th = np.atleast_1d(check.real_array("theta_deg", theta_deg))
    lo, hi = rheology.theta_range_deg
    out = np.empty(th.shape)
    for i, t in enumerate(th.ravel()):
        if not lo < t < hi:
            raise ValueError(f"theta_deg = {check.show(t)} is outside the valid range ({lo:.6g}, {hi:.6g}) "
                             f"of the {rheology.name} rheology")
        a, b = rheology.steady_coefficients(float(t))
        out.flat[i] = beta_eff_from_coefficients(a, b, math.tan(math.radians(float(t))))
    return float(out[0]) if np.ndim(theta_deg) == 0 else out


_BRANCHES: dict[tuple[float, float], list[Branch]] = {}


def eq18_branch(R_max: float = 1.0e3, beta: float = BETA_GLASS_BEADS, tol: float = 1e-10) -> Branch:
    """A flowing branch of Eq. 18 from R = 1 to at least ``R_max``, computed once and reused.

    Branches are kept per ``(beta, tol)``; a call is served by the shortest
    stored branch that reaches ``R_max`` (so one branch to 1e4 serves every
    later request).  The branch is shared: do not modify it.
    """
    R_max = check.in_range("R_max", R_max, 1.0, 1e5, lo_open=True)
    beta = check.froude_slope("beta", beta)
    tol = check.tolerance("tol", tol)
    stored = _BRANCHES.setdefault((beta, tol), [])
    reach = [b for b in stored if b.points[-1].parameter >= R_max * (1 - 1e-12)]
    if reach:
        return min(reach, key=lambda b: b.points[-1].parameter)
    log.debug("computing the Eq. 18 branch to R = %g (beta = %g, tol = %g)", R_max, beta, tol)
    br = scaled_branch(R_max, beta, tol)
    stored.append(br)
    return br


def branch_reaching(R_max: float, beta: float, branch: Branch | None) -> Branch:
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
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    theta = check.angle_deg("theta_deg", theta_deg)  # one angle (an array gave numpy's TypeError)
    Hs = np.atleast_1d(check.real_array("H_over_d", H_over_d))
    if Hs.ndim != 1 or Hs.size == 0 or np.any(Hs <= 0):
        raise ValueError(f"H_over_d must be positive thicknesses (a number or a 1-D array), got {check.show(H_over_d)}")
    beta_eff(rheology, theta)  # theta inside the flowing range, before any solve
    hs = float(rheology.hstop(theta))
    R = Hs / hs
    beta = BETA_GLASS_BEADS
    br = branch_reaching(float(np.max(R)), beta, branch)
    fr18 = np.array([0.0 if r <= 1.0 else br.solve_at(float(r)).froude_number(r) for r in R])
    out = beta_eff(rheology, theta) / beta * fr18
    return float(out[0]) if np.ndim(H_over_d) == 0 else out


def surface_shear_rate_limit(rheology: Rheology, theta_deg: float) -> float:
    """Surface shear rate ``mu g(0)`` of a tall layer (``H -> inf``, ``z_top = 0``), in sqrt(G/d).

    ``mu a^(3/4) h0 / b`` with h0 of :func:`surface_layer`: finite and independent
    of H, whereas the Bagnold profile has zero shear rate at the surface.
    """
    a, b = rheology.steady_coefficients(theta_deg)
    mu = math.tan(math.radians(float(theta_deg)))
    return mu * a**0.75 * surface_layer().h0 / b
