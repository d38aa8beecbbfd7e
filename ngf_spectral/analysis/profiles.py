"""The data of Fig. 4b: velocity profiles at one angle for several H/H_stop (Eq. 19)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.incline import incline_curve
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    Material,
    Rheology,
    rheology_or_jop,
)
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import SteadyState

__all__ = ["FIG4B_R", "ProfileSet", "profile_sets", "velocity_at"]

#: Relative heights of Fig. 4b.
FIG4B_R: tuple[float, ...] = (1.1, 1.9, 2.7, 4.1, 6.4, 20.0)


@dataclass(frozen=True, repr=False, eq=False)
class ProfileSet(Result):
    """Velocity profiles at one angle for several H/H_stop (one ``z_top``).

    Attributes
    ----------
    theta_deg, z_top, hstop_over_d : float
    R, H, Fr, surface_velocity : ndarray
        Per profile; velocities in sqrt(G d).
    s : ndarray
        ``z/H`` samples (shared).
    v_over_vs : ndarray, shape (len(R), len(s))
        ``v/v_surface`` at ``s`` (spectral interpolation of Eq. 19).
    N : ndarray of int
    error_estimate : ndarray
        Relative error of each profile (of ``g``, and so of the velocity).
    """

    record_report = {"N": "v_over_vs", "error_estimate": "N"}

    theta_deg: float
    z_top: float
    hstop_over_d: float
    R: np.ndarray
    H: np.ndarray
    Fr: np.ndarray
    surface_velocity: np.ndarray
    s: np.ndarray
    v_over_vs: np.ndarray

    def _derive_report(self) -> dict[str, Any]:
        # converged: every state is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"{self.R.size} profiles at theta = {self.theta_deg:g} deg"}


def velocity_at(state: SteadyState, mu: float, z: np.ndarray) -> np.ndarray:
    return state.mesh.evaluate(mu * state.integral_to_base(), z)


def profile_sets(theta_deg: float = 24.0, R: Sequence[float] = FIG4B_R, z_tops: Sequence[float] = (0.5, 0.0),
                 material: Material = GLASS_BEADS, tol: float = 1e-10, samples: int = 201,
                 rheology: Rheology | None = None) -> list[ProfileSet]:
    """Fig. 4b data: one continuation per ``z_top`` through ``H = R H_stop(theta)``.

    ``rheology`` (any :class:`Rheology`; default the Jop law of ``material``) sets
    H_stop (Eq. 11 for it) and the flows.
    """
    rh = rheology_or_jop(material, rheology)
    hs = float(rh.hstop(theta_deg))
    Rv = check.real_array("R", R)
    H = Rv * hs
    s = np.linspace(0.0, 1.0, samples)
    mu = math.tan(math.radians(theta_deg))
    out = []
    for zt in z_tops:
        flows = incline_curve(rh, theta_deg, H, z_top=float(zt), tol=tol)
        V = []
        for f in flows:
            assert f.state is not None
            V.append(velocity_at(f.state, mu, s * f.H_over_d) / f.surface_velocity)
        out.append(ProfileSet(float(theta_deg), float(zt), hs, Rv.copy(), H, np.array([f.Fr for f in flows]),
                              np.array([f.surface_velocity for f in flows]), s, np.array(V),
                              N=np.array([f.N for f in flows]), error_estimate=np.array([f.error_estimate for f in flows])))
    return out
