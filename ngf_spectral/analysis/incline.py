"""The physical incline problem: steady flows, the Froude number, the scaled Eq. (18).

Units: depths in grain diameters d, fluidity in sqrt(G/d), shear rate in
sqrt(G/d), velocity in sqrt(G d), growth rates in 1/t0.  The Froude number
``Fr = <v>/sqrt(G H)`` is dimensionless.  With no slip at the base,
``v(z) = int_z^H mu g dz'`` (Eq. 19), so ``<v> = (mu/H) int_0^H z g dz`` and
``Fr = mu int_0^H z g dz / H^(3/2)`` (Eq. 20).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.hstop import problem_hstop_over_d
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.errors import ConvergenceError, NgfError
from ngf_spectral.model.problem import FluidityProblem, RobinBC, scaled_problem
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, JopRheology, Material, Rheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import SteadyState, initial_state, rescaled_state, solve_from
from ngf_spectral.solvers.continuation import Branch, follow_branch, march, solve_direct
from ngf_spectral.solvers.eigen import Spectrum, spectrum
from ngf_spectral.spectral.collocation import Mesh, build_mesh

__all__ = [
    "InclineFlow",
    "incline_problem",
    "incline_hstop",
    "incline_branch",
    "solve_incline",
    "incline_curve",
    "scaled_branch",
    "unit_scaled",
    "upper_branch_state",
    "coexisting_flow",
    "Incline",
]


def incline_problem(
    rheology: Rheology,
    theta_deg: float,
    H_over_d: float,
    *,
    z_top: float = 0.5,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
) -> FluidityProblem:
    """The :class:`FluidityProblem` of a layer of thickness H at angle theta.

    ``a = k I_loc / A^2`` and ``b = k mu / (A^2 sqrt(phi cos theta))``
    (Eq. 7 with Eq. 9), ``kappa = A^2`` so that growth rates are in 1/t0.
    Below ``theta_1`` the static-state coefficient ``a`` is negative and
    ``b`` is irrelevant (set to 0).

    Raises
    ------
    NoSteadyStateError
        At or above ``theta_2`` for the Jop and consistent rheologies.
    """
    # checked in the order of the arguments, all before any outcome
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology (e.g. make_rheology('jop', material)), got {rheology!r}")
    theta = check.angle_deg("theta_deg", theta_deg)
    H = check.in_range("H_over_d", H_over_d, *check.H_OVER_D_RANGE)
    # (Incline.problem would check theta and H again: a small angle warned twice)
    return Incline(rheology, z_top, surface, base).problem_checked(theta, H)  # type: ignore[arg-type]


def incline_hstop(problem: FluidityProblem) -> float:
    """H_stop/d of a problem: Eq. 11 for the paper's BCs, the static layer's equation otherwise.

    The one policy of :func:`ngf_spectral.analysis.hstop.problem_hstop` (which
    also returns the error bound).
    """
    return problem_hstop_over_d(problem)


@dataclass(frozen=True, repr=False, eq=False)
class InclineFlow(Result):
    """A steady state of a layer on an incline (flowing or static), with its report.

    Headline quantity: the fluidity profile ``g`` (and with it ``Fr``) when flowing; at
    rest ``g = 0`` is exact and the decision rests on the sign of ``static_growth_rate``,
    so the estimate is that growth rate's (below 1: the sign, and so rest, is certain).
    A flow is returned only when resolved (``ConvergenceError`` otherwise).

    Attributes
    ----------
    theta_deg, H_over_d, z_top : float
    rheology, surface, base : str
        Names (``"jop"``, ``"neumann"``, ``"robin:1"``, ...).
    flowing : bool
        False below H_stop (decided by the sign of the static state's
        leading growth rate ``static_growth_rate``).
    hstop_over_d : float
    z : ndarray
        Depth below the free surface, in d (0 at the surface, H at the base),
        strictly increasing: the node each pair of neighbouring Chebyshev pieces
        shares appears once (so ``np.gradient`` and splines accept the profile;
        the piecewise form is ``state.mesh``).
    g, shear_rate, velocity : ndarray
        Fluidity (sqrt(G/d)), shear rate ``mu g`` (sqrt(G/d)) and velocity
        (sqrt(G d), no slip at the base) at ``z``.
    surface_velocity, Fr : float
    converged : bool
        False when ``error_estimate`` exceeds the requested ``tol``: within a few
        ulps-over-tol of H_stop the rounding of H_stop itself (4 eps) limits how well the
        input determines Fr (relative error ~ 4 eps / (H/H_stop - 1)); ``shortfall``
        and ``message`` say so.  Such a flow is returned, flagged, not as if accurate.
    shortfall : str
        Why ``converged`` is False (empty otherwise).
    coexisting_Fr : float or None
        With a velocity-weakening law: at rest, the Froude number of the stable
        flowing state that coexists with rest (the layer is bistable, H_stop < H <=
        H_start, and which state it is in depends on its history); flowing, that of
        a second stable flowing state (a wide bump's S-shaped branch); None if none.
        ``hstop_over_d`` is rest's threshold, H_start, for these laws.
    N : int
        Polynomial degree of the solution (or of the eigen-solve when static).
    error_estimate : float
        Estimated relative error of ``g`` (and of ``Fr``) when flowing; of
        ``static_growth_rate`` at rest.
    static_growth_rate : float
        Leading growth rate of ``g = 0`` at this H, in 1/t0.
    version : str
        Toolkit version that produced it.
    """

    report_defaults = {"converged": True}

    theta_deg: float
    H_over_d: float
    z_top: float
    rheology: str
    surface: str
    base: str
    flowing: bool
    hstop_over_d: float
    z: np.ndarray
    g: np.ndarray
    shear_rate: np.ndarray
    velocity: np.ndarray
    surface_velocity: float
    Fr: float
    static_growth_rate: float
    state: SteadyState | None = field(default=None, repr=False)
    version: str = __version__
    shortfall: str = ""
    coexisting_Fr: float | None = None
    incline: Incline | None = field(default=None, repr=False)
    tol: float | None = None

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """Inputs, the scalar results and the profiles ``z, g, shear_rate, velocity`` (for export).

        The inputs are all a recomputation needs (:func:`ngf_spectral.io.recompute.recompute`):
        the angle, the thickness, the incline (:meth:`Incline.describe`: rheology, material,
        the rheology's constants, ``z_top``, BCs) and ``tol``.
        """
        params = {k: getattr(self, k) for k in ("theta_deg", "H_over_d", "z_top", "rheology", "surface", "base")}
        if self.incline is not None:
            params = {"theta_deg": self.theta_deg, "H_over_d": self.H_over_d, **self.incline.describe()}
        if self.tol is not None:
            params["tol"] = self.tol
        scalars = {k: getattr(self, k) for k in ("flowing", "hstop_over_d", "Fr", "surface_velocity", "N",
                                                 "error_estimate", "static_growth_rate")}
        profiles = {k: np.asarray(getattr(self, k)) for k in ("z", "g", "shear_rate", "velocity")}
        return params, scalars, profiles

    def _derive_report(self) -> dict[str, Any]:
        return {"message": self._message_of_fields()}

    def _message_of_fields(self) -> str:
        # a velocity-weakening law's hstop_over_d is rest's threshold H_start (its H_stop is the fold)
        name = "H_start" if self.rheology == "weakening" else "H_stop"
        if self.flowing:
            text = f"flowing: H = {self.H_over_d:.6g} d > {name} = {self.hstop_over_d:.6g} d, resolved at N = {self.N}"
        else:
            text = f"at rest: H = {self.H_over_d:.6g} d <= {name} = {self.hstop_over_d:.6g} d (growth rate of g = 0 <= 0)"
            if name == "H_start" and self.coexisting_Fr is None and math.isfinite(self.hstop_over_d):
                text += "; no stable flowing state on the branch at this H"
        if self.coexisting_Fr is not None and self.flowing:
            text += (f"; another stable flowing state with Fr = {self.coexisting_Fr:.6g} coexists (which one the "
                     "layer is in depends on its history)")
        elif self.coexisting_Fr is not None:
            text = (f"at rest (stable): H = {self.H_over_d:.6g} d <= H_start = {self.hstop_over_d:.6g} d, and a stable "
                    f"flowing state with Fr = {self.coexisting_Fr:.6g} coexists: the layer is bistable, which state it "
                    "is in depends on its history (analysis.hysteresis.hstop_fold gives H_stop)")
        return f"{text}; {self.shortfall}" if self.shortfall else text

    def as_dict(self, profiles: bool = False) -> dict[str, object]:
        """Inputs and scalar results of :meth:`record_parts` (the one record path) in one flat
        dict, with the version; ``profiles`` adds the profiles as lists."""
        _, scalars, cols = self.record_parts()
        params = {k: getattr(self, k) for k in ("theta_deg", "H_over_d", "z_top", "rheology", "surface", "base")}
        out: dict[str, object] = {**params, **scalars, "version": self.version}
        if profiles:
            out.update({k: v.tolist() for k, v in cols.items()})
        return out


def incline_branch(problem: FluidityProblem, H_max: float, *, tol: float = 1e-10) -> Branch:
    """The flowing branch of ``problem``'s family in H, from H_stop to ``H_max``."""
    tol = check.tolerance("tol", tol)
    H_max = check.in_range("H_max", H_max, *check.H_OVER_D_RANGE)
    hs = incline_hstop(problem)
    if not (math.isfinite(hs) and hs > 0 and H_max > hs):
        raise ValueError(f"H_max = {H_max!r} must exceed H_stop = {hs!r}")
    _check_flowing_range(problem, hs, H_max)
    return follow_branch(problem.with_H, hs, H_max, tol=tol)


def solve_incline(
    material: Material | Rheology | Incline,
    theta_deg: float,
    H_over_d: float,
    *,
    rheology: str | Rheology | None = None,
    z_top: float = 0.5,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    tol: float = 1e-10,
    beta: float | None = None,
    B: float | None = None,
) -> InclineFlow:
    """The steady state of a layer of thickness ``H_over_d`` (in d) at ``theta_deg``.

    Parameters
    ----------
    material : Incline, Material or Rheology
        An :class:`~ngf_spectral.analysis.spec.Incline` (rheology, z_top and BCs in one
        value: then give none of ``rheology``, ``beta``, ``B``, ``z_top``, ``surface``,
        ``base``), or the loose arguments below, from which one is built
        (:meth:`Incline.build`).
    theta_deg : float
        Inclination in degrees, in (0, 90).
    H_over_d : float
        Thickness in grain diameters (> 0).
    rheology : {"jop", "linear", "consistent"}, Rheology or None
        A name (with ``material``; default ``"jop"``) or a rheology object, which
        carries its own material: pass it alone as the first argument or as
        ``rheology=`` with the same material.  A conflicting material, or
        ``beta``/``B`` that do not apply, is an error
        (:func:`ngf_spectral.model.rheology.resolve_rheology`).
    z_top : float
        Surface pressure regularisation in d (default 0.5, the paper's; 0 is exact).
    surface, base : str or RobinBC
        ``"neumann"``, ``"dirichlet"`` or ``"robin:ELL"`` (ELL in d).
    tol : float
        Relative accuracy of g.
    beta, B : float, optional
        For the consistent rheology (exact B from beta, or constant B).

    Returns
    -------
    InclineFlow
        ``flowing=False`` (g = 0, Fr = 0) when the static state is stable
        (H <= H_stop, any H below theta_1); otherwise the flowing state, by
        Newton from the leading-order onset / tall-layer predictor on the
        a-priori mesh (:func:`ngf_spectral.solvers.continuation.solve_direct`;
        no march from H_stop), with continuation from H_stop as the fallback.

    Raises
    ------
    NoSteadyStateError
        At or above theta_2 for the Jop and consistent rheologies.
    ValueError
        Invalid input (names the parameter and the valid range).
    """
    tol = check.tolerance("tol", tol)
    incline = Incline.build(material, rheology, beta=beta, B=B, z_top=z_top, surface=surface, base=base)
    rh = incline.rheology
    # checked once here (Incline.problem would check again); a small angle's warning names the
    # caller's line (validation.user_stacklevel)
    theta = check.angle_deg("theta_deg", theta_deg)
    H = check.in_range("H_over_d", H_over_d, *check.H_OVER_D_RANGE)
    problem = incline.problem_checked(theta, H)  # (incline_problem would build the Incline again)
    mu = math.tan(math.radians(theta))
    hs = incline_hstop(problem)
    static: Spectrum | None = None
    if problem.paper_bcs and problem.H > hs:
        rate = problem.paper_static_rate  # Eq. 10's exponent: no eigen-solve for a flowing layer
    else:
        static = spectrum(problem, modes=1)
        rate = static.leading
    common = dict(theta_deg=theta, H_over_d=problem.H, z_top=problem.z_top, rheology=rh.name,
                  surface=problem.surface.name, base=problem.base.name, hstop_over_d=hs,
                  static_growth_rate=rate, incline=incline, tol=tol)
    if rate <= 0 or not H_over_d > hs:
        rest = _static_flow(static if static is not None else spectrum(problem, modes=1), common)
        return _with_coexisting_flow(rest, rh, problem)
    _check_flowing_range(problem, hs, problem.H)
    if rh.subcritical_onset:  # the model says: the branch from onset runs backwards
        state, other = _weakening_flow(rh, theta, problem, tol)
        flow = _flow_from_state(state, mu, common, tol)
        return flow if other is None else dataclasses.replace(flow, coexisting_Fr=other)
    st = rescaled_state(solve_direct(unit_scaled(problem).with_H, hs, problem.H, tol=tol), problem)
    return _flow_from_state(st, mu, common, tol)


def _upper_branch(rheology: Rheology, theta: float, problem: FluidityProblem, tol: float) -> SteadyState:
    """The flowing state of a subcritical law: Newton from the upper-branch profile (not a
    continuation from H_start, whose weakly nonlinear start lies on the unstable branch)."""
    st = upper_branch_state(rheology, theta, problem.H, z_top=problem.z_top, surface=problem.surface,
                            base=problem.base, tol=tol)
    if st is None:
        raise ConvergenceError(f"no flowing state found at H_over_d = {problem.H!r} (velocity-weakening law, "
                               "Newton from the upper-branch profile)", H=problem.H,
                               suggestion="analysis.hysteresis.flowing_branch traces the branch through its fold")
    return st


def _weakening_flow(rheology: Rheology, theta: float, problem: FluidityProblem, tol: float
                    ) -> tuple[SteadyState, float | None]:
    """The stable flowing state of a layer with a subcritical onset above H_start, and the Froude
    number of another stable one beside it (or None).

    For the velocity-weakening law the states are read off its branch, constructed from the
    tall layer (:func:`ngf_spectral.analysis.weakening_branch.weakening_states`); with two
    stable states (a wide bump: the branch from a supercritical onset and the upper one) the
    state reported is the one on the branch from rest (what a layer that just lost its rest
    grows into), the other is the coexisting one.  Another law declaring a subcritical onset
    is searched from its upper-branch start (:func:`upper_branch_state`).
    """
    states = _constructed_states(rheology, theta, problem, tol)
    if states is None:
        return _upper_branch(rheology, theta, problem, tol), None
    stable = sorted((s for s in states if s.stable), key=lambda s: s.part != "from onset")
    if not stable:
        raise ConvergenceError(f"no stable flowing state on the constructed branch at H_over_d = {problem.H!r} "
                               "although rest is unstable there (velocity-weakening law)", H=problem.H,
                               suggestion="analysis.hysteresis.flowing_branch shows the branch")
    other = stable[1].state.froude_number(math.tan(math.radians(theta))) if len(stable) > 1 else None
    return stable[0].state, other


def _constructed_states(rheology: Rheology, theta: float, problem: FluidityProblem, tol: float) -> list[Any] | None:
    """The velocity-weakening law's states at ``problem.H`` from its constructed branch; None for
    any other law (which has no such construction)."""
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    if not (isinstance(rheology, VelocityWeakeningRheology) and rheology.delta_mu > 0):
        return None
    from ngf_spectral.analysis.weakening_branch import (
        weakening_states,  # that module builds on this one
    )

    return weakening_states(rheology, theta, problem.H, z_top=problem.z_top, surface=problem.surface,
                            base=problem.base, tol=tol)


def upper_branch_state(rheology: Rheology, theta_deg: float, H_over_d: float, *,
                       z_top: float = 0.5, surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                       tol: float = 1e-10) -> SteadyState | None:
    """The flowing state of the upper branch at ``H_over_d`` by Newton from the law's upper-branch
    profile (:meth:`Rheology.upper_branch_start`, with a base layer of a few d); None if Newton finds none.

    This is how a layer of a law with a subcritical onset (:attr:`Rheology.subcritical_onset`,
    e.g. velocity weakening) is found flowing: the branch that leaves rest at H_start runs
    *backwards* (to thinner layers, unstable), so a continuation from H_start upwards starts
    on nothing.
    """
    rh, H = rheology, H_over_d
    p0 = incline_problem(rh, theta_deg, H, z_top=z_top, surface=surface, base=base)
    constructed = _constructed_states(rh, theta_deg, p0, tol)
    if constructed is not None:
        # the velocity-weakening law: read off its constructed branch (a failed Newton search
        # from a guessed profile said "no state" where one exists)
        stable = [s.state for s in constructed if s.stable and float(np.max(s.state.g)) > 0.0]
        return stable[0] if stable else None
    start = rh.upper_branch_start(theta_deg, z_top)
    if start is None:
        raise ValueError(f"the {rh.name} rheology declares no upper-branch start (Rheology.upper_branch_start): "
                         "its flowing state is continued from the onset (solve_incline)")
    p = incline_problem(rh, theta_deg, H, z_top=z_top, surface=surface, base=base)
    mesh = build_mesh(p, n=32)
    ell = 2.0  # a few grain diameters: the base boundary layer of the guess
    base_factor = (lambda z: 1.0 - np.exp(-(H - z) / ell)) if p.base.ell == 0 else (lambda z: np.ones_like(z))
    u = initial_state(mesh, lambda z: start(z) * base_factor(z))
    try:
        return solve_from(mesh, u, tol=tol, max_n=256)
    except ConvergenceError:
        # Near theta_2 the base layer is far thinner than the guess's 2 d and Newton lands on a
        # sign-changing state (32.5 deg reported "no flowing state" although rest is unstable
        # there).  At large I the bump decays like I_w/I, so Jop's flowing state -- solved
        # robustly from its own predictor -- is close to the upper branch: start from it.
        return _from_jop_state(rh, theta_deg, H, z_top, surface, base, mesh)


def coexisting_flow(rheology: Rheology, theta_deg: float, H_over_d: float, *,
                    z_top: float = 0.5, surface: str | RobinBC = "neumann",
                    base: str | RobinBC = "dirichlet") -> SteadyState | None:
    """The stable flowing state of the upper branch at ``H_over_d``, if there is one; else None.

    Below H_start rest is stable, and for a law with a subcritical onset (velocity weakening,
    ``delta_mu > 0``) a flowing state can be stable beside it, down to the fold H_stop: the
    layer is bistable.  Newton from the upper-branch profile (a few ms) finds that state; it
    counts only if it flows and its leading growth rate is negative (the lower, unstable
    branch is not a state a layer is found in).  None for every other law.
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    if not rheology.subcritical_onset:
        return None
    st = upper_branch_state(rheology, theta_deg, H_over_d, z_top=z_top, surface=surface, base=base)
    if st is None or not float(np.max(st.g)) > 0.0:
        return None
    sigma = spectrum(st.problem, st, modes=1).leading
    return st if sigma < 0 else None


def _from_jop_state(rh: Rheology, theta_deg: float, H: float, z_top: float,
                    surface: str | RobinBC, base: str | RobinBC, mesh: Mesh) -> SteadyState | None:
    """The upper-branch state at H by Newton from Jop's flowing state of the same layer; None if none."""
    try:
        jop = solve_incline(JopRheology(rh.material), theta_deg, H, z_top=z_top, surface=surface, base=base)
    except (ValueError, NgfError):
        return None
    if not jop.flowing or jop.state is None:
        return None
    state = jop.state
    guess_mesh = state.mesh.with_problem(mesh.problem)
    try:
        return solve_from(guess_mesh, initial_state(guess_mesh, state), tol=1e-10, max_n=256)
    except ConvergenceError:
        return None


def incline_curve(
    material: Material | Rheology | Incline,
    theta_deg: float,
    H_over_d: np.ndarray | list[float],
    *,
    rheology: str | Rheology | None = None,
    z_top: float = 0.5,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    tol: float = 1e-10,
    beta: float | None = None,
    B: float | None = None,
) -> list[InclineFlow]:
    """:func:`solve_incline` for many thicknesses at one angle, aligned with ``H_over_d``.

    The thicknesses are visited in increasing order by one natural-parameter
    continuation from H_stop (:func:`ngf_spectral.solvers.continuation.march`), much
    faster than independent calls.
    """
    tol = check.tolerance("tol", tol)
    Hs = np.atleast_1d(check.real_array("H_over_d", H_over_d))
    if Hs.ndim != 1 or Hs.size == 0:
        raise ValueError(f"H_over_d must be a non-empty 1-D array, got shape {Hs.shape}")
    for h in Hs:
        check.in_range("H_over_d", h, *check.H_OVER_D_RANGE)
    incline = Incline.build(material, rheology, beta=beta, B=B, z_top=z_top, surface=surface, base=base)
    rh = incline.rheology
    theta = check.angle_deg("theta_deg", theta_deg)
    problem = incline.problem_checked(theta, float(np.max(Hs)))
    hs = incline_hstop(problem)
    mu = math.tan(math.radians(theta))
    out: list[InclineFlow | None] = [None] * Hs.size
    flowing = (Hs > hs) if math.isfinite(hs) else np.zeros(Hs.size, dtype=bool)
    solved: dict[float, SteadyState] = {}
    if np.any(flowing):
        targets = np.unique(Hs[flowing])
        _check_flowing_range(problem, hs, float(targets[-1]))
        if rh.subcritical_onset:  # no continuation from a subcritical onset: each point on its own
            states = [_weakening_flow(rh, theta, problem.with_H(float(H)), tol)[0] for H in targets]
        else:
            states = march(unit_scaled(problem).with_H, hs, targets, tol=tol)
        solved = {float(H): rescaled_state(st, problem.with_H(float(H))) for H, st in zip(targets, states, strict=True)}
    for i, H in enumerate(Hs):
        p = problem.with_H(float(H))
        if flowing[i] and p.paper_bcs:
            rate = p.paper_static_rate  # Eq. 10's exponent in closed form: the eigen-solve's number
        else:
            static = spectrum(p, modes=1)
            rate = static.leading
        common = dict(theta_deg=theta, H_over_d=float(H), z_top=p.z_top, rheology=rh.name,
                      surface=p.surface.name, base=p.base.name, hstop_over_d=hs,
                      static_growth_rate=rate, incline=incline, tol=tol)
        if not flowing[i] or rate <= 0:
            if flowing[i]:  # rate <= 0 by round-off just above H_stop: report it on a grid
                static = spectrum(p, modes=1)
            out[i] = _with_coexisting_flow(_static_flow(static, common), rh, p)
        else:
            out[i] = _flow_from_state(solved[float(H)], mu, common, tol)
    return out  # type: ignore[return-value]


def unit_scaled(problem: FluidityProblem) -> FluidityProblem:
    """``problem`` with ``b = a``: the form the steady solvers work in.

    ``g'' + a g - b g^2/sqrt(z + z_top) = 0`` is invariant under
    ``(g, b) -> (c g, b/c)`` (:func:`ngf_spectral.solvers.bvp.rescaled_state`),
    so the flowing state is ``(a/b)`` times that of the unit-scale problem,
    whose ``g`` is of order one.  Solving there keeps legal but extreme
    materials (``b = 1e300``, ``phi = 1e-300``, ``beta = 1e-150``) inside the
    normal doubles, where the unscaled state would underflow to "g = 0".
    """
    if problem.local is not None:  # a general local term carries its own scales
        return problem
    if not (problem.a > 0 and problem.b > 0):
        return problem
    if type(problem) is FluidityProblem:  # (dataclasses.replace, written out: local is None here)
        return FluidityProblem(problem.a, problem.a, problem.H, problem.z_top, problem.surface, problem.base,
                               problem.kappa)
    return dataclasses.replace(problem, b=problem.a)


def _check_flowing_range(problem: FluidityProblem, hs: float, H: float) -> None:
    """Input checks before a flowing solve: an onset to continue from, and H/H_stop <= R_MAX."""
    if hs <= 0:
        raise ValueError(
            f"base = {problem.base.name!r} with surface = {problem.surface.name!r} is not supported by the "
            "steady solver: H_stop = 0 (the static layer is unstable at every thickness), so the flowing "
            "branch has no onset to continue from; use a Dirichlet or Robin condition at one end"
        )
    if H / hs > check.R_MAX:
        # the bound on H itself, to enough digits to tell it from an H an ulp above it
        raise ValueError(
            f"H_over_d = {H!r} is outside the supported range H_over_d <= {check.R_MAX:g} H_stop = "
            f"{check.R_MAX * hs:.10g} of the steady solver (H_stop = {hs:.6g} d here)"
        )


def _static_flow(static: Spectrum, common: dict[str, object]) -> InclineFlow:
    """The static layer (g = 0, Fr = 0), reported on the eigen-solve's grid and resolution."""
    z = static.z[_distinct_nodes(static.z)]
    zeros = np.zeros_like(z)
    return InclineFlow(flowing=False, z=z, g=zeros, shear_rate=zeros, velocity=zeros,
                       surface_velocity=0.0, Fr=0.0, N=static.N,
                       error_estimate=float(static.error_estimate[0]), **common)  # type: ignore[arg-type]


def _with_coexisting_flow(rest: InclineFlow, rheology: Rheology, problem: FluidityProblem) -> InclineFlow:
    """``rest``, told of a stable flowing state beside it (velocity-weakening laws only: bistability).

    Without this a layer between the fold H_stop and H_start would be reported at rest
    with no word of the flowing state it can equally be in -- the wrong branch, silently.
    """
    if not (rheology.subcritical_onset and math.isfinite(rest.hstop_over_d)):
        return rest
    st = coexisting_flow(rheology, rest.theta_deg, rest.H_over_d, z_top=problem.z_top, surface=problem.surface,
                         base=problem.base)
    if st is None:
        return rest
    return dataclasses.replace(rest, coexisting_Fr=float(st.froude_number(math.tan(math.radians(rest.theta_deg)))))


def _distinct_nodes(z: np.ndarray) -> np.ndarray:
    """Mask dropping the repeated interface node of neighbouring pieces (z strictly increasing)."""
    keep = np.ones(z.size, dtype=bool)
    np.greater(z[1:], z[:-1], out=keep[1:])
    return keep


def _flow_from_state(st: SteadyState, mu: float, common: dict[str, object], tol: float) -> InclineFlow:
    z, g, v = st.z, st.g, mu * st.integral_to_base()
    if len(st.mesh.pieces) > 1:  # one piece repeats no node: nothing to drop
        keep = _distinct_nodes(z)
        z, g, v = z[keep], g[keep], v[keep]
    Fr = st.froude_number(mu)
    err = float(st.error_estimate)
    return InclineFlow(flowing=True, z=z, g=g, shear_rate=mu * g, velocity=v,
                       surface_velocity=float(v[0]), Fr=float(Fr), N=st.N, error_estimate=err, state=st,
                       converged=err <= tol, shortfall=onset_shortfall(err, tol, float(common["H_over_d"]),  # type: ignore[arg-type]
                                                                        float(common["hstop_over_d"])),  # type: ignore[arg-type]
                       **common)  # type: ignore[arg-type]


def onset_shortfall(error_estimate: float, tol: float, H: float, hstop: float) -> str:
    """Why a flow near onset misses ``tol`` ('' when it does not): the one wording, for the
    incline and the Froude curve (H, H_stop in any one unit; for Eq. 18 ``H = R``, ``hstop = 1``)."""
    if error_estimate <= tol:
        return ""
    text = f"Fr is known only to {error_estimate:.1e} relative, above tol = {tol:g}"
    if H / hstop - 1.0 < 1e-3:
        text += (f": H/H_stop - 1 = {H / hstop - 1.0:.2e} is so close to onset that the rounding of H_stop "
                 "(4 eps) limits it")
    return text


# -- the scaled consistent problem, Eq. 18 (Fr(R): analysis/froude.py) ---------------
def scaled_branch(R_max: float, beta: float = BETA_GLASS_BEADS, tol: float = 1e-10) -> Branch:
    """The flowing branch of Eq. 18 from R = 1 to ``R_max``."""
    R_max = check.in_range("R_max", R_max, 1.0, check.R_MAX, lo_open=True)
    beta = check.positive("beta", beta)
    tol = check.tolerance("tol", tol)
    return follow_branch(lambda R: scaled_problem(R, beta), 1.0, R_max, tol=tol)
