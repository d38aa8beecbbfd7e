"""Numbers for the paper's words: how well does Fr collapse against H/H_stop (Fig. 5)?

The paper (Fig. 5 and Section 5) says that with the Jop rheology and the
theory's own H_stop (Eq. 11) there is "no one-to-one correspondence", that
with the empirical H_stop of Eq. 14 "a rather strong collapse" emerges, and
that the consistent rheology (Eqs. 15-17) "requires" a collapse (Eq. 18).
This module puts numbers on that, variant by variant:

* ``spread(R)`` -- at matched relative heights ``R = H/H_stop`` (each angle
  solved at ``H = R H_stop(theta)``, no interpolation), the relative spread
  ``(max_theta Fr - min_theta Fr) / mean_theta Fr`` across the six angles;
  reported as its maximum and RMS over ``R`` in [2, 20].
* the RMS (and largest) relative deviation ``(Fr - beta R)/(beta R)`` of the
  figure's points (H = 12-80 d) from the experimental line Eq. 13 for ``R > 2``.

and also the gap between the two stopping curves, Eq. 11 against Eq. 14, in
H_stop at given theta and in theta_stop at given H.

Units: H in grain diameters d; Fr dimensionless; angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ngf_spectral import validation as check
from ngf_spectral.analysis.incline import incline_curve
from ngf_spectral.model.rheology import (
    BETA_GLASS_BEADS,
    GLASS_BEADS,
    Material,
    hstop_empirical,
    make_rheology,
)
from ngf_spectral.results import Result

__all__ = [
    "PAPER_ANGLES_DEG",
    "FIG5_H_OVER_D",
    "MATCHED_R",
    "VARIANTS",
    "FroudeSeries",
    "FroudeVariant",
    "CollapseMetrics",
    "HstopGap",
    "froude_variants",
    "collapse_metrics",
    "theta_stop",
    "hstop_gap",
]

#: The angles of Fig. 5, in degrees.
PAPER_ANGLES_DEG: tuple[float, ...] = (22.5, 24.0, 25.5, 27.0, 28.5, 30.0)
#: Thicknesses of the Fig. 5 points ("varying H from 12-80 d").
FIG5_H_OVER_D: tuple[float, ...] = (12.0, 16.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0, 70.0, 80.0)
#: Relative heights at which the angles are compared (spread metric).
MATCHED_R: tuple[float, ...] = (2.0, 3.0, 5.0, 7.0, 10.0, 14.0, 20.0)

#: key -> (description, rheology, z_top, H_stop used for R)
VARIANTS: dict[str, tuple[str, str, float, str]] = {
    "a": ("Jop (Eq. 3), H_stop Eq. 11", "jop", 0.5, "eq11"),
    "b": ("Jop (Eq. 3), H_stop Eq. 14", "jop", 0.5, "eq14"),
    "c": ("consistent, exact B (Eq. 15), z_top = d/2", "consistent", 0.5, "eq11"),
    "c0": ("consistent, exact B (Eq. 15), z_top = 0", "consistent", 0.0, "eq11"),
}


@dataclass(frozen=True, repr=False, eq=False)
class FroudeSeries(Result):
    """Fr against H at one angle, with the H_stop used to form R = H/H_stop.

    Attributes
    ----------
    theta_deg : float
    H : ndarray
        Thicknesses in d.
    Fr : ndarray
        Froude numbers (0 where the layer does not flow).
    hstop : float
        H_stop/d used for the relative height (Eq. 11 or Eq. 14).
    N : int
        Largest polynomial degree among the solutions.
    error_estimate : float
        Largest estimated relative error of Fr.
    """

    record_report = {"N": "hstop", "error_estimate": "N"}

    theta_deg: float
    H: np.ndarray
    Fr: np.ndarray
    hstop: float

    def _derive_report(self) -> dict[str, Any]:
        # converged: every flow is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"Fr at {self.H.size} thicknesses, theta = {self.theta_deg:g} deg"}

    @property
    def R(self) -> np.ndarray:
        return self.H / self.hstop


@dataclass(frozen=True, repr=False, eq=False)
class FroudeVariant(Result):
    """One panel of Fig. 5: the figure's points and the matched-R points, per angle."""

    key: str
    description: str
    rheology: str
    z_top: float
    hstop_source: str
    figure: tuple[FroudeSeries, ...]
    matched: tuple[FroudeSeries, ...]
    R_matched: np.ndarray

    def _derive_report(self) -> dict[str, Any]:
        return {"N": max(s.N for s in self.figure + self.matched),
                "converged": True,
                "message": f"{self.description}: {len(self.figure)} angles",
                "error_estimate": max(s.error_estimate for s in self.figure + self.matched)}


