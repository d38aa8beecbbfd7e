"""The one H_stop policy: which formula, which limits, which error bound.

Every H_stop the toolkit reports -- the ``hstop`` CLI, incline flows, Froude
curves, figures, calibration -- comes from here or from the two functions
this module delegates to, so the same layer never gets two answers:

* ``theta <= theta_1`` (``mu <= mu_s``, including an angle a few ulps above
  ``arctan mu_s``: :meth:`Rheology.flow_masks <ngf_spectral.model.rheology.Rheology.flow_masks>`):
  ``inf`` -- the static layer is stable at every thickness;
* ``theta >= theta_2`` (Jop and consistent rheologies): ``0`` -- every layer
  flows (and accelerates: there is no steady state);
* the paper's BCs (Neumann surface, Dirichlet base): the closed form Eq. (11),
  ``H_stop = (pi A/2)/sqrt(k I_loc)`` (:meth:`Rheology.hstop`);
* any other Robin BCs: the closed-form root of the static layer's scalar
  equation (:func:`ngf_spectral.solvers.static_layer.static_hstop`),
  ``H_stop = (arctan(1/(ell_s sqrt a)) + arctan(1/(ell_b sqrt a)))/sqrt a``,
  ``a = k I_loc / A^2``.

Error estimate: the rounding of the formula (``HSTOP_RTOL = 4 eps``
relative) plus the rounding of the coefficient ``a`` from the angle, which
the map ``mu -> k I_loc`` amplifies near the ends of the flowing range by
``mu/(mu - mu_s)`` and ``mu/(mu2 - mu)`` (the factors ``mu - mu_s`` and ``mu2
- mu`` of every built-in rheology), carried through ``|d ln H/d ln a|``.  The
Chebyshev eigen solver (:func:`ngf_spectral.solvers.eigen.hstop_chebyshev`)
is the independent check in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import Rheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.static_layer import HSTOP_RTOL, hstop_log_slope, static_hstop

__all__ = ["Hstop", "stopping_height", "problem_hstop", "METHOD_EQ11", "METHOD_ROBIN", "METHOD_STATIC",
           "METHOD_RUNAWAY"]

METHOD_EQ11 = "closed form (Eq. 11)"
METHOD_ROBIN = "eigenproblem (Robin BCs), closed-form root of its transcendental equation"
METHOD_STATIC = "theta <= theta_1 (stable at every H)"
METHOD_RUNAWAY = "theta >= theta_2 (every layer flows)"
_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True, repr=False, eq=False)
class Hstop(Result):
    """A stopping height with its report.

    Attributes
    ----------
    hstop_over_d : float
        ``H_stop`` in the problem's length unit (grain diameters d for the
        incline); ``inf`` or ``0`` for the limits.
    error_estimate : float
        Relative error bound of ``hstop_over_d`` (rounding of the formula and of its
        coefficient; 0 for the exact limits).
    method : str
        One of ``METHOD_EQ11``, ``METHOD_ROBIN``, ``METHOD_STATIC``, ``METHOD_RUNAWAY``.
    N : int
        0: closed forms, no discretisation.
    converged : bool
        True (closed forms); kept for the common report.
    message : str
    """

    record_report = {"error_estimate": "hstop_over_d", "N": "method", "converged": "N", "message": "converged"}

    report_defaults = {"N": 0, "converged": True, "message": ""}

    hstop_over_d: float
    method: str

    def as_dict(self) -> dict[str, object]:
        return {"hstop_over_d": self.hstop_over_d, "error_estimate": self.error_estimate, "method": self.method,
                "N": self.N, "converged": self.converged, "message": self.message}


def _input_rounding(mu: float, rheology: Rheology) -> float:
    """Relative rounding of ``a(theta)``: tan, then the factors (mu - mu_s) and (mu2 - mu)."""
    rel = 4.0 * _EPS * (1.0 + abs(mu) / abs(mu - rheology.mu_min))
    if math.isfinite(rheology.mu_max):
        rel += 4.0 * _EPS * abs(mu) / abs(rheology.mu_max - mu)
    return rel


def stopping_height(rheology: Rheology, theta_deg: float, *, surface: str | RobinBC = "neumann",
                    base: str | RobinBC = "dirichlet") -> Hstop:
    """H_stop/d of a layer at ``theta_deg`` (the policy of the module docstring).

    Parameters
    ----------
    rheology : Rheology
    theta_deg : float
        Angle in degrees, in (0, 90).
    surface, base : str or RobinBC
        Fluidity BCs (``"neumann"``, ``"dirichlet"``, ``"robin:ELL"``, ELL in d).

    Raises
    ------
    ValueError
        Bad rheology, angle or BC; ``a = k I_loc/A^2`` subnormal for Robin BCs.
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology (e.g. make_rheology('jop', material)), got {rheology!r}")
    theta = check.angle_deg("theta_deg", theta_deg)
    sb, bb = parse_bc(surface), parse_bc(base)
    mu = math.tan(math.radians(theta))
    static, runaway = rheology.flow_masks(mu)
    if static:
        return Hstop(math.inf, error_estimate=0.0, method=METHOD_STATIC, message=f"theta = {theta:g} deg is at or below theta_1 = "
                     f"{rheology.theta_range_deg[0]:.6g} deg: no flow at any thickness")
    if runaway:
        return Hstop(0.0, error_estimate=0.0, method=METHOD_RUNAWAY, message=f"theta = {theta:g} deg is at or above theta_2 = "
                     f"{rheology.theta_range_deg[1]:.6g} deg: every layer flows (no steady state)")
    rel_a = _input_rounding(mu, rheology)
    if sb.ell == math.inf and bb.ell == 0.0:
        h = float(rheology.hstop(theta))
        # H ~ a^(-1/2): half the coefficient's relative error, plus the formula's rounding
        return Hstop(h, error_estimate=HSTOP_RTOL + 0.5 * rel_a, method=METHOD_EQ11, message="H_stop = (pi A/2)/sqrt(k I_loc)")
    a = float(rheology.source(mu)) / rheology.material.A ** 2  # as Rheology.steady_coefficients
    res = static_hstop(FluidityProblem(a=a, b=0.0, H=1.0, surface=sb, base=bb))
    if res.hstop == 0.0:  # Neumann at both ends
        return Hstop(0.0, error_estimate=0.0, method=METHOD_ROBIN, message=res.message)
    slope = hstop_log_slope(a, sb, bb)
    return Hstop(res.hstop, error_estimate=res.error_estimate + abs(slope) * rel_a, method=METHOD_ROBIN,
                 message=res.message)


def problem_hstop(problem: FluidityProblem) -> Hstop:
    """H_stop of a :class:`FluidityProblem` (its ``a`` and BCs; ``H``, ``b``, ``z_top`` ignored).

    ``a <= 0``: inf; paper BCs: ``problem.hstop_default`` (Eq. 11 in ``a``);
    otherwise :func:`~ngf_spectral.solvers.static_layer.static_hstop`.  The
    error estimate is the formula's rounding (``a`` is taken as exact).
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    if problem.a <= 0:
        return Hstop(math.inf, error_estimate=0.0, method=METHOD_STATIC, message=f"a = {problem.a!r} <= 0: stable at every H")
    if problem.paper_bcs:
        h = problem.hstop_default
        return Hstop(h, error_estimate=HSTOP_RTOL, method=METHOD_EQ11, message="H_stop = pi/(2 sqrt(a))")
    res = static_hstop(problem)
    return Hstop(res.hstop, error_estimate=res.error_estimate, method=METHOD_ROBIN, message=res.message)
