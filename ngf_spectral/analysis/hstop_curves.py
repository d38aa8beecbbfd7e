"""The data of Fig. 2b: H_stop/d against theta, Eq. 11, Eq. 14 and Robin base conditions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral.analysis.spec import Incline
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    Material,
    Rheology,
    hstop_empirical,
    rheology_or_jop,
)
from ngf_spectral.results import Result

__all__ = ["HstopCurves", "hstop_curves"]


@dataclass(frozen=True, repr=False, eq=False)
class HstopCurves(Result):
    """H_stop/d against theta: Eq. 11, Eq. 14 and Robin base conditions.

    Attributes
    ----------
    theta_deg : ndarray
    eq11, eq14 : ndarray
        Closed forms (Neumann surface, Dirichlet base for Eq. 11).
    robin : dict ell -> ndarray
        Neumann surface, Robin base ``g + ell dg/dz = 0`` (ell in d), from the
        static layer's equation (:meth:`ngf_spectral.analysis.spec.Incline.hstop`).
    theta1_deg, theta2_deg : float
    N : int
        0: every curve is a closed form (no discretisation).
    error_estimate : float
        Largest relative error bound over the Robin curves (as returned by
        :meth:`~ngf_spectral.analysis.spec.Incline.hstop`).
    """

    record_report = {"N": "theta2_deg", "error_estimate": "N"}

    report_defaults = {"N": 0, "error_estimate": 0.0}

    theta_deg: np.ndarray
    eq11: np.ndarray
    eq14: np.ndarray
    robin: dict[float, np.ndarray]
    theta1_deg: float
    theta2_deg: float

    def _derive_report(self) -> dict[str, Any]:
        # converged: closed forms
        return {"converged": True,
                "message": "closed forms: Eq. 11, Eq. 14 and the Robin layer's root"}


def hstop_curves(material: Material = GLASS_BEADS, *, theta_deg: Sequence[float] | np.ndarray | None = None,
                 robin_ells: Sequence[float] = (0.5, 1.0, 2.0), rheology: Rheology | None = None) -> HstopCurves:
    """The data of Fig. 2b (Eq. 11 and Eq. 14) plus Robin base conditions.

    ``rheology`` (any :class:`Rheology`; default the Jop law of ``material``) gives
    the theory's curves (``eq11`` is then its Eq. 11); Eq. 14 is the material's fit.
    """
    jop = rheology_or_jop(material, rheology)
    material = jop.material
    t1, t2 = jop.theta_range_deg
    th = np.linspace(t1 + 0.05, t2 - 0.02, 120) if theta_deg is None else np.asarray(theta_deg, dtype=float)
    eq11 = np.asarray(jop.hstop(th), dtype=float)
    eq14 = np.asarray(hstop_empirical(th, material), dtype=float)
    robin, err = {}, 0.0
    for ell in robin_ells:
        hs = Incline(jop, base=RobinBC(float(ell))).hstop(th)  # the one policy, all angles at once
        robin[float(ell)] = np.asarray(hs.hstop_over_d, dtype=float)
        err = max(err, float(np.max(hs.error_estimate, initial=0.0)))
    return HstopCurves(th, eq11, eq14, robin, t1, t2, N=0, error_estimate=err)