@dataclass(frozen=True, repr=False, eq=False)
class CollapseMetrics(Result):
    """How well one variant collapses (see the module docstring).

    Attributes
    ----------
    key, description : str
    R : ndarray
        The matched relative heights.
    spread : ndarray
        ``(max - min)/mean`` of Fr across the angles at each R.
    spread_max, spread_rms : float
    beta_rms, beta_max : float
        RMS and largest ``|Fr - beta R|/(beta R)`` over the figure's points with R > R_min.
    points : int
        Number of figure points entering the beta metrics.
    N : int
    error_estimate : float
        Largest estimated relative error of the Fr values used.
    """

    record_report = {"N": "points", "error_estimate": "N"}

    key: str
    description: str
    R: np.ndarray
    spread: np.ndarray
    spread_max: float
    spread_rms: float
    beta_rms: float
    beta_max: float
    points: int

    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True,
                "message": f"{self.description}: spread_max = {self.spread_max:.3g}, beta_rms = {self.beta_rms:.3g}"}


def _hstop_of(source: str, material: Material) -> Callable[[float], float]:
    jop = make_rheology("jop", material)
    if source == "eq11":
        return lambda th: float(jop.hstop(th))
    if source == "eq14":
        return lambda th: float(hstop_empirical(th, material))
    raise ValueError(f"hstop source {source!r} is not one of eq11, eq14")


def froude_variants(
    keys: Sequence[str] = ("a", "b", "c", "c0"),
    *,
    angles: Sequence[float] = PAPER_ANGLES_DEG,
    H: Sequence[float] = FIG5_H_OVER_D,
    R_matched: Sequence[float] = MATCHED_R,
    material: Material = GLASS_BEADS,
    beta: float = BETA_GLASS_BEADS,
    tol: float = 1e-10,
) -> dict[str, FroudeVariant]:
    """Fr for the variants of Fig. 5, one continuation per (rheology, z_top, angle).

    Variants sharing a rheology and ``z_top`` (a and b) share the solutions:
    each angle is solved once for the union of the figure's H and the
    matched-R thicknesses ``R H_stop(theta)`` of every variant that needs it.
    """
    unknown = [k for k in keys if k not in VARIANTS]
    if unknown:
        raise ValueError(f"variant {unknown[0]!r} is not one of {', '.join(VARIANTS)}")
    H_all = np.asarray(H, dtype=float)
    Rm = np.asarray(R_matched, dtype=float)
    groups: dict[tuple[str, float], list[str]] = {}
    for k in keys:
        _, rh, zt, _ = VARIANTS[k]
        groups.setdefault((rh, zt), []).append(k)
    series: dict[str, tuple[list[FroudeSeries], list[FroudeSeries]]] = {k: ([], []) for k in keys}
    for (rh_name, zt), members in groups.items():
        rheology = make_rheology(rh_name, material, beta=beta if rh_name == "consistent" else None)
        for th in angles:
            hs = {k: _hstop_of(VARIANTS[k][3], material)(th) for k in members}
            wanted = [H_all] + [Rm * hs[k] for k in members]
            allH = np.unique(np.concatenate(wanted))
            flows = incline_curve(rheology, th, allH, z_top=zt, tol=tol)
            table = {float(h): f for h, f in zip(allH, flows, strict=True)}

            def pick(hv: np.ndarray, hstop: float, table: dict = table, th: float = th) -> FroudeSeries:
                fs = [table[float(h)] for h in hv]
                return FroudeSeries(float(th), hv.copy(), np.array([f.Fr for f in fs]), hstop,
                                    N=max(f.N for f in fs), error_estimate=max(f.error_estimate for f in fs))

            for k in members:
                series[k][0].append(pick(H_all, hs[k]))
                series[k][1].append(pick(Rm * hs[k], hs[k]))
    out = {}
    for k in keys:
        desc, rh_name, zt, src = VARIANTS[k]
        out[k] = FroudeVariant(k, desc, rh_name, zt, src, tuple(series[k][0]), tuple(series[k][1]), Rm.copy())
    return out


