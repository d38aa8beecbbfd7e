"""The time-dependent fluidity equation by the method of lines (paper Eqs. 6, 7, 17).

Every dynamical form of the paper is (docs/design.md, section 1; Eq. 7 with the
stresses Eq. 9) ::

    t0 dg/dt = A^2 d^2 g_zz + k g (I_loc - I_g)
    <=>  g_t = kappa (g_zz + a g - b g^2 / sqrt(z + z_top)),

a :class:`~ngf_spectral.model.problem.FluidityProblem` with ``kappa = A^2`` (time
in t0) for a layer on an incline, any rheology, any Robin BCs and any
``z_top >= 0``.

Method
------
Space is discretised on the same piecewise Chebyshev mesh as the steady and
eigen solvers (:class:`ngf_spectral.spectral.collocation.Mesh`): unknowns ``g`` and the
flux ``w = dg/dz`` at the Lobatto nodes, in the coordinate
``sqrt(z + z_top)`` that keeps the ``z^(-1/2)`` coefficient of the exact
problem (``z_top = 0``) regular.  The collocated system is the index-1 DAE ::

    g_y - z_y w = 0,                                   (flux, algebraic)
    w_y + z_y (a g - b g^2/sqrt(z + z_top)) = z_y g_t / kappa,
    BCs and interface continuity of g and w            (algebraic),

at the first-kind collocation points (rectangular collocation).  All its
algebraic rows are linear and do not change in time, so they are eliminated
once: the state is ``gt``, the values of ``g`` at the ``R`` collocation
points, and a fixed matrix ``Q`` (from the square system [flux rows;
constraints; resampling ``P g = gt``], solved with iterative refinement)
returns the nodal ``g`` and ``w`` that satisfy every algebraic row.  This
leaves the ODE ::

    d gt/dt = L gt - c2 * gt^2,       L = kappa (diag(1/z_y) PD Q_w + a I),
                                      c2 = kappa b / sqrt(z + z_top) at the points,

(for the quadratic local term; in general ``L gt + kappa (f(gt, s) - a gt)``,
from the problem's :class:`~ngf_spectral.model.local_term.LocalTerm`), with
the exact Jacobian ``L - 2 diag(c2 gt)``, integrated by scipy's Radau
(or BDF).  Why this form and not the second-order equation in z: the
linearisation of this ODE about ``g = 0`` (or about a steady state) *is* the
eigen solver's pencil (:mod:`ngf_spectral.solvers.eigen`), and its fixed points are
the BVP solver's discrete solutions (:mod:`ngf_spectral.solvers.bvp`), so transients,
growth rates and steady states are comparable discretisation for
discretisation, and ``z_top = 0`` works.  (For ``z_top = 0`` the ODE is very
stiff, ``|lambda_max| ~ N^4 / x_min^2`` with ``x_min`` the first point in
``sqrt z``, and its right-hand side carries ~1e-5 relative round-off near
the surface; implicit integration is unaffected -- see tests/test_dynamics.py.)

Units: depths in d, g in sqrt(G/d), time in t0 (with ``kappa = A^2``),
velocities in sqrt(G d) (``v(z) = mu int_z^H g dz'``, Eq. 19).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ngf_spectral import validation as check
from ngf_spectral.blas import blas_capped
from ngf_spectral.model.bagnold import bagnold_fluidity, bagnold_velocity
from ngf_spectral.model.local_term import WeightedPoints
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import FrozenResult, Result
from ngf_spectral.solvers.bvp import SteadyState, froude_number
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.spectral import chebyshev as cheb
from ngf_spectral.spectral.collocation import Mesh, build_mesh

__all__ = [
    "SemiDiscretisation",
    "semi_discretise",
    "IntegratorStats",
    "Evolution",
    "RateFit",
    "bagnold_fluidity",
    "bagnold_velocity",
    "evolve",
    "default_rtol",
    "default_steady_tol",
    "log_slope",
]

log = logging.getLogger(__name__)

_EPS = float(np.finfo(float).eps)

Initial = Callable[[np.ndarray], np.ndarray] | SteadyState | np.ndarray | str


# -- the semi-discrete system -------------------------------------------------
@dataclass(frozen=True)
class SemiDiscretisation:
    """The ODE ``d gt/dt = L gt + kappa (f(gt, s) - a gt)`` for the collocation values ``gt``
    (``- c2 gt^2`` with ``c2 = kappa b/s`` for the quadratic local term).

    Attributes
    ----------
    mesh : Mesh
    Qg, Qw : ndarray, shape (S, R)
        Collocation values -> nodal ``g`` and ``w = dg/dz`` (BCs and continuity
        satisfied exactly).
    L : ndarray, shape (R, R)
        Linear part (``kappa`` included; eigenvalues in the problem's time units).
    points : WeightedPoints
        The collocation points, where the problem's local term is evaluated.
    elimination_error : float
        Residual of the algebraic rows for ``Q`` after refinement (relative).
    """

    mesh: Mesh
    Qg: np.ndarray
    Qw: np.ndarray
    L: np.ndarray
    points: WeightedPoints
    elimination_error: float

    @property
    def problem(self) -> FluidityProblem:
        return self.mesh.problem

    @property
    def size(self) -> int:
        """Number of ODE unknowns ``R`` (collocation points)."""
        return int(self.L.shape[0])

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``d gt/dt``: ``L gt`` (which holds ``kappa a gt``) plus the local term's rest."""
        p = self.problem
        return self.L @ y + p.local_term.rate_beyond_linear(y, self.points, p.kappa, p.a)

    def jac(self, t: float, y: np.ndarray) -> np.ndarray:
        """Exact Jacobian of :meth:`rhs`."""
        J = self.L.copy()
        p = self.problem
        J[np.diag_indices_from(J)] += p.local_term.rate_beyond_linear_dg(y, self.points, p.kappa, p.a)
        return J

    def nodal(self, y: np.ndarray) -> np.ndarray:
        """Nodal ``g`` (length S, or shape (S, nt) for a column per time)."""
        return self.Qg @ y

    def collocation_values(self, initial: Initial) -> np.ndarray:
        """``gt`` of an initial condition: a callable ``g(z)``, a SteadyState
        (interpolated), nodal values on :attr:`mesh` (length S), collocation
        values (length R), or ``"bagnold"`` (:func:`bagnold_fluidity`)."""
        mesh = self.mesh
        if isinstance(initial, str):
            if initial != "bagnold":
                raise ValueError(f"initial = {initial!r}: the only named initial condition is 'bagnold'")
            initial = bagnold_fluidity(self.problem)
        if isinstance(initial, SteadyState):
            return np.asarray(initial(mesh.z_t), dtype=float)
        if callable(initial):
            y = np.asarray(initial(mesh.z_t), dtype=float)
        else:
            v = np.asarray(initial, dtype=float)
            if v.shape == (mesh.S,):
                y = mesh.P @ v
            elif v.shape == (self.size,):
                y = v.copy()
            else:
                raise ValueError(f"initial values must have length S = {mesh.S} (nodes) or R = {self.size} "
                                 f"(collocation points), got shape {v.shape}")
        if y.shape != (self.size,) or not np.all(np.isfinite(y)):
            raise ValueError("initial condition must give finite values at the collocation points")
        return y

    def linear_growth_rates(self, base: np.ndarray | None = None) -> np.ndarray:
        """Eigenvalues of the Jacobian (about ``g = 0`` or collocation values
        ``base``), real parts in decreasing order: the eigen solver's spectrum
        on this mesh."""
        J = self.L if base is None else self.jac(0.0, base)
        ev = np.linalg.eigvals(J)
        return ev[np.argsort(-ev.real)]


@blas_capped
def semi_discretise(problem: FluidityProblem, mesh: Mesh | None = None, *, n: int = 32) -> SemiDiscretisation:
    """Build the method-of-lines ODE of ``problem`` on ``mesh`` (default ``build_mesh(problem, n)``).

    The mesh must use the ``"sqrt"`` coordinate when ``z_top = 0`` and ``b > 0``
    (the only one in which the ``g^2`` coefficient is regular).
    """
    if mesh is None:
        mesh = build_mesh(problem, n=check.integer("n", n, 4, 2048))
    elif mesh.problem != problem:
        mesh = mesh.with_problem(problem)
    if mesh.coordinate == "linear" and problem.z_top == 0.0 and problem.b != 0.0:
        raise ValueError("z_top = 0 with b > 0 needs the 'sqrt' coordinate (the g^2 coefficient is singular)")
    S, R = mesh.S, mesh.P.shape[0]
    flux = np.hstack([mesh.PD, -mesh.zy_t[:, None] * mesh.P])
    select = np.hstack([mesh.P, np.zeros_like(mesh.P)])
    eq = collocated(mesh)
    K = np.vstack([flux, eq.constraint_rows, select])
    B = np.zeros((2 * S, R))
    B[-R:] = np.eye(R)
    Q = np.linalg.solve(K, B)
    # K is badly scaled when z_top = 0 (z_y -> 0 at the surface): two steps of
    # iterative refinement bring Q to the accuracy of an extended-precision
    # solve (checked against mpmath at 40 digits).
    for _ in range(2):
        Q += np.linalg.solve(K, B - K @ Q)
    err = float(np.max(np.abs(B - K @ Q)))
    Qg, Qw = Q[:S], Q[S:]
    zy = mesh.zy_t
    L = problem.kappa * ((mesh.PD @ Qw) / zy[:, None] + problem.a * np.eye(R))
    for arr in (Qg, Qw, L):
        arr.setflags(write=False)
    return SemiDiscretisation(mesh, Qg, Qw, L, eq.points, err)


# -- initial conditions ---------------------------------------------------------
# -- results ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class IntegratorStats(FrozenResult):
    """What the stiff integrator did (from ``scipy.integrate.solve_ivp``)."""

    method: str
    rtol: float
    atol: float
    steps: int
    nfev: int
    njev: int
    nlu: int
    status: int
    message: str

    @property
    def success(self) -> bool:
        return self.status >= 0


@dataclass(frozen=True, eq=False)
class RateFit(FrozenResult):
    """Least-squares slope of ``log amplitude`` against ``t`` over a window.

    Attributes
    ----------
    rate : float
        The slope (a growth rate; negative for decay), in 1/(time unit).
    t_start, t_end : float
        The window.
    points : int
        Number of integrator steps in the window.
    rms_residual : float
        RMS deviation of ``log amplitude`` from the line (0 for a pure exponential).
    """

    rate: float
    t_start: float
    t_end: float
    points: int
    rms_residual: float


@dataclass(frozen=True, repr=False, eq=False)
class Evolution(Result):
    """A solution ``g(z, t)`` of the dynamics, at every integrator step.

    Headline quantity: the snapshots ``g``; ``error_estimate`` is relative to ``max |g|``.
    ``converged`` says the integrator succeeded (a stop on ``max_steps`` is not a failure:
    ``stop_reason`` says it); ``message`` is the integrator's and the stop reason.

    Attributes
    ----------
    problem : FluidityProblem
    mu : float
        Friction coefficient ``tan theta`` used for the velocity.
    t : ndarray, shape (nt,)
        Times (units of the problem: t0 for an incline, ``kappa = A^2``).
    g : ndarray, shape (nt, S)
        Snapshots of the fluidity at the nodes ``z``.
    z : ndarray, shape (S,)
        Depths of the nodes (0 = free surface, H = base).
    surface_velocity : ndarray, shape (nt,)
        ``v(0, t) = mu int_0^H g dz`` (sqrt(G d); no slip at the base).
    amplitude : ndarray, shape (nt,)
        ``max_z |g|``.
    N : int
        Total polynomial degree of the mesh.
    error_estimate : float
        ``max(rtol, Chebyshev tail of the last snapshot relative to max |g|)``.
    stats : IntegratorStats
    stop_reason : str
        ``"t_end"``, ``"amplitude"`` (fell below / rose above a threshold),
        ``"steady"``, ``"max_steps"`` or ``"failed"`` (the integrator gave up before t_end;
        ``stats.message`` says why).
    """

    record_report = {"N": "amplitude", "error_estimate": "N"}

    problem: FluidityProblem
    mu: float
    t: np.ndarray
    g: np.ndarray
    z: np.ndarray
    surface_velocity: np.ndarray
    amplitude: np.ndarray
    stats: IntegratorStats
    stop_reason: str
    mesh: Mesh = field(repr=False, compare=False, default=None)  # type: ignore[assignment]

    def _derive_report(self) -> dict[str, Any]:
        return {"converged": self.stats.success,
                "message": f"stopped on {self.stop_reason} at t = {self.t_final:.6g} after {self.stats.steps} steps"}

    @property
    def g_final(self) -> np.ndarray:
        return self.g[-1]

    @property
    def t_final(self) -> float:
        return float(self.t[-1])

    def Fr(self) -> np.ndarray:
        """Froude number ``mu int z g dz / H^(3/2)`` at every time (Eq. 20; lengths in d)."""
        return np.asarray(froude_number(self.mesh, self.g, self.mu))

    def log_slope(self, t_start: float | None = None, t_end: float | None = None) -> RateFit:
        """:func:`log_slope` of :attr:`amplitude` on ``[t_start, t_end]``."""
        return log_slope(self.t, self.amplitude, t_start, t_end)


def log_slope(t: np.ndarray, amplitude: np.ndarray, t_start: float | None = None,
              t_end: float | None = None) -> RateFit:
    """Slope of ``log(amplitude)`` against ``t`` by least squares on ``[t_start, t_end]``."""
    t = np.asarray(t, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    lo = t[0] if t_start is None else t_start
    hi = t[-1] if t_end is None else t_end
    sel = (t >= lo) & (t <= hi) & (a > 0)
    if np.count_nonzero(sel) < 3:
        raise ValueError(f"fewer than 3 samples in the window [{lo:g}, {hi:g}]")
    ts, la = t[sel], np.log(a[sel])
    A = np.column_stack([ts - ts.mean(), np.ones_like(ts)])
    coef, *_ = np.linalg.lstsq(A, la, rcond=None)
    res = la - A @ coef
    return RateFit(float(coef[0]), float(ts[0]), float(ts[-1]), int(ts.size),
                   float(np.sqrt(np.mean(res * res))))


# -- the integrator ------------------------------------------------------------------
def default_rtol(problem: FluidityProblem) -> float:
    """Integrator tolerance: 1e-9, or 1e-7 for ``z_top = 0``.

    With ``z_top = 0`` the first collocation point sits at ``z ~ 1e-6 d``;
    the right-hand side then carries ~1e-6 relative round-off there (stiffness
    ~1e9 times machine epsilon), and tighter tolerances make the integrator
    chase it (the step count explodes).  Rates are still measured to ~1e-9.
    """
    return 1e-9 if problem.z_top > 0 else 1e-7


def default_steady_tol(problem: FluidityProblem) -> float:
    """Steady-state test of :func:`evolve`: 1e-9, or 1e-6 for ``z_top = 0`` (round-off floors)."""
    return 1e-9 if problem.z_top > 0 else 1e-6


@blas_capped
def evolve(
    problem: FluidityProblem,
    initial: Initial,
    t_end: float,
    *,
    mu: float = 1.0,
    mesh: Mesh | None = None,
    n: int = 32,
    method: str = "Radau",
    rtol: float | None = None,
    atol: float | None = None,
    atol_factor: float = 0.1,
    stop_below: float | None = None,
    stop_above: float | None = None,
    steady_tol: float | None = None,
    max_steps: int = 200_000,
    discretisation: SemiDiscretisation | None = None,
) -> Evolution:
    """Integrate ``g_t = kappa (g_zz + a g - b g^2/sqrt(z + z_top))`` from ``initial``.

    Parameters
    ----------
    problem : FluidityProblem
        Any coefficients, Robin BCs and ``z_top >= 0``; time in t0 for an
        incline problem (``kappa = A^2``).
    initial : callable, SteadyState, array or "bagnold"
        See :meth:`SemiDiscretisation.collocation_values`.
    t_end : float
        Final time (> 0), unless a stopping condition fires first.
    mu : float
        ``tan theta``, only used for the velocity (default 1: ``int g``).
    mesh : Mesh, optional
        Default ``build_mesh(problem, n)`` (layer-adapted pieces of degree ``n``).
    method : {"Radau", "BDF"}
        Stiff integrator of ``scipy.integrate.solve_ivp``, given the exact Jacobian.
    rtol : float, optional
        Relative tolerance (default :func:`default_rtol`: 1e-9, 1e-8 for
        ``z_top = 0``, where tighter values hit the round-off floor).
    atol : float, optional
        Fixed absolute tolerance.  By default the error control follows the
        amplitude: the integration runs in chunks, each ending when
        ``max |g|`` has changed tenfold, with ``atol = atol_factor * rtol *
        max |g|`` at the chunk's start -- so exponentially decaying or growing
        states keep their relative accuracy (a fixed ``atol`` would either
        swamp them or, if tiny, make the integrator chase round-off).
    stop_below, stop_above : float, optional
        Stop when ``max |g|`` (at the collocation points) falls below / rises above this value.
    steady_tol : float, optional
        Stop when the collocation residual of the steady equation is small:
        ``max |z_y g_t| <= steady_tol * kappa max(|a|, 1/H^2) max |z_y| max |g|``
        (``z_y`` the metric of the mesh; weighting by it is what the BVP solver
        zeroes, and it keeps the round-off of the rows next to a ``z_top = 0``
        surface out of the test).  See :func:`default_steady_tol`.
    max_steps : int
        Give up (``stop_reason = "max_steps"``, a warning) after this many steps.
    discretisation : SemiDiscretisation, optional
        Reuse a prebuilt ODE (then ``mesh`` and ``n`` are ignored).

    Returns
    -------
    Evolution
        Every accepted integrator step (and the stopping point).
    """
    t_end = check.positive("t_end", t_end)
    mu = check.positive("mu", mu)
    rtol = check.in_range("rtol", default_rtol(problem) if rtol is None else rtol, 1e-13, 1e-3)
    atol_factor = check.positive("atol_factor", atol_factor)
    if method not in ("Radau", "BDF"):
        raise ValueError(f"method = {method!r} is not one of Radau, BDF")
    sd = discretisation if discretisation is not None else semi_discretise(problem, mesh, n=n)
    if sd.problem != problem:
        raise ValueError("discretisation was built for a different problem")
    y = sd.collocation_values(initial)
    with np.errstate(all="ignore"):
        rhs0 = sd.rhs(0.0, y)
    if not np.all(np.isfinite(rhs0)):
        # finite values whose g^2 term overflows (initial = 1e300 leaked scipy's "array must not
        # contain infs or NaNs" from inside Radau)
        raise ValueError(f"initial condition: the right-hand side overflows at t = 0 (max |g| = "
                         f"{float(np.max(np.abs(y))):.3g}); valid range: b max|g|^2/sqrt(z_top or the "
                         "first node) below about 1e300 -- scale the initial condition down")
    stops = _StopRules(
        atol=None if atol is None else check.positive("atol", atol),
        below=None if stop_below is None else check.positive("stop_below", stop_below),
        above=None if stop_above is None else check.positive("stop_above", stop_above),
        steady_tol=None if steady_tol is None else check.positive("steady_tol", steady_tol),
        max_steps=check.integer("max_steps", max_steps, 1),
    )
    run = _integrate(sd, y, t_end, method, rtol, atol_factor, stops)
    return _evolution(sd, mu, rtol, method, run)


@dataclass(frozen=True)
class _StopRules:
    """The validated stopping conditions of :func:`evolve`."""

    atol: float | None
    below: float | None
    above: float | None
    steady_tol: float | None
    max_steps: int


@dataclass
class _Run:
    """What the integration loop produced (internal to :func:`evolve`)."""

    ts: list[float]
    ys: list[np.ndarray]
    counts: np.ndarray
    reason: str = "t_end"
    status: int = 0
    message: str = "reached t_end"
    used_atol: float = math.inf


def _amplitude_event(level: float) -> Callable[[float, np.ndarray], float]:
    """Terminal event: ``max |g|`` crosses ``level`` (in log, so it is smooth in t)."""
    def ev(t: float, yy: np.ndarray) -> float:
        return math.log(float(np.max(np.abs(yy))) + 1e-300) - math.log(level)
    ev.terminal = True  # type: ignore[attr-defined]
    return ev


def _steady_measure(sd: SemiDiscretisation, steady_tol: float) -> Callable[[np.ndarray], float]:
    """log(residual / allowed): <= 0 when the collocation residual of the steady equation is small."""
    problem = sd.problem
    rate_scale = problem.kappa * max(abs(problem.a), 1.0 / problem.H**2)
    zy = sd.mesh.zy_t
    zy_max = float(np.max(np.abs(zy)))

    def measure(yy: np.ndarray) -> float:
        amp = float(np.max(np.abs(yy)))
        res = float(np.max(np.abs(zy * sd.rhs(0.0, yy))))
        return math.log(res + 1e-300) - math.log(steady_tol * rate_scale * zy_max * amp + 1e-300)

    return measure


def _step_budget(max_steps: int) -> Callable[[float, np.ndarray], float]:
    """Terminal event that fires once the integrator has taken about ``max_steps`` steps.

    It must be *continuous* in t, or the event root-finder fails ("f(a) and
    f(b) must have different signs"): positive while within budget; once the
    budget is spent, ``t_stop - t`` with ``t_stop`` halfway between the last
    two evaluation times, so the root lies inside the last step.
    """
    state = {"calls": 0, "last_t": -math.inf, "t_stop": math.inf}

    def guard(t: float, yy: np.ndarray) -> float:
        if math.isfinite(state["t_stop"]):
            return state["t_stop"] - t
        state["calls"] += 1
        if state["calls"] > max_steps and math.isfinite(state["last_t"]) and t > state["last_t"]:
            state["t_stop"] = 0.5 * (state["last_t"] + t)
            return state["t_stop"] - t
        state["last_t"] = max(state["last_t"], t)
        return 1.0

    guard.terminal = True  # type: ignore[attr-defined]
    return guard


def _chunk_events(amp: float, stops: _StopRules, steady: Callable[[np.ndarray], float] | None,
                  budget: Callable[[float, np.ndarray], float]) -> tuple[list[Any], list[str]]:
    """The terminal events of one integration chunk and what each means."""
    events: list[Any] = []
    kinds: list[str] = []
    for level in (stops.below, stops.above):
        if level is not None:
            events.append(_amplitude_event(level))
            kinds.append("amplitude")
    if steady is not None:
        def steady_event(tt: float, yy: np.ndarray) -> float:
            return steady(yy)
        steady_event.terminal = True  # type: ignore[attr-defined]
        steady_event.direction = -1  # type: ignore[attr-defined]
        events.append(steady_event)
        kinds.append("steady")
    if stops.atol is None:
        events += [_amplitude_event(10.0 * amp), _amplitude_event(0.1 * amp)]
        kinds += ["rescale", "rescale"]
    events.append(budget)
    kinds.append("max_steps")
    return events, kinds


def _integrate(sd: SemiDiscretisation, y: np.ndarray, t_end: float, method: str, rtol: float,
               atol_factor: float, stops: _StopRules) -> _Run:
    """Integrate in chunks (each ending when max |g| has changed tenfold) until a stop fires."""
    steady = None if stops.steady_tol is None else _steady_measure(sd, stops.steady_tol)
    budget = _step_budget(stops.max_steps)
    run = _Run([0.0], [y], np.zeros(3, dtype=int))
    t = 0.0
    while t < t_end:
        if steady is not None and steady(y) <= 0:
            run.reason = "steady"
            break
        amp = float(np.max(np.abs(y)))
        if amp == 0.0:
            break  # g = 0 stays 0
        chunk_atol = stops.atol if stops.atol is not None else atol_factor * rtol * amp
        run.used_atol = min(run.used_atol, chunk_atol)
        events, kinds = _chunk_events(amp, stops, steady, budget)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                sol = solve_ivp(sd.rhs, (t, t_end), y, method=method, jac=sd.jac, rtol=rtol, atol=chunk_atol,
                                events=events)
        except ValueError as exc:
            if "inf" not in str(exc) and "NaN" not in str(exc):
                raise
            # a trial step overflowed (g^2 of a huge state): scipy's "array must not contain infs or
            # NaNs" would escape; the run ends here, reported as failed, with what it had
            run.status, run.reason = -1, "failed"
            run.message = f"the state left the doubles in a step from t = {t:g} (max |g| = {amp:.3g})"
            log.warning("evolve: %s", run.message)
            break
        run.counts += (sol.nfev, sol.njev, sol.nlu)
        run.ts.extend(sol.t[1:])
        run.ys.extend(sol.y[:, 1:].T)
        if sol.status < 0:
            # not "t_end": the run ended early (it said "t_end" after failing at t = 1.5e-4)
            run.status, run.message, run.reason = int(sol.status), str(sol.message), "failed"
            log.warning("solve_ivp failed at t = %g: %s", sol.t[-1], sol.message)
            break
        if sol.status == 0:
            break
        hit = next(i for i, te in enumerate(sol.t_events) if te.size)
        t, y = float(sol.t_events[hit][0]), np.array(sol.y_events[hit][0])
        if t > run.ts[-1]:
            run.ts.append(t)
            run.ys.append(y)
        if kinds[hit] != "rescale":
            run.reason, run.message = kinds[hit], f"stopped: {kinds[hit]} condition met"
            if run.reason == "max_steps":
                log.warning("evolve: gave up after about %d steps at t = %g", stops.max_steps, t)
            break
        t, y = run.ts[-1], run.ys[-1]
    return run


def _evolution(sd: SemiDiscretisation, mu: float, rtol: float, method: str, run: _Run) -> Evolution:
    """The :class:`Evolution` of a finished run: nodal g, velocities, stats and the error estimate."""
    T = np.array(run.ts)
    G = sd.nodal(np.array(run.ys).T).T
    m = sd.mesh
    vs = mu * (G @ m.quadrature_weights)
    amp_nodal = np.max(np.abs(G), axis=1)
    used_atol = run.used_atol
    c = run.counts
    stats = IntegratorStats(method, rtol, float(used_atol if math.isfinite(used_atol) else 0.0),
                            int(T.size - 1), int(c[0]), int(c[1]), int(c[2]), run.status, run.message)
    g_end = G[-1]
    _, spatial = cheb.piecewise_resolution(m.coefficients(g_end), rtol, max(float(np.max(np.abs(g_end))), _EPS))
    return Evolution(sd.problem, mu, T, G, m.z.copy(), vs, amp_nodal, N=m.N, error_estimate=max(rtol, spatial), stats=stats,
                     stop_reason=run.reason, mesh=m)
