"""The continuation of Eq. 18 against the onset and tall-layer expansions (one result object)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.asymptotics.onset import OnsetExpansion, onset_expansion
from ngf_spectral.analysis.asymptotics.profile_shape import (
    CurvatureChange,
    ProfileDeviation,
    cosine_profile_deviation,
    curvature_sign_change_R,
    shape_measures,
)
from ngf_spectral.analysis.asymptotics.tall_layer import TallLayerExpansion, tall_layer_expansion
from ngf_spectral.analysis.asymptotics.universal import branch_reaching
from ngf_spectral.blas import blas_capped
from ngf_spectral.model.rheology import BETA_GLASS_BEADS
from ngf_spectral.results import Result
from ngf_spectral.solvers.continuation import Branch

__all__ = ["AsymptoticsComparison", "compare_with_numerics"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, repr=False, eq=False)
class AsymptoticsComparison(Result):
    """Continuation of Eq. 18 against the onset and tall-layer expansions.

    Attributes
    ----------
    beta : float
    R_onset, Fr_onset : ndarray
        Numerical ``Fr`` near onset (``R - 1`` small).
    R_tall, Fr_tall : ndarray
        Numerical ``Fr`` for tall layers.
    remainders : ndarray
        Shape ``(9, len(R_tall))``: ``Fr - (partial sum of j + 1 terms)`` of the
        tall-layer expansion.
    onset : OnsetExpansion
    tall : TallLayerExpansion
    deviation : ProfileDeviation
    curvature : CurvatureChange
    R_shape, shape : ndarray
        Samples of :func:`shape_measures` (columns chord, quadratic) against R.
    error_estimate : ndarray
        Relative error estimates of ``Fr_tall`` (the headline quantity).
    N : int
        Largest degree of the branch states behind ``Fr_tall``.
    """

    record_report = {"error_estimate": "shape", "N": "error_estimate"}

    report_defaults = {"N": 0}

    beta: float
    R_onset: np.ndarray
    Fr_onset: np.ndarray
    R_tall: np.ndarray
    Fr_tall: np.ndarray
    remainders: np.ndarray
    onset: OnsetExpansion
    tall: TallLayerExpansion
    deviation: ProfileDeviation
    curvature: CurvatureChange
    R_shape: np.ndarray
    shape: np.ndarray
    version: str = __version__

    def _derive_report(self) -> dict[str, Any]:
        # converged: every state is resolved (ConvergenceError otherwise)
        return {"converged": True,
                "message": f"Eq. 18 continued to R = {float(self.R_tall[-1]):g} against both expansions"}


@blas_capped
def compare_with_numerics(beta: float = BETA_GLASS_BEADS, *, R_max: float = 1e4,
                          branch: Branch | None = None) -> AsymptoticsComparison:
    """Evaluate the Eq. 18 branch at onset and tall-layer points and the expansions there."""
    beta = check.froude_slope("beta", beta)
    R_max = check.in_range("R_max", R_max, 20.0, 1e5)
    br = branch_reaching(R_max, beta, branch)
    R_on = 1.0 + np.geomspace(1e-4, 0.3, 12)
    R_tall = np.geomspace(5.0, R_max, 25)
    fr_on = np.array([br.solve_at(float(r), 1e-12).froude_number(r) for r in R_on])
    fr_t, err = np.empty_like(R_tall), np.empty_like(R_tall)
    n_max = 0
    for i, r in enumerate(R_tall):
        s = br.solve_at(float(r), 1e-12)
        fr_t[i] = s.froude_number(r)
        err[i] = max(s.error_estimate, 1e-15)  # relative, of g and so of Fr
        n_max = max(n_max, s.N)
    tall = tall_layer_expansion(beta)
    rem = np.array([fr_t - tall.fr(R_tall, j + 1) for j in range(len(tall.exponents))])
    R_dev = np.array([1.01, 1.1, 1.5, 2, 3, 5, 10, 20, 50, 100, 300, 1000, 3000, 1e4])
    dev = cosine_profile_deviation(R_dev[R_dev <= R_max], beta=beta, branch=br)
    R_shape = np.geomspace(1.02, 20.0, 30)
    shape = np.array([shape_measures(br.solve_at(float(r))) for r in R_shape])
    return AsymptoticsComparison(beta=beta, R_onset=R_on, Fr_onset=fr_on, R_tall=R_tall, Fr_tall=fr_t,
                                 remainders=rem, onset=onset_expansion(beta), tall=tall, deviation=dev,
                                 curvature=curvature_sign_change_R(beta=beta, branch=br), R_shape=R_shape,
                                 shape=shape, error_estimate=err, N=n_max)
