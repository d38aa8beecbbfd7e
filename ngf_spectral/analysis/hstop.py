"""H_stop entry points that predate :class:`~ngf_spectral.analysis.spec.Incline` (thin conveniences).

The one H_stop policy -- which formula, which limits, which error bound -- is
:meth:`Incline.hstop <ngf_spectral.analysis.spec.Incline.hstop>` (module notes of
:mod:`ngf_spectral.analysis.spec`); every H_stop the toolkit reports (the ``hstop``
CLI, incline flows, Froude curves, figures, calibration) comes from it.  Here:

* :func:`stopping_height` -- ``Incline(rheology, surface=, base=).hstop(theta)``;
* :func:`problem_hstop` -- H_stop of a bare :class:`FluidityProblem` (its ``a`` and BCs),
  for the solvers' families that have no rheology.

:class:`Hstop` and the ``METHOD_*`` names are re-exported from the spec module.
"""

from __future__ import annotations

import math

from ngf_spectral import validation as check
from ngf_spectral.analysis.spec import (
    METHOD_EQ11,
    METHOD_ROBIN,
    METHOD_RUNAWAY,
    METHOD_STATIC,
    Hstop,
    Incline,
)
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import Rheology
from ngf_spectral.solvers.static_layer import HSTOP_RTOL, static_hstop

__all__ = ["Hstop", "stopping_height", "problem_hstop", "problem_hstop_over_d", "METHOD_EQ11", "METHOD_ROBIN", "METHOD_STATIC",
           "METHOD_RUNAWAY"]


def stopping_height(rheology: Rheology, theta_deg: float, *, surface: str | RobinBC = "neumann",
                    base: str | RobinBC = "dirichlet") -> Hstop:
    """H_stop/d of a layer at ``theta_deg``: ``Incline(rheology, surface=, base=).hstop(theta_deg)``.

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
    sb, bb = parse_bc(surface), parse_bc(base)
    # a scalar angle here (Incline.hstop takes arrays); its small-angle warning is Incline.hstop's
    theta = check.in_range("theta_deg", theta_deg, 0.0, 90.0, lo_open=True, hi_open=True)
    return Incline(rheology, surface=sb, base=bb).hstop(theta)


def problem_hstop(problem: FluidityProblem) -> Hstop:
    """H_stop of a :class:`FluidityProblem` (its ``a`` and BCs; ``H``, ``b``, ``z_top`` ignored).

    ``a <= 0``: inf; paper BCs: ``problem.hstop_default`` (Eq. 11 in ``a``);
    otherwise :func:`~ngf_spectral.solvers.static_layer.static_hstop`.  The
    error estimate is the formula's rounding (``a`` is taken as exact).
    """
    h, method, err, message = _problem_hstop_parts(problem)
    return Hstop(h, method, error_estimate=err, message=message)


def problem_hstop_over_d(problem: FluidityProblem) -> float:
    """``problem_hstop(problem).hstop_over_d``, without building the result (a single solve asks
    for the number only, issue 23)."""
    return _problem_hstop_parts(problem)[0]


def _problem_hstop_parts(problem: FluidityProblem) -> tuple[float, str, float, str]:
    """``(hstop, method, error_estimate, message)`` of :func:`problem_hstop` (the one policy)."""
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    if problem.a <= 0:
        return math.inf, METHOD_STATIC, 0.0, f"a = {problem.a!r} <= 0: stable at every H"
    if problem.paper_bcs:
        return problem.hstop_default, METHOD_EQ11, HSTOP_RTOL, "H_stop = pi/(2 sqrt(a))"
    res = static_hstop(problem)
    return res.hstop, METHOD_ROBIN, res.error_estimate, res.message
