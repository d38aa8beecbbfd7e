"""The data of Fig. 2b: H_stop/d against theta, Eq. 11, Eq. 14 and Robin base conditions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ngf_spectral.analysis.incline import incline_problem
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology, Material, hstop_empirical
from ngf_spectral.results import FrozenResult
from ngf_spectral.solvers.eigen import hstop_general

__all__ = ["HstopCurves", "hstop_curves"]


@dataclass(frozen=True)
class HstopCurves(FrozenResult):
    """H_stop/d against theta: Eq. 11, Eq. 14 and Robin base conditions.

    Attributes
    ----------
    theta_deg : ndarray
    eq11, eq14 : ndarray
        Closed forms (Neumann surface, Dirichlet base for Eq. 11).
    robin : dict ell -> ndarray
        Neumann surface, Robin base ``g + ell dg/dz = 0`` (ell in d), from the
        eigenproblem (:func:`ngf_spectral.eigen.hstop_general`).
    theta1_deg, theta2_deg : float
    N : int
        Degree of the eigen-solves (static modes, resolved to round-off).
    error_estimate : float
        Relative accuracy of the eigen roots (Brent tolerance).
    """

    theta_deg: np.ndarray
    eq11: np.ndarray
    eq14: np.ndarray
    robin: dict[float, np.ndarray]
    theta1_deg: float
    theta2_deg: float
    N: int = 16
    error_estimate: float = 1e-14


def hstop_curves(material: Material = GLASS_BEADS, *, theta_deg: Sequence[float] | np.ndarray | None = None,
                 robin_ells: Sequence[float] = (0.5, 1.0, 2.0)) -> HstopCurves:
    """The data of Fig. 2b (Eq. 11 and Eq. 14) plus Robin base conditions."""
    jop = JopRheology(material)
    t1, t2 = jop.theta_range_deg
    th = np.linspace(t1 + 0.05, t2 - 0.02, 120) if theta_deg is None else np.asarray(theta_deg, dtype=float)
    eq11 = np.asarray(jop.hstop(th), dtype=float)
    eq14 = np.asarray(hstop_empirical(th, material), dtype=float)
    robin = {}
    for ell in robin_ells:
        base = RobinBC(float(ell))
        robin[float(ell)] = np.array([
            hstop_general(incline_problem(jop, float(t), 1.0, z_top=0.0, base=base)) for t in th])
    return HstopCurves(th, eq11, eq14, robin, t1, t2)
