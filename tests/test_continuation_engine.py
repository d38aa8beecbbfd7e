"""The one continuation engine (solvers/continuation.py) through a fold, against an
independent reference.

A local term with a subcritical bifurcation, ``f(g) = a g + c g^2 - g^3`` (no pressure
dependence), on ``[0, H]`` with ``g'(0) = 0``, ``g(H) = 0``: the branch leaves ``g = 0`` at
``H_stop = pi/(2 sqrt a)`` towards *thinner* layers, folds at ``H_fold``, and returns to
thick layers.  The shooting map from the surface, ``g(0) = A``, ``g'(0) = 0``, gives the
thickness as a quadrature, ``H(A) = int_0^{pi/2} A cos t dt / sqrt(2 (V(A) - V(A sin t)))``
with ``V = a g^2/2 + c g^3/3 - g^4/4`` (integrated in a form without the end singularity); the fold is ``min_A H(A)``, found by adaptive quadrature
(1e-13) and Brent's minimisation (nothing of the package is used).  The engine must trace through the fold (one
turning point, the leading eigenvalue changing sign there) and ``locate_fold`` from its
turning point must land on ``H_fold`` (to 1e-10 relative; measured ~1e-14).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from ngf_spectral.model.local_term import LocalTerm
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.solvers.bvp import solve_from
from ngf_spectral.solvers.continuation import (
    Branch,
    ContinuationOptions,
    LinearParameter,
    LogParameter,
    trace_branch,
)
from ngf_spectral.solvers.fold import locate_fold
from ngf_spectral.spectral.collocation import Mesh

A_LIN, C_QUAD = 1.0, 1.5


@dataclasses.dataclass(frozen=True)
class _Subcritical(LocalTerm):
    a: float
    c: float

    def value(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a * g + self.c * g * g - g * g * g

    def dg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.a + 2.0 * self.c * g - 3.0 * g * g

    def dgg(self, g: np.ndarray, s: np.ndarray) -> np.ndarray:
        return 2.0 * self.c - 6.0 * np.asarray(g, dtype=float)


def _family(H: float) -> FluidityProblem:
    return FluidityProblem(a=A_LIN, b=1.0, H=H, z_top=0.5, local=_Subcritical(A_LIN, C_QUAD))


def _reference_fold() -> float:
    a, c = A_LIN, C_QUAD

    def Q(A: float, g: float) -> float:  # (V(A) - V(g)) / (A - g), a polynomial
        return a / 2 * (A + g) + c / 3 * (A * A + A * g + g * g) - (A + g) * (A * A + g * g) / 4

    def H(A: float) -> float:
        # g = A sin t: dg / sqrt(2 (V(A) - V(g))) = sqrt(A (1 + sin t)) dt / sqrt(2 Q(A, g)), smooth
        return quad(lambda t: math.sqrt(A * (1 + math.sin(t)) / (2 * Q(A, A * math.sin(t)))), 0.0, 0.5 * math.pi,
                    epsabs=0.0, epsrel=1e-13, limit=200)[0]

    # H is quadratic in A at its minimum: A to 1e-8 gives H_fold to ~1e-16
    res = minimize_scalar(H, bracket=(0.2, 0.8, 1.6), method="brent", tol=1e-10)
    return float(res.fun)


def test_engine_traces_through_a_fold() -> None:
    hstop = 0.5 * math.pi / math.sqrt(A_LIN)
    H0 = 0.98 * hstop
    # the weakly nonlinear start on the small branch: a - (pi/2H)^2 + c (8/(3 pi)) A = 0
    amp = ((0.5 * math.pi / H0) ** 2 - A_LIN) / (C_QUAD * 8.0 / (3.0 * math.pi))
    mesh = Mesh(_family(H0), [0.0, 1.0], 32, "linear")
    g = amp * np.cos(0.5 * math.pi * mesh.z / H0)
    w = -amp * 0.5 * math.pi / H0 * np.sin(0.5 * math.pi * mesh.z / H0)
    st = solve_from(mesh, mesh.join(g, w), tol=1e-12)
    tr = trace_branch(_family, st.mesh, st.u, H0, -1.0,
                      stop=lambda H, g: "thick" if H > 1.1 * hstop else None, ds=0.05, ds_max=0.2, g_scale=1.0)
    assert tr.converged and tr.stop_reason == "thick"
    assert len(tr.turning_points) == 1
    i = tr.turning_points[0]
    # the small branch is unstable, the large one stable: the eigenvalue changes sign at the fold
    assert tr.sigma[0] > 0 and tr.sigma[-1] < 0
    ref = _reference_fold()
    assert ref < H0 and tr.H[i] == pytest.approx(ref, rel=1e-2)
    fold = locate_fold(_family, tr.points[i].mesh, tr.points[i].u, float(tr.H[i]))
    assert abs(fold.H - ref) <= 1e-10 * ref
    assert fold.error_estimate <= 1e-10


def test_options_and_maps() -> None:
    opts = ContinuationOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.ds = 1.0  # type: ignore[misc]
    # step control: grow when easy, keep, shrink when hard, capped at ds_max
    assert opts.next_step(0.1, opts.easy) == pytest.approx(0.16)
    assert opts.next_step(0.1, opts.hard) == 0.1
    assert opts.next_step(0.1, opts.hard + 1) == pytest.approx(0.06)
    assert opts.next_step(0.3, 1) == opts.ds_max
    log, lin = LogParameter(2.0), LinearParameter()
    assert log.parameter(log.coordinate(5.0)) == pytest.approx(5.0, rel=1e-15)
    assert lin.parameter(3.0) == 3.0 and not lin.valid(-1.0)
    br = Branch(_family, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        br.rejected = 3  # type: ignore[misc]
    assert br.points == () and br.N == 0 and br.report().converged


def test_options_are_checked() -> None:
    with pytest.raises(ValueError, match="off_branch"):
        ContinuationOptions(off_branch="bounce")
    with pytest.raises(ValueError, match="ds_min"):
        ContinuationOptions(ds_min=1.0, ds_max=0.5)
    assert ContinuationOptions(ds=0.02, ds_max=0.01).ds == 0.02  # a first step above ds_max is allowed
