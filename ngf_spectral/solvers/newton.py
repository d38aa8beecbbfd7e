"""The package's one damped Newton method.

Every nonlinear system ngf_spectral solves goes through :func:`damped_newton`:
the steady states (:func:`ngf_spectral.solvers.bvp.newton`), the
pseudo-arclength corrector of the one continuation engine
(:mod:`ngf_spectral.solvers.continuation`), the fold's extended system
(:mod:`ngf_spectral.solvers.fold`), and the
free-surface inner problem of the tall-layer expansion
(:mod:`ngf_spectral.analysis.asymptotics.tall_layer`).  (Scalar equations
are another matter: the static layer's phase equation has a monotone Newton
with a proven bound of its own, :mod:`ngf_spectral.solvers.static_layer`,
and the others are bracketed by Brent's method.)  So there is one rule for
each of the three things a Newton method has to decide:

Damping
    The natural monotonicity test (P. Deuflhard, *Newton Methods for
    Nonlinear Problems*, Springer 2004, Sec. 3.3): a step ``lambda dx`` is
    accepted when the simplified correction at the new point, computed with
    the *same* factorisation, is at most ``(1 - lambda/4)`` times ``dx``;
    otherwise ``lambda`` is halved (down to ``2^-10``, which is then taken).
    Corrections below 1e-6 (relative) are always taken in full: there the
    test costs a solve and cannot fail for a quadratically converging method.
Stop
    Converged when a full step has a relative correction at most ``tol``
    (floored at 200 ulps, so that the test is always reachable), or when full
    steps no longer contract (ratio above 1/2 after three steps) below
    ``sqrt(tol)``: Newton converges quadratically there, so a correction that
    stops shrinking is round-off.  Not converged: the Jacobian is singular or
    not finite, the residual or the correction leaves the finite numbers, a
    correction exceeds ``give_up_above`` times the iterate it leads to, or
    ``max_iter`` steps are used up.
Error estimate
    From the observed contraction ``c`` of successive corrections: the
    error left after a last correction ``s`` is at most ``s c/(1 - c)``
    (the geometric tail); with no contraction observed yet, ``s`` itself.
    At the round-off exit the estimate is the last correction (the noise level).

"Relative" is measured in the max-norm scaled by ``scale(x)``: by default
``max |x|`` (one scale for the whole vector); a bordered system passes one
scale per component (e.g. ``|H|`` for the parameter of a pseudo-arclength
corrector).

Chord steps (optional, ``chord_switch``): once a full step is below
``chord_switch`` the method is in its quadratic phase, and simplified Newton
steps with the same factors contract like the step itself, at the cost of one
solve instead of a factorisation.  They continue while they contract by at
least ``chord_contraction`` (default 1/2); otherwise the Jacobian is refactored.
Steps with factors kept from a neighbouring problem (``chord_factors``) may come
first; they continue while they contract by at least 1/2.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import ParamSpec, TypeVar

import numpy as np
import scipy.linalg as sla

from ngf_spectral.results import FrozenResult

__all__ = ["NewtonReport", "Solve", "Factorize", "damped_newton", "dense_lu", "lu_factor", "lu_solve",
           "max_abs_scale", "contraction_estimate", "NEWTON_TOL_FLOOR"]

_EPS = float(np.finfo(float).eps)

#: Relative tolerances are floored here (200 ulps): a test below round-off would never pass.
NEWTON_TOL_FLOOR = 200 * _EPS
#: Relative corrections at or below this are taken in full without the monotonicity test.
_DAMPING_THRESHOLD = 1e-6
#: Smallest damping factor tried (2^-10: the first halving below 1e-3).
_LAMBDA_MIN = 1e-3
#: Chord steps stop when a correction is more than this times the one before: refactoring is then cheaper.
_CHORD_CONTRACTION = 0.5
#: Chord steps tried with factors from a neighbouring problem before the first factorisation.
_CHORD_START_STEPS = 12

#: Solve ``J x = b`` with factors of one Jacobian (``b`` a vector or a matrix of columns).
Solve = Callable[[np.ndarray], np.ndarray]
#: Factor the Jacobian at an iterate: a :data:`Solve`, or None when it is singular or not finite.
Factorize = Callable[[np.ndarray], Solve | None]


@dataclass(frozen=True, eq=False)
class NewtonReport(FrozenResult):
    """What one Newton solve did.

    Attributes
    ----------
    converged : bool
    iterations : int
    step_history : list of float
        Relative corrections (max-norm, relative to ``scale(x)``), one per iteration.
    damping_history : list of float
        Accepted damping factors.
    contraction : float
        Last observed ratio of successive corrections.
    error_estimate : float
        Contraction-based bound on the remaining relative error.
    """

    converged: bool
    iterations: int
    step_history: list[float] = field(default_factory=list)
    damping_history: list[float] = field(default_factory=list)
    contraction: float = 0.0
    error_estimate: float = math.inf


# -- dense LU through LAPACK directly ----------------------------------------
# scipy.linalg.lu_factor/lu_solve spend ~50 us per call in argument checks,
# more than getrs itself on these ~100-400 unknowns (issue 11's profile).
_GETRF, _GETRS = sla.lapack.get_lapack_funcs(("getrf", "getrs"), (np.zeros((2, 2)),))


def lu_factor(J: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """LU factors ``(lu, piv)`` of ``J`` (LAPACK getrf), or None if ``J`` is
    not finite or exactly singular (the Newton step is then undefined)."""
    if not np.isfinite(J).all():
        return None
    lu, piv, info = _GETRF(J, overwrite_a=True)
    return None if info != 0 else (lu, piv)


def lu_solve(lu: tuple[np.ndarray, np.ndarray], b: np.ndarray) -> np.ndarray:
    """Solve with factors from :func:`lu_factor` (LAPACK getrs)."""
    x, _ = _GETRS(lu[0], lu[1], b)
    return x


def dense_lu(jacobian: Callable[[np.ndarray], np.ndarray]) -> Factorize:
    """The :data:`Factorize` of a dense Jacobian: :func:`lu_factor` of ``jacobian(x)``."""

    def factorize(x: np.ndarray) -> Solve | None:
        lu = lu_factor(jacobian(x))
        return None if lu is None else partial(lu_solve, lu)

    return factorize


def max_abs_scale(x: np.ndarray) -> float:
    """The default scale of relative corrections: ``max |x|`` (at least one ulp)."""
    return max(float(np.abs(x).max()), _EPS)


def contraction_estimate(step: float, contraction: float) -> float:
    """Error left after a correction of relative size ``step`` when corrections
    contract by ``contraction``: ``step c/(1 - c)``, or ``step`` when no
    contraction below 1 was observed; at least one ulp."""
    c = contraction
    err = step * c / (1.0 - c) if 0 < c < 1 else step
    return max(err, _EPS)


def _chord_steps(
    residual: Callable[[np.ndarray], np.ndarray], solve: Solve, scale: Callable[[np.ndarray], float | np.ndarray],
    x: np.ndarray, tol: float, steps: list[float], max_steps: int, prev: float | None,
    on_chord_step: Callable[[], None] | None, max_contraction: float = _CHORD_CONTRACTION,
    first: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, bool, float, np.ndarray | None]:
    """Simplified Newton steps with fixed factors: ``(x, converged, contraction, F)``.

    ``prev`` is the size of the step that preceded them (a Newton step with the
    same factors), so that the first chord step already measures the
    contraction; each step taken is appended to ``steps``.  They stop (not
    converged) at a step more than ``max_contraction`` times the one before.
    ``first``: the residual at ``x`` and its correction with these factors, when
    known already (the damping test computed them); ``F``: the residual at the
    returned ``x`` when known (a refused step computed it), else None.
    """
    c = 0.0
    one_scale = scale is max_abs_scale  # the steady solver's: inlined (these steps are most of a solve's)
    for k in range(max_steps):
        if k == 0 and first is not None:
            F, d = first
        else:
            F = residual(x)
            d = -solve(F)
        if on_chord_step is not None:
            on_chord_step()
        if one_scale:
            # max |d| is NaN or inf exactly when d is not finite: one reduction for both tests
            size = float(np.abs(d).max())
            if not math.isfinite(size):
                return x, False, c, None
            rel = size / max(float(np.abs(x).max()), _EPS)
        else:
            if not np.isfinite(d).all():
                return x, False, c, None
            rel = _relative_size(d, scale(x))
        if prev is not None:
            c = rel / prev if prev > 0 else 0.0
            if c > max_contraction:
                return x, False, c, F  # too slow (or diverging): refactor instead
        x = x + d
        steps.append(rel)
        if rel <= tol:
            return x, True, c, None
        prev = rel
    return x, False, c, None


def _relative_size(d: np.ndarray, s: float | np.ndarray) -> float:
    """``max |d|/s`` for one scale, ``max |d_i|/s_i`` for one scale per component."""
    if np.ndim(s) == 0:
        return float(np.abs(d).max()) / float(s)
    return float((np.abs(d) / s).max())


_P = ParamSpec("_P")
_T = TypeVar("_T")


def _overflow_is_divergence(fn: Callable[_P, _T]) -> Callable[_P, _T]:
    """Floating-point overflow silenced inside ``fn``: an iterate that overflows is a diverged
    solve, which the iteration detects (non-finite residual or step) and reports as not
    converged -- not a RuntimeWarning on the user's stderr."""

    @functools.wraps(fn)
    def quiet(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        with np.errstate(over="ignore", invalid="ignore"):
            return fn(*args, **kwargs)

    return quiet


@_overflow_is_divergence
def damped_newton(
    residual: Callable[[np.ndarray], np.ndarray],
    factorize: Factorize,
    x0: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iter: int = 40,
    scale: Callable[[np.ndarray], float | np.ndarray] = max_abs_scale,
    chord_switch: float = 0.0,
    chord_contraction: float = _CHORD_CONTRACTION,
    chord_factors: Solve | None = None,
    on_chord_step: Callable[[], None] | None = None,
    give_up_above: float = math.inf,
) -> tuple[np.ndarray, NewtonReport]:
    """Damped Newton for ``residual(x) = 0`` from ``x0`` (rules: module notes).

    Parameters
    ----------
    residual : callable x -> ndarray
        Not finite where ``x`` is outside the domain (the damping then backs off).
    factorize : callable x -> Solve or None
        Factors of the Jacobian at ``x`` (e.g. :func:`dense_lu`), None if singular.
    x0 : ndarray
        Start.
    tol : float
        Relative correction at which to stop (floored at :data:`NEWTON_TOL_FLOOR`).
    max_iter : int
        Largest number of corrections (Newton and chord steps together).
    scale : callable x -> float or ndarray
        What "relative" is relative to: one scale, or one per component
        (``inf`` leaves a component out of the measure).
    chord_switch : float
        Continue with chord steps on the same factors once a full step is
        below this (0: plain Newton).
    chord_contraction : float
        Those chord steps continue while each is at most this times the one
        before; a slower one refactors instead.
    chord_factors : Solve, optional
        Factors from a neighbouring problem: chord steps with them come first.
    on_chord_step : callable, optional
        Called after every chord solve (bookkeeping of a factor cache).
    give_up_above : float
        A correction larger than this relative to the iterate it leads to ends
        the solve, not converged: the iterate is collapsing (towards the
        trivial state g = 0, say) and a predictor closer to the solution is
        cheaper than wandering.

    Returns
    -------
    x : ndarray
        The last iterate.
    report : NewtonReport
    """
    x = np.array(x0, dtype=float)
    tol_eff = max(tol, NEWTON_TOL_FLOOR)
    steps: list[float] = []
    damping: list[float] = []
    c = 0.0
    # the residual at x when a previous step computed it already (the damping test at the
    # accepted point, a refused chord step): evaluated once, not again (issue 23)
    F_known: np.ndarray | None = None
    if chord_factors is not None:
        x, done, c, F_known = _chord_steps(residual, chord_factors, scale, x, tol_eff, steps, _CHORD_START_STEPS,
                                           None, on_chord_step)
        damping.extend([1.0] * len(steps))
        if done:
            return x, NewtonReport(True, len(steps), steps, damping, c, contraction_estimate(steps[-1], c))
    it = len(steps)
    while it < max_iter:
        it += 1
        s = scale(x)
        solve = factorize(x)
        if solve is None:
            return x, NewtonReport(False, it, steps, damping, c, math.inf)
        F = residual(x) if F_known is None else F_known
        F_known = None
        # a residual that is not finite (the iterate overflowed: diverged, not a crash) gives a
        # correction that is not (LU solves propagate NaN and inf): the test of dx below ends it
        dx = -solve(F)
        one_scale = type(s) is float or np.ndim(s) == 0
        if one_scale:
            # (max |dx| is NaN or inf exactly when dx is not finite: one reduction for both)
            size_dx = float(np.abs(dx).max())
            if not math.isfinite(size_dx):  # singular to working precision
                return x, NewtonReport(False, it, steps, damping, c, math.inf)
            rel = size_dx / float(s)
        else:
            if not np.isfinite(dx).all():  # singular to working precision
                return x, NewtonReport(False, it, steps, damping, c, math.inf)
            size_dx = rel = float((np.abs(dx) / s).max())
        if give_up_above < math.inf and _relative_size(dx, scale(x + dx)) > give_up_above:
            return x, NewtonReport(False, it, steps, damping, c, math.inf)
        lam = 1.0
        trial: np.ndarray | None = None
        tested: tuple[np.ndarray, np.ndarray] | None = None  # (F, dbar) at the accepted point
        # natural monotonicity test with the same factorisation
        while rel > _DAMPING_THRESHOLD:
            trial = x + lam * dx
            F_trial = residual(trial)
            # a residual that is not finite gives a correction that is not (LU solves propagate
            # NaN and inf), so the correction's size alone decides: NaN/inf fail the test
            dbar = -solve(F_trial)
            size = float(np.abs(dbar).max()) if one_scale else float((np.abs(dbar) / s).max())
            ok = size <= (1.0 - 0.25 * lam) * size_dx
            tested = (F_trial, dbar) if math.isfinite(size) else None
            if ok or lam < _LAMBDA_MIN:
                break
            lam *= 0.5
        # the last trial point, whose residual is known (x + 1.0 dx is x + dx bit for bit)
        x = trial if trial is not None else x + dx
        if tested is not None:
            F_known = tested[0]
        if steps:
            c = rel / steps[-1] if steps[-1] > 0 else 0.0
        steps.append(rel)
        damping.append(lam)
        if lam == 1.0 and rel <= tol_eff:
            return x, NewtonReport(True, it, steps, damping, c, contraction_estimate(rel, c))
        if lam == 1.0 and len(steps) >= 3 and c > 0.5 and rel < math.sqrt(tol_eff):
            # no longer contracting: round-off floor of this discretisation
            return x, NewtonReport(True, it, steps, damping, c, rel)
        if lam == 1.0 and rel < chord_switch:
            # quadratic phase: these factors contract like ``rel`` itself, so
            # chord steps with them are as good as new Newton steps and much
            # cheaper than refactoring
            n0 = len(steps)
            x, done, c_chord, F_known = _chord_steps(residual, solve, scale, x, tol_eff, steps, max_iter - it, rel,
                                                     on_chord_step, chord_contraction, tested)
            damping.extend([1.0] * (len(steps) - n0))
            it = len(steps)
            if len(steps) > n0:
                c = c_chord
            if done:
                return x, NewtonReport(True, it, steps, damping, c, contraction_estimate(steps[-1], c))
    return x, NewtonReport(False, max_iter, steps, damping, c, steps[-1] if steps else math.inf)
