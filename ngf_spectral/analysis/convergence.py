"""Spectral convergence of the steady solver: error of Fr against the polynomial degree N."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.model.rheology import GLASS_BEADS, Material
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import froude_number, initial_state, newton
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["ConvergenceStudy", "convergence_study"]


@dataclass(frozen=True, repr=False, eq=False)
class ConvergenceStudy(Result):
    """Relative error of Fr against the polynomial degree N, single Chebyshev piece.

    Attributes
    ----------
    theta_deg, H : float
    n : ndarray of int
    errors : dict label -> ndarray
        ``|Fr_N - Fr_ref| / Fr_ref`` per discretisation (``"sqrt, z_top = 0"``, ...).
    Fr_ref : dict label -> float
        The reference (adaptive solve at tol 1e-12).
    N : int
        Largest degree used.
    error_estimate : float
        Relative error estimate of the references ``Fr_ref``.
    """

    record_report = {"N": "Fr_ref", "error_estimate": "N"}

    theta_deg: float
    H: float
    n: np.ndarray
    errors: dict[str, np.ndarray]
    Fr_ref: dict[str, float]

    def _derive_report(self) -> dict[str, Any]:
        # converged: the references are resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"Fr error against N for {len(self.errors)} discretisations, N <= {self.N}"}


def convergence_study(theta_deg: float = 24.0, H: float = 10.0, n: Sequence[int] | np.ndarray | None = None, *,
                      material: Material = GLASS_BEADS) -> ConvergenceStudy:
    """Fixed-degree Newton solves against an adaptive reference, for z_top = 0 and 1/2.

    Also plain Chebyshev in ``z`` (the ``"linear"`` coordinate) for ``z_top = 0``,
    where the ``z^(3/2)`` term of g limits convergence to algebraic (docs/design.md, section 3).
    """
    ns = np.arange(6, 61, 3) if n is None else np.asarray(n, dtype=int)
    mu = math.tan(math.radians(theta_deg))
    errors: dict[str, np.ndarray] = {}
    refs: dict[str, float] = {}
    est = 0.0
    for zt, coord in ((0.0, "sqrt"), (0.5, "sqrt"), (0.0, "linear")):
        ref = solve_incline(material, theta_deg, H, z_top=zt, tol=1e-12)
        assert ref.state is not None
        est = max(est, ref.error_estimate)
        e = np.full(ns.size, np.nan)
        for i, k in enumerate(ns):
            mesh = Mesh(ref.state.problem, [0.0, 1.0], int(k), coord)
            u, rep = newton(mesh, initial_state(mesh, ref.state), tol=1e-14)
            if rep.converged:
                g = mesh.split(u)[0]
                fr = float(froude_number(mesh, g, mu))
                e[i] = abs(fr - ref.Fr) / ref.Fr
        coord_name = r"$\sqrt{z + z_{\rm top}}$" if coord == "sqrt" else "plain z"
        label = f"Chebyshev in {coord_name}, $z_{{\\rm top}}$ = {zt:g} d"
        errors[label], refs[label] = e, ref.Fr
    return ConvergenceStudy(float(theta_deg), float(H), ns, errors, refs, N=int(ns.max()), error_estimate=est)