def collapse_metrics(variant: FroudeVariant, beta: float = BETA_GLASS_BEADS, R_min: float = 2.0) -> CollapseMetrics:
    """The spread across angles at matched R and the deviation from ``beta R`` (Eq. 13)."""
    beta = check.froude_slope("beta", beta)
    F = np.array([s.Fr for s in variant.matched])  # (angles, R)
    mean = F.mean(axis=0)
    spread = np.where(mean > 0, (F.max(axis=0) - F.min(axis=0)) / np.where(mean > 0, mean, 1.0), np.inf)
    dev: list[float] = []
    for s in variant.figure:
        R = s.R
        sel = R > R_min
        dev.extend(np.abs(s.Fr[sel] - beta * R[sel]) / (beta * R[sel]))
    dev_a = np.array(dev)
    return CollapseMetrics(
        key=variant.key, description=variant.description, R=variant.R_matched.copy(), spread=spread,
        spread_max=float(np.max(spread)), spread_rms=float(np.sqrt(np.mean(spread**2))),
        beta_rms=float(np.sqrt(np.mean(dev_a**2))) if dev_a.size else math.nan,
        beta_max=float(np.max(dev_a)) if dev_a.size else math.nan, points=int(dev_a.size),
        N=variant.N, error_estimate=variant.error_estimate,
    )


# -- Eq. 11 against Eq. 14 ------------------------------------------------------------
def theta_stop(hstop: Callable[[float], float], H: float, material: Material = GLASS_BEADS) -> float:
    """The angle (deg) at which ``hstop(theta) = H``: a layer of thickness H stops below it.

    ``hstop`` decreases from inf at theta_1 to 0 at theta_2, so the root is
    bracketed there (found by Brent's method to 1e-13 deg).
    """
    H = check.positive("H", H)
    t1, t2 = material.theta1_deg, material.theta2_deg
    span = t2 - t1
    return float(brentq(lambda th: hstop(th) - H, t1 + 1e-12 * span, t2 - 1e-12 * span, xtol=1e-13, rtol=1e-15))


@dataclass(frozen=True, repr=False, eq=False)
class HstopGap(Result):
    """Eq. 11 against Eq. 14.

    Attributes
    ----------
    theta_deg : ndarray
    hstop_eq11, hstop_eq14 : ndarray
        H_stop/d at ``theta_deg``.
    H : ndarray
        Thicknesses in d.
    theta_stop_eq11, theta_stop_eq14 : ndarray
        theta_stop(H) in degrees from each curve.
    """

    theta_deg: np.ndarray
    hstop_eq11: np.ndarray
    hstop_eq14: np.ndarray
    H: np.ndarray
    theta_stop_eq11: np.ndarray
    theta_stop_eq14: np.ndarray

    def _derive_report(self) -> dict[str, Any]:
        # N: closed forms and their roots
        return {"N": 0,
                "converged": True,
                "message": "closed forms (Eqs. 11, 14); theta_stop by Brent's method (xtol 1e-13 deg, rtol 1e-15)",
                "error_estimate": self._error_estimate_of_fields()}

    def _error_estimate_of_fields(self) -> float:
        """Relative bound of the roots theta_stop (Brent's xtol and rtol; the H_stop are closed forms)."""
        th = np.concatenate([np.ravel(self.theta_stop_eq11), np.ravel(self.theta_stop_eq14)])
        th = th[np.isfinite(th) & (th > 0)]
        return float(np.max((1e-13 + 4e-15 * th) / th)) if th.size else 0.0

    @property
    def hstop_ratio(self) -> np.ndarray:
        """Eq. 11 / Eq. 14 at each angle."""
        return self.hstop_eq11 / self.hstop_eq14

    @property
    def theta_gap_deg(self) -> np.ndarray:
        """theta_stop(Eq. 11) - theta_stop(Eq. 14) at each H, degrees."""
        return self.theta_stop_eq11 - self.theta_stop_eq14


def hstop_gap(
    angles: Sequence[float] = PAPER_ANGLES_DEG,
    H: Sequence[float] = (2.0, 3.0, 5.0, 10.0, 20.0, 40.0),
    material: Material = GLASS_BEADS,
) -> HstopGap:
    """The gap between the theory's stopping curve (Eq. 11) and the empirical fit (Eq. 14)."""
    th = check.real_array("angles", angles)
    Hs = check.real_array("H", H)
    h11, h14 = _hstop_of("eq11", material), _hstop_of("eq14", material)
    return HstopGap(
        th, np.array([h11(t) for t in th]), np.array([h14(t) for t in th]), Hs,
        np.array([theta_stop(h11, h, material) for h in Hs]),
        np.array([theta_stop(h14, h, material) for h in Hs]),
    )
