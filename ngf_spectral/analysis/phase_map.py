"""The flow / no-flow map in (theta, H) with Fr, for the Jop rheology (beyond the paper)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral.analysis.incline import incline_curve
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    Material,
    Rheology,
    rheology_or_jop,
)
from ngf_spectral.results import Result

__all__ = ["PhaseMap", "phase_map"]


@dataclass(frozen=True, repr=False, eq=False)
class PhaseMap(Result):
    """Fr over the flowing region of (theta, H) for the Jop rheology.

    The grid is curvilinear: at each angle, ``H`` runs log-uniformly from
    ``H_stop(theta)`` (Eq. 11; Fr = 0 there) to ``H_max``, so the flow/no-flow
    boundary is a grid line and Fr is smooth on the grid.

    Attributes
    ----------
    theta_deg : ndarray (n_theta,)
    H : ndarray (n_H, n_theta)
    Fr : ndarray (n_H, n_theta)
    hstop : ndarray (n_theta,)
    z_top : float
    N : int
    error_estimate : float
        Largest relative error of ``Fr``.
    """

    record_report = {"N": "z_top", "error_estimate": "N"}

    theta_deg: np.ndarray
    H: np.ndarray
    Fr: np.ndarray
    hstop: np.ndarray
    z_top: float

    def _derive_report(self) -> dict[str, Any]:
        # converged: every flow is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"Fr on {self.H.shape[0]} x {self.H.shape[1]} (H, theta) points"}


def phase_map(theta_deg: Sequence[float] | np.ndarray | None = None, n_H: int = 24, *, H_max: float = 60.0,
              material: Material = GLASS_BEADS, z_top: float = 0.5, tol: float = 1e-8,
              rheology: Rheology | None = None) -> PhaseMap:
    """The flow / no-flow map with Fr, one continuation per angle (``n_H`` thicknesses each).

    ``rheology``: any :class:`Rheology` (default the Jop law of ``material``).
    """
    jop = rheology_or_jop(material, rheology)
    t1, t2 = jop.theta_range_deg
    th = np.linspace(t1 + 0.25, t2 - 0.45, 20) if theta_deg is None else np.asarray(theta_deg, dtype=float)
    hs = np.asarray(jop.hstop(th), dtype=float)
    if np.any(hs >= H_max):
        raise ValueError(f"H_max = {H_max!r} must exceed H_stop at every angle (max {float(hs.max()):.3g})")
    s = np.linspace(0.0, 1.0, n_H)
    H = hs[None, :] * (H_max / hs[None, :]) ** s[:, None]
    Fr = np.zeros_like(H)
    N, err = 0, 0.0
    for j, t in enumerate(th):
        flows = incline_curve(jop, float(t), H[1:, j], z_top=z_top, tol=tol)
        Fr[1:, j] = [f.Fr for f in flows]
        N = max(N, max(f.N for f in flows))
        err = max(err, max(f.error_estimate for f in flows))
    return PhaseMap(th, H, Fr, hs, z_top, N=N, error_estimate=err)
