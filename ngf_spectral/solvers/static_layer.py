"""The static layer ``g = 0`` in closed form: its spectrum and H_stop for any Robin BCs.

About ``g = 0`` the dynamics linearise to (paper Eq. 10, docs/design.md, section 1) ::

    sigma g / kappa = g'' + a g   on [0, H],
    g - ell_s g' = 0 at z = 0,    g + ell_b g' = 0 at z = H,

(``g + ell dg/dn = 0`` with the outward normal, :class:`~ngf_spectral.model.problem.RobinBC``).
The coefficients are constant (``mu = tan theta`` throughout the layer), so
the modes are trigonometric and no discretisation is needed.

Derivation
----------
With ``lambda = k^2`` an eigenvalue of ``-d^2/dz^2`` (``sigma = kappa (a -
lambda)``), the solution of the surface condition is ``g = cos(k z - phi_s)``:
``g(0) = cos phi_s``, ``g'(0) = k sin phi_s``, so ``cot phi_s = ell_s k``.
The base condition ``cos(kH - phi_s) - ell_b k sin(kH - phi_s) = 0`` asks for
``cot(kH - phi_s) = ell_b k``.  With the *boundary phase* ::

    phi(ell, k) = arctan(1 / (ell k))  in [0, pi/2]   (0: Neumann, pi/2: Dirichlet)

the eigenvalues are the roots of the scalar transcendental equation ::

    F_n(k) = k H - phi(ell_s, k) - phi(ell_b, k) - (n - 1) pi = 0,     n = 1, 2, ...   (*)

equivalent to the determinant ``(1 - ell_s ell_b k^2) sin kH + k (ell_s +
ell_b) cos kH = 0`` (checked with SymPy in tests/test_hstop_policy.py).  The
``n = 1`` mode has phase ``k z - phi_s`` in ``[-phi_s, phi_b]`` inside
``[-pi/2, pi/2]``: it is the positive (leading) mode, and ``lambda_1`` is the
root of ``F_1``.

H_stop is where the leading growth rate crosses zero, ``lambda_1(H) = a``:
``k = sqrt(a)`` is then *known* and (*) is solved for H in closed form ::

    H_stop = (phi(ell_s, sqrt a) + phi(ell_b, sqrt a)) / sqrt(a).

Paper BCs (Neumann surface, Dirichlet base): ``pi/(2 sqrt a)`` (Eq. 11); Neumann
surface and Robin base: ``arctan(1/(ell sqrt a))/sqrt a``.  ``lambda_1(H)``
decreases strictly from inf (H -> 0) to 0 (H -> inf) unless both ends are
Neumann, so this is the only crossing; ``a <= 0`` gives ``inf`` (no crossing:
stable at every H) and Neumann at both ends ``0`` (the uniform mode grows at
``kappa a`` for every H).

Numerical form
--------------
``phi`` is evaluated as ``arctan2(1, ell k)``: no ``1/(ell k)`` overflow, exact
limits at ``ell = 0`` and ``ell = inf``, and for huge ``ell k`` the value
``~ 1/(ell k)`` to full relative precision, so ``H_stop ~ 1/(ell a)`` is
accurate for ``ell = 1e12`` as for ``ell = 1`` (the Chebyshev route loses it:
there ``lambda_1 H^2`` falls below round-off).  Every step is a rounded
operation whose relative condition number is at most 1 (the two phases are
both >= 0, so their sum does not cancel): the relative rounding error of
``H_stop`` is below ``HSTOP_RTOL = 4 eps`` (7 rounded operations of <= u =
eps/2 each, atan2 counted as 2u).  The eigenvalue equation (*) is solved by
Newton's method from the left of the root: ``F_n`` is increasing
(``F_n' >= 1``) and concave in ``t = kH``, so Newton iterates from a point with
``F_n <= 0`` increase monotonically to the root; a start within a factor 2 of
the root (from a dyadic scan) gives quadratic convergence at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.problem import FluidityProblem, RobinBC
from ngf_spectral.results import Result

__all__ = ["HSTOP_RTOL", "StaticHstop", "boundary_phase", "static_hstop", "static_hstop_values",
           "hstop_log_slope", "static_eigenvalues", "lowest_static_eigenvalue"]

_EPS = float(np.finfo(float).eps)

#: Bound on the relative rounding error of :func:`static_hstop` (see the module docstring).
HSTOP_RTOL = 4.0 * _EPS

#: Range of ``a`` accepted by :func:`static_hstop`: every positive normal double.  The closed
#: form needs no more: ``k = sqrt(a)`` lies in [1.5e-154, 1.3e154], so ``H_stop = omega/k <= pi/k``
#: is finite, and ``ell k`` may overflow to inf harmlessly (its phase is then 0).  A legal material
#: (A in [1e-100, 1e100]) gives a = k I_loc/A^2 anywhere in ~(1e-216, 1e216), so a narrower range
#: would refuse legal layers with a message about an internal quantity.
A_RANGE = (float(np.finfo(float).tiny), float(np.finfo(float).max))

# below 2^-1000 the absolute rounding of a subnormal phase (2^-1074) could exceed 2^-74 relative
_NORMAL = 2.0**-1000
_ROOT_MESSAGE = "closed-form root of the static layer's equation: sqrt(a) H_stop = phi_s + phi_b"


def boundary_phase(ell: float | np.ndarray, k: float | np.ndarray) -> np.ndarray:
    """``phi = arctan(1/(ell k))`` in ``[0, pi/2]``: the phase a Robin end imposes on ``cos(kz - phi)``.

    ``ell = inf`` (Neumann) gives 0 for every k >= 0, ``ell = 0`` (Dirichlet)
    ``pi/2``.  Evaluated as ``arctan2(1, ell k)`` (no overflow, full relative
    precision for large ``ell k``).
    """
    ell_a = np.asarray(ell, dtype=float)
    k_a = np.asarray(k, dtype=float)
    with np.errstate(invalid="ignore"):
        y = np.where(np.isinf(ell_a), np.inf, ell_a * k_a)  # inf * 0 is nan: Neumann is 0 at k = 0 too
    return np.arctan2(1.0, y)


def _phase_slope(ell: float | np.ndarray, k: float | np.ndarray) -> np.ndarray:
    """``s = -k dphi/dk = y/(1 + y^2)`` with ``y = ell k``, written ``1/(y + 1/y)`` (0 at y = 0 and inf)."""
    ell_a = np.asarray(ell, dtype=float)
    k_a = np.asarray(k, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        y = np.where(np.isinf(ell_a), np.inf, ell_a * k_a)
        return 1.0 / (y + 1.0 / y)


def static_hstop_values(a: float | np.ndarray, surface: RobinBC, base: RobinBC) -> tuple[np.ndarray, np.ndarray]:
    """``H_stop(a)`` and ``d ln H_stop / d ln a`` for an array of ``a > 0`` (no checks, no limits).

    ``H_stop = t/k``, ``t = phi_s + phi_b``, ``k = sqrt(a)``; since ``k dphi/dk
    = -y/(1 + y^2)``, ``d ln H/d ln a = -(1 + (s_s + s_b)/t)/2`` (``-1/2`` for
    Dirichlet/Neumann ends, ``-1`` for ``ell k -> inf`` at a Neumann surface).
    Both ends Neumann (t = 0) is the caller's case to exclude.
    """
    k = np.sqrt(np.asarray(a, dtype=float))
    t = boundary_phase(surface.ell, k) + boundary_phase(base.ell, k)
    slope = -0.5 * (1.0 + (_phase_slope(surface.ell, k) + _phase_slope(base.ell, k)) / t)
    return t / k, slope


def _phase(ell: float, k: float) -> float:
    """Scalar :func:`boundary_phase` for ``k > 0`` (math module: ~50x cheaper than numpy on scalars)."""
    return 0.0 if ell == math.inf else math.atan2(1.0, ell * k)


def _slope(ell: float, k: float) -> float:
    """Scalar :func:`_phase_slope` for ``k > 0``."""
    if ell == math.inf or ell == 0.0:
        return 0.0
    y = ell * k
    return 0.0 if y == math.inf else 1.0 / (y + 1.0 / y)


def hstop_log_slope(a: float, surface: RobinBC, base: RobinBC) -> float:
    """``d ln H_stop / d ln a`` at one ``a > 0`` (scalar :func:`static_hstop_values`)."""
    k = math.sqrt(a)
    t = _phase(surface.ell, k) + _phase(base.ell, k)
    return -0.5 * (1.0 + (_slope(surface.ell, k) + _slope(base.ell, k)) / t)


@dataclass(frozen=True, repr=False, eq=False)
class StaticHstop(Result):
    """H_stop of a static layer with Robin ends, from the closed-form root of Eq. (*).

    Attributes
    ----------
    hstop : float
        Stopping height (units of the problem's lengths); ``inf`` for ``a <= 0``,
        ``0`` for Neumann at both ends.
    error_estimate : float
        Relative bound on the rounding error of ``hstop`` (``HSTOP_RTOL``;
        0 for the limits ``inf`` and ``0``, which are exact).
    omega : float
        ``sqrt(a) H_stop = phi_s + phi_b`` in ``[0, pi]`` (nan for ``a <= 0``).
    N : int
        0: no discretisation.
    converged : bool
        Always True (a closed form); kept for the common result report.
    message : str
    """

    record_report = {"error_estimate": "hstop", "N": "omega", "converged": "N", "message": "converged"}

    report_defaults = {"N": 0, "converged": True, "message": ""}

    hstop: float
    omega: float


def static_hstop(problem: FluidityProblem) -> StaticHstop:
    """H_stop of ``problem``'s static layer for any Robin BCs (paper Eqs. 10-11), with its error bound.

    ``problem.H``, ``b`` and ``z_top`` are ignored; ``a`` and the BCs matter.

    Raises
    ------
    ValueError
        ``problem`` is not a FluidityProblem, ``0 < a`` is subnormal, or H_stop underflows (both ends Robin with ``ell
        sqrt(a)`` beyond ~1e300: the layer is Neumann--Neumann to double precision).
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    a = problem.a
    if a <= 0:
        return StaticHstop(math.inf, error_estimate=0.0, omega=math.nan,
                           message=f"a = {a!r} <= 0: the static layer is stable at every H (H_stop = inf)")
    if math.isinf(problem.surface.ell) and math.isinf(problem.base.ell):
        return StaticHstop(0.0, error_estimate=0.0, omega=0.0, message="Neumann at both ends: the uniform mode grows at kappa a "
                           "for every H (H_stop = 0)")
    if not A_RANGE[0] <= a <= A_RANGE[1]:
        check.in_range("problem.a", a, *A_RANGE)  # raises, with the standard message
    # scalar math throughout: same operations, same rounding as static_hstop_values
    k = math.sqrt(a)
    omega = _phase(problem.surface.ell, k) + _phase(problem.base.ell, k)
    h = omega / k
    if not (omega >= _NORMAL and h >= _NORMAL):
        # huge Robin lengths at both ends: phi ~ 1/(ell k) reaches the subnormals (or 0), where
        # the 4 eps bound fails; H_stop ~ (1/ell_s + 1/ell_b)/a is then below any layer
        raise ValueError(f"H_stop ~ {(omega / k) if omega else 0.0:.3g} underflows for a = {a!r}, ell_s = "
                         f"{problem.surface.ell!r}, ell_b = {problem.base.ell!r} (valid range: ell sqrt(a) "
                         f"<= 1e300 at one end at least)")
    return StaticHstop(h, error_estimate=HSTOP_RTOL, omega=omega, message=_ROOT_MESSAGE)


def _equation(t: np.ndarray, r_s: np.ndarray, r_b: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """``F(t) = t - phi_s - phi_b - shift`` and ``F'(t)`` with ``t = kH``, ``r = ell/H``."""
    F = t - boundary_phase(r_s, t) - boundary_phase(r_b, t) - shift
    with np.errstate(over="ignore", invalid="ignore"):
        dphi = [np.where(np.isinf(r), 0.0, r / (1.0 + (r * t) ** 2)) for r in (r_s, r_b)]
    return F, 1.0 + dphi[0] + dphi[1]


def static_eigenvalues(H: float | np.ndarray, surface: RobinBC, base: RobinBC, mode: int = 1
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``lambda_n(H)``: the n-th eigenvalue of ``-d^2/dz^2`` on ``[0, H]`` with the Robin ends.

    The static growth rates are ``sigma_n = kappa (a - lambda_n)`` (Eq. 10);
    ``lambda_1`` is the leading one.  Solves Eq. (*) of the module docstring
    for ``t = k H`` in ``((n - 1) pi, n pi]`` by monotone Newton (see there).

    Parameters
    ----------
    H : float or array
        Layer thicknesses (> 0, finite).
    surface, base : RobinBC
    mode : int
        ``n >= 1``.

    Returns
    -------
    lam, error_estimate : ndarray
        Eigenvalues (``H``'s shape) and absolute error estimates: the last
        Newton step plus the rounding of ``F``, divided by ``F' >= 1``, as a
        bound on the error in ``t``, times ``d lambda/dt``.
    """
    Hs = check.real_array("H", H)
    if Hs.size and not (np.all(np.isfinite(Hs)) and np.all(Hs > 0)):
        bad = float(Hs[~(np.isfinite(Hs) & (Hs > 0))].ravel()[0])
        raise ValueError(f"H = {bad!r} is outside the valid range (0, inf)")
    if not isinstance(surface, RobinBC) or not isinstance(base, RobinBC):
        raise ValueError(f"surface and base must be RobinBC, got {surface!r}, {base!r}")
    n = check.integer("mode", mode, 1, 10**6)
    Hf = np.atleast_1d(Hs).astype(float).ravel()
    with np.errstate(divide="ignore"):
        r_s = np.full_like(Hf, surface.ell) / Hf
        r_b = np.full_like(Hf, base.ell) / Hf
    shift = (n - 1) * math.pi
    if n == 1 and math.isinf(surface.ell) and math.isinf(base.ell):
        t = np.zeros_like(Hf)  # the uniform mode, lambda_1 = 0 exactly
        err_t = np.zeros_like(Hf)
    else:
        # the root lies in (shift, shift + ub]: phi <= 1/(r t) bounds it above, F(shift + ub) >= 0.
        # Halve ub until F <= 0: a start within a factor 2 of the root in t - shift (a few halvings,
        # since phi >= (pi/4) min(1, 1/(r t)) also bounds it below)
        with np.errstate(divide="ignore"):
            inv = 1.0 / r_s + 1.0 / r_b
        ub = np.minimum(math.pi, np.sqrt(inv) if n == 1 else inv / shift)
        delta = ub.copy()
        todo = np.ones(Hf.shape, dtype=bool)
        for _ in range(1100):
            F, _ = _equation(shift + delta[todo], r_s[todo], r_b[todo], shift)
            idx = np.nonzero(todo)[0]
            todo[idx[F <= 0]] = False
            if not np.any(todo):
                break
            delta[todo] *= 0.5
        t = shift + np.where(todo, 0.0, delta)
        step = np.full_like(Hf, np.inf)
        for _ in range(60):
            F, dF = _equation(t, r_s, r_b, shift)
            new_step = -F / dF
            # monotone from the left: a non-positive step is round-off at the root
            done = new_step <= 0
            t = np.where(done, t, t + new_step)
            step = np.where(done, np.minimum(step, np.abs(new_step)), np.abs(new_step))
            if np.all(done | (np.abs(new_step) <= 0.5 * _EPS * t)):
                break
        F, dF = _equation(t, r_s, r_b, shift)
        rounding = 2.0 * _EPS * (t + boundary_phase(r_s, t) + boundary_phase(r_b, t) + shift)
        err_t = (np.abs(F) + rounding) / dF + np.where(np.isfinite(step), step, 0.0)
    with np.errstate(over="ignore", divide="ignore"):  # H -> 0: lambda -> inf, the limit theta -> theta_2
        lam = (t / Hf) ** 2
        err = 2.0 * (t / Hf) * (err_t / Hf) + 2.0 * _EPS * lam
    return lam.reshape(Hs.shape), err.reshape(Hs.shape)


def lowest_static_eigenvalue(H: float | np.ndarray, surface: RobinBC, base: RobinBC) -> tuple[np.ndarray, float]:
    """``lambda_1(H)`` and its largest relative error: closed forms where the ends allow, else
    :func:`static_eigenvalues` (once per distinct H).

    Dirichlet/Neumann ends: ``(pi/2H)^2`` with one Neumann end (the paper's BCs), ``(pi/H)^2``
    with two Dirichlet ends, 0 with two Neumann ends -- exact but for the final rounding.
    ``H -> 0`` gives inf and huge H gives 0 (the limits theta_stop -> theta_2, theta_1).
    """
    Hs = np.asarray(H, dtype=float)
    if {surface.ell, base.ell} <= {0.0, math.inf}:
        if math.isinf(surface.ell) and math.isinf(base.ell):
            return np.zeros_like(Hs), 0.0
        c = (0.5 * math.pi) ** 2 if math.inf in (surface.ell, base.ell) else math.pi**2
        with np.errstate(over="ignore", divide="ignore", under="ignore"):
            return np.asarray(c / Hs**2), 0.0
    flat = np.atleast_1d(Hs).ravel()
    uniq, inverse = np.unique(flat, return_inverse=True)
    lam, err = static_eigenvalues(uniq, surface, base)
    rel = float(np.max(err / lam)) if lam.size else 0.0
    return lam[inverse].reshape(Hs.shape), rel
