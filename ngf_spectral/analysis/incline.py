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
from functools import lru_cache
from typing import Any, TypeGuard

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.hstop import problem_hstop
from ngf_spectral.errors import ConvergenceError, NoSteadyStateError
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc, scaled_problem
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, Material, Rheology, resolve_rheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import SteadyState, rescaled_state
from ngf_spectral.solvers.continuation import Branch, follow_branch, march, solve_direct
from ngf_spectral.solvers.eigen import Spectrum, spectrum

__all__ = [
    "InclineFlow",
    "incline_problem",
    "incline_hstop",
    "incline_branch",
    "solve_incline",
    "incline_curve",
    "FroudeCurve",
    "froude_curve",
    "scaled_branch",
    "unit_scaled",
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
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology (e.g. make_rheology('jop', material)), got {rheology!r}")
    theta = check.angle_deg("theta_deg", theta_deg)
    H = check.in_range("H_over_d", H_over_d, *check.H_OVER_D_RANGE)
    zt = check.in_range("z_top", z_top, 0.0, check.Z_TOP_MAX)
    surface_bc, base_bc = parse_bc(surface), parse_bc(base)  # all input checked before any outcome
    mu = math.tan(math.radians(theta))
    _, runaway = _flow_masks(rheology, theta)
    if runaway:
        raise NoSteadyStateError(
            f"theta = {theta:g} deg is at or above theta_2 = {rheology.theta_range_deg[1]:.6g} deg: "
            f"the {rheology.name} rheology has no steady state there (every layer accelerates)"
        )
    A2 = rheology.material.A ** 2
    if bool(rheology.flow_masks(mu)[0]):
        # at or below theta_1 (an angle a few ulps above arctan(mu_s) *is* theta_1, the one
        # rule of Rheology.flow_masks): the static state is stable at every H, so the source
        # must not be positive
        a, b = min(float(rheology.source(mu)) / A2, 0.0), 0.0
    else:
        a, b = rheology.steady_coefficients(theta)
    return FluidityProblem(a=a, b=b, H=H, z_top=zt, surface=surface_bc, base=base_bc, kappa=A2,
                           local=rheology.local_term(theta))


def _flow_masks(rheology: Rheology, theta: float) -> tuple[bool, bool]:
    static, runaway = rheology.flow_masks(math.tan(math.radians(theta)))
    return bool(static), bool(runaway)


def incline_hstop(problem: FluidityProblem) -> float:
    """H_stop/d of a problem: Eq. 11 for the paper's BCs, the static layer's equation otherwise.

    The one policy of :func:`ngf_spectral.analysis.hstop.problem_hstop` (which
    also returns the error bound).
    """
    return problem_hstop(problem).hstop_over_d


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

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """Inputs, the scalar results and the profiles ``z, g, shear_rate, velocity`` (for export)."""
        params = {k: getattr(self, k) for k in ("theta_deg", "H_over_d", "z_top", "rheology", "surface", "base")}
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
        params, scalars, cols = self.record_parts()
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
    material: Material | Rheology,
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
    material : Material or Rheology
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
    rh = resolve_rheology(material, rheology, beta=beta, B=B)
    problem = incline_problem(rh, theta_deg, H_over_d, z_top=z_top, surface=surface, base=base)
    theta = float(theta_deg)
    mu = math.tan(math.radians(theta))
    hs = incline_hstop(problem)
    static: Spectrum | None = None
    if problem.paper_bcs and problem.H > hs:
        # Eq. 10's exponent in closed form (as incline_curve): no eigen-solve for a flowing layer
        rate = problem.kappa * (problem.a - (0.5 * math.pi / problem.H) ** 2)
    else:
        static = spectrum(problem, modes=1)
        rate = static.leading
    common = dict(theta_deg=theta, H_over_d=problem.H, z_top=problem.z_top, rheology=rh.name,
                  surface=problem.surface.name, base=problem.base.name, hstop_over_d=hs,
                  static_growth_rate=rate)
    if rate <= 0 or not H_over_d > hs:
        rest = _static_flow(static if static is not None else spectrum(problem, modes=1), common)
        return _with_coexisting_flow(rest, rh, problem)
    _check_flowing_range(problem, hs, problem.H)
    if _subcritical(rh):
        state, other = _weakening_flow(rh, theta, problem, tol)
        flow = _flow_from_state(state, mu, common, tol)
        return flow if other is None else dataclasses.replace(flow, coexisting_Fr=other)
    st = rescaled_state(solve_direct(unit_scaled(problem).with_H, hs, problem.H, tol=tol), problem)
    return _flow_from_state(st, mu, common, tol)


def _subcritical(rheology: Rheology) -> TypeGuard[VelocityWeakeningRheology]:
    """A velocity-weakening law: rest loses stability at H_start to a branch that runs backwards."""
    return isinstance(rheology, VelocityWeakeningRheology) and rheology.delta_mu > 0


def _weakening_flow(rheology: Rheology, theta: float, problem: FluidityProblem, tol: float
                    ) -> tuple[SteadyState, float | None]:
    """The stable flowing state of a velocity-weakening layer above H_start, and the Froude
    number of another stable one beside it (or None), read off the branch constructed from the
    tall layer (:func:`ngf_spectral.analysis.weakening_branch.weakening_states`; not a
    continuation from H_start, whose weakly nonlinear start lies on the unstable branch).

    With two stable states (a wide bump: the branch from a supercritical onset and the
    upper one) the state reported is the one on the branch from rest (what a layer that
    just lost its rest grows into); the other is the coexisting one.
    """
    from ngf_spectral.analysis.weakening_branch import (
        weakening_states,  # that module builds on this one
    )

    assert isinstance(rheology, VelocityWeakeningRheology)
    states = weakening_states(rheology, theta, problem.H, z_top=problem.z_top, surface=problem.surface,
                              base=problem.base, tol=tol)
    stable = sorted((s for s in states if s.stable), key=lambda s: s.part != "from onset")
    if not stable:
        raise ConvergenceError(f"no stable flowing state on the constructed branch at H_over_d = {problem.H!r} "
                               "although rest is unstable there (velocity-weakening law)", H=problem.H,
                               suggestion="analysis.hysteresis.flowing_branch shows the branch")
    other = stable[1].state.froude_number(math.tan(math.radians(theta))) if len(stable) > 1 else None
    return stable[0].state, other


def incline_curve(
    material: Material | Rheology,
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
    rh = resolve_rheology(material, rheology, beta=beta, B=B)
    problem = incline_problem(rh, theta_deg, float(np.max(Hs)), z_top=z_top, surface=surface, base=base)
    hs = incline_hstop(problem)
    mu = math.tan(math.radians(float(theta_deg)))
    out: list[InclineFlow | None] = [None] * Hs.size
    flowing = (Hs > hs) if math.isfinite(hs) else np.zeros(Hs.size, dtype=bool)
    solved: dict[float, SteadyState] = {}
    if np.any(flowing):
        targets = np.unique(Hs[flowing])
        _check_flowing_range(problem, hs, float(targets[-1]))
        if _subcritical(rh):  # no continuation from a subcritical onset: each point on its own
            states = [_weakening_flow(rh, float(theta_deg), problem.with_H(float(H)), tol)[0] for H in targets]
        else:
            states = march(unit_scaled(problem).with_H, hs, targets, tol=tol)
        solved = {float(H): rescaled_state(st, problem.with_H(float(H))) for H, st in zip(targets, states, strict=True)}
    for i, H in enumerate(Hs):
        p = problem.with_H(float(H))
        if flowing[i] and p.paper_bcs:
            # Eq. 10's exponent in closed form: the same number the eigen-solve gives
            rate = p.kappa * (p.a - (0.5 * math.pi / p.H) ** 2)
        else:
            static = spectrum(p, modes=1)
            rate = static.leading
        common = dict(theta_deg=float(theta_deg), H_over_d=float(H), z_top=p.z_top, rheology=rh.name,
                      surface=p.surface.name, base=p.base.name, hstop_over_d=hs,
                      static_growth_rate=rate)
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
    return dataclasses.replace(problem, b=problem.a) if problem.a > 0 and problem.b > 0 else problem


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
    if not (_subcritical(rheology) and math.isfinite(rest.hstop_over_d)):
        return rest
    from ngf_spectral.analysis.hysteresis import coexisting_flow  # hysteresis builds on this module

    st = coexisting_flow(rheology, rest.theta_deg, rest.H_over_d, z_top=problem.z_top, surface=problem.surface,
                         base=problem.base)
    if st is None:
        return rest
    return dataclasses.replace(rest, coexisting_Fr=float(st.froude_number(math.tan(math.radians(rest.theta_deg)))))


def _distinct_nodes(z: np.ndarray) -> np.ndarray:
    """Mask dropping the repeated interface node of neighbouring pieces (z strictly increasing)."""
    return np.concatenate([[True], np.diff(z) > 0])


def _flow_from_state(st: SteadyState, mu: float, common: dict[str, object], tol: float) -> InclineFlow:
    keep = _distinct_nodes(st.z)
    v = (mu * st.integral_to_base())[keep]
    g = st.g[keep]
    Fr = st.froude_number(mu)
    err = float(st.error_estimate)
    return InclineFlow(flowing=True, z=st.z[keep], g=g, shear_rate=mu * g, velocity=v,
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


# -- the scaled consistent problem, Eq. 18 -------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class FroudeCurve(Result):
    """``Fr(R)`` of the scaled problem (Eq. 18, Fr from Eq. 20), aligned with the input R.

    Headline quantity: ``Fr`` at each R.  A curve is returned only when every point is
    resolved (``ConvergenceError`` otherwise); ``converged`` is False if some point's
    estimate exceeds the requested ``tol`` (``message`` names them).

    Attributes
    ----------
    R, Fr, g_surface : ndarray
        ``g_surface`` is the scaled fluidity g~ at the free surface.
    N : ndarray of int
        Polynomial degree per point (0 at R = 1, where g = 0 exactly).
    error_estimate : ndarray
        Estimated relative error of each Fr (0 at R = 1, where Fr = 0 exactly).
    beta : float
    states : tuple of SteadyState or None, optional
        The profiles, when asked for (None at R = 1).
    """

    R: np.ndarray
    Fr: np.ndarray
    g_surface: np.ndarray
    beta: float
    states: tuple[SteadyState | None, ...] | None = None
    version: str = __version__

    tol: float = 1e-10

    def _derive_report(self) -> dict[str, Any]:
        return {"converged": bool(np.all(self.error_estimate <= self.tol)),
                "message": self._message_of_fields()}

    def _message_of_fields(self) -> str:
        text = f"{self.R.size} points resolved, N <= {int(np.max(self.N))}"
        worst = int(np.argmax(self.error_estimate))
        short = onset_shortfall(float(self.error_estimate[worst]), self.tol, float(self.R[worst]), 1.0)
        return f"{text}; at R = {float(self.R[worst])!r}: {short}" if short else text

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """``beta``, the largest N and error, and the columns ``R, Fr, g_surface, N, error_estimate``."""
        profiles = {"R": self.R, "Fr": self.Fr, "g_surface": self.g_surface, "N": self.N,
                    "error_estimate": self.error_estimate}
        scalars = {"N_max": int(np.max(self.N)) if self.N.size else 0,
                   "error_estimate_max": float(np.max(self.error_estimate)) if self.N.size else 0.0}
        return {"beta": self.beta, "problem": "Eq. 18 (scaled consistent rheology)"}, scalars, profiles

    def as_records(self) -> list[dict[str, float | int]]:
        return [
            {"R": float(r), "Fr": float(f), "g_surface": float(g), "N": int(n), "error_estimate": float(e)}
            for r, f, g, n, e in zip(self.R, self.Fr, self.g_surface, self.N, self.error_estimate, strict=True)
        ]


def scaled_branch(R_max: float, beta: float = BETA_GLASS_BEADS, tol: float = 1e-10) -> Branch:
    """The flowing branch of Eq. 18 from R = 1 to ``R_max``."""
    R_max = check.in_range("R_max", R_max, 1.0, check.R_MAX, lo_open=True)
    beta = check.positive("beta", beta)
    tol = check.tolerance("tol", tol)
    return follow_branch(lambda R: scaled_problem(R, beta), 1.0, R_max, tol=tol)


def froude_curve(
    R: np.ndarray | list[float] | float,
    beta: float = BETA_GLASS_BEADS,
    tol: float = 1e-10,
    profiles: bool = False,
) -> FroudeCurve:
    """Fr(R) of the scaled consistent problem (paper Eqs. 18-20) by continuation.

    Parameters
    ----------
    R : array_like
        Values of ``H/H_stop >= 1``, in any order (the result is aligned).
    beta : float
        Froude slope in Eq. 18 (default 0.136).
    tol : float
        Relative accuracy of each solution.
    profiles : bool
        Keep the solutions (``states``).

    Notes
    -----
    ``Fr(1) = 0`` exactly (the bifurcation point).  The R > 1 are visited in
    increasing order by :func:`ngf_spectral.solvers.continuation.march` (Newton from a
    secant predictor, steps halved when Newton fails or leaves the flowing
    branch), so the result does not depend on the order or spacing of the input.
    A single R > 1 is solved directly, by Newton from the leading-order
    predictor (:func:`ngf_spectral.solvers.continuation.solve_direct`).

    Close to onset (``R - 1`` below about 3e-4) ``Fr`` is taken from the onset
    expansion ``s1 e + s2 e^2 + s3 e^3`` (``e = R - 1``, exact in floating point)
    wherever its estimate is below the solve's: the discrete problem's own onset is
    R = 1 only to round-off, which costs the solve ``~4e-15/e`` relative, while the
    expansion is exact to ``~1e-15`` there (``_onset_values``).  ``g_surface`` and
    ``states`` stay those of the solve.
    """
    beta = check.froude_slope("beta", beta)
    tol = check.tolerance("tol", tol)
    Rv = np.atleast_1d(check.real_array("R", R))
    if Rv.ndim != 1 or Rv.size == 0:
        raise ValueError(f"R must be a non-empty 1-D array, got shape {Rv.shape}")
    if not np.all(np.isfinite(Rv)) or np.any(Rv < 1.0) or np.any(Rv > check.R_MAX):
        bad = Rv[~(np.isfinite(Rv) & (Rv >= 1.0) & (Rv <= check.R_MAX))][0]
        raise ValueError(f"R = {bad!r} is outside the valid range [1, {check.R_MAX:g}]")
    Fr = np.zeros_like(Rv)
    gs = np.zeros_like(Rv)
    N = np.zeros(Rv.size, dtype=int)
    err = np.zeros_like(Rv)
    states: list[SteadyState | None] = [None] * Rv.size
    flowing = Rv > 1.0
    if np.any(flowing):
        order = np.argsort(Rv)
        order = order[flowing[order]]
        uniq, inverse = np.unique(Rv[order], return_inverse=True)
        unit = lambda r: unit_scaled(scaled_problem(r, BETA_GLASS_BEADS))  # noqa: E731
        if uniq.size == 1:  # one point: Newton from the leading-order predictor, no march
            found = [solve_direct(unit, 1.0, float(uniq[0]), tol=tol)]
        else:
            found = march(unit, 1.0, uniq, tol=tol)
        # g of Eq. 18 is proportional to beta: any beta > 0 from the one unit-scale solve
        solved = [rescaled_state(st, scaled_problem(float(r), beta)) for r, st in zip(uniq, found, strict=True)]
        for k, i in enumerate(order):
            st = solved[inverse[k]]
            Fr[i] = st.froude_number(Rv[i])  # Eq. 20: lengths in H, mu -> R
            gs[i] = st.g_surface
            N[i] = st.N
            err[i] = st.error_estimate  # relative, for g and so for Fr (a linear functional of g)
            states[i] = st
        _onset_values(Rv, beta, Fr, gs, err)
    return FroudeCurve(Rv, Fr, gs, N=N, error_estimate=err, beta=beta, states=tuple(states) if profiles else None, tol=tol)


#: Points of the continuation that measure the onset expansion's third and fourth coefficients.
_ONSET_FIT_EPS = (1e-2, 2e-2)
_EPS = float(np.finfo(float).eps)


@lru_cache(maxsize=1)
def _onset_fit() -> tuple[float, float]:
    """``(s3, |s4|)`` of ``Fr = s1 e + s2 e^2 + s3 e^3 + s4 e^4 + ...`` (e = R - 1) at beta = 0.136.

    Measured from the continuation at ``e = 0.01, 0.02`` (Fr to ~1e-13 relative there):
    ``r(e) = (Fr - s1 e - s2 e^2)/e^3 = s3 + s4 e + ...`` gives both by a secant.  Only
    the estimate of the truncation rests on ``s4``.  Every coefficient is proportional
    to beta (``g`` of Eq. 18 is).
    """
    from ngf_spectral.analysis.asymptotics import (
        onset_expansion,  # the asymptotics sit above this module
    )

    ex = onset_expansion(BETA_GLASS_BEADS)
    unit = lambda r: unit_scaled(scaled_problem(r, BETA_GLASS_BEADS))  # noqa: E731
    r = []
    for e in _ONSET_FIT_EPS:
        st = rescaled_state(solve_direct(unit, 1.0, 1.0 + e, tol=1e-13), scaled_problem(1.0 + e, BETA_GLASS_BEADS))
        r.append((float(st.froude_number(1.0 + e)) - ex.slope * e - ex.second * e**2) / e**3)
    e0, e1 = _ONSET_FIT_EPS
    s4 = (r[1] - r[0]) / (e1 - e0)
    return r[0] - s4 * e0, abs(s4)


def _onset_values(R: np.ndarray, beta: float, Fr: np.ndarray, gs: np.ndarray, err: np.ndarray) -> None:
    """Near R = 1, Fr from the onset expansion where it is more accurate than the solve (in place).

    Eq. 18's onset is R = 1 exactly and ``e = R - 1`` is exact in floating point, so
    ``Fr = s1 e + s2 e^2 + s3 e^3`` (``s1, s2`` Fresnel closed forms at mpmath precision,
    ``s3`` measured, :func:`_onset_fit`) is exact to its truncation ``~ 2 |s4| e^4``,
    where the discrete state carries ``~ 4e-15/e`` (the discrete onset is R = 1 only to
    round-off).  The expansion is taken where its estimate is the smaller (e below about
    3e-4), and its estimate is reported.  ``g~(0)`` is left from the state, to its own
    error (its onset expansion has no measured third term).
    """
    cand = (R > 1.0) & (R - 1.0 < 1e-3)
    if not np.any(cand):
        return
    from ngf_spectral.analysis.asymptotics import (
        onset_expansion,  # the asymptotics sit above this module
    )

    ex = onset_expansion(beta)
    s3, s4 = _onset_fit()
    scale = beta / BETA_GLASS_BEADS
    e = R[cand] - 1.0
    series = ex.slope * e + ex.second * e**2 + scale * s3 * e**3
    est = 2.0 * scale * s4 * e**4 / (ex.slope * e) + ex.error_estimate + 4.0 * _EPS
    better = est < err[cand]
    idx = np.flatnonzero(cand)[better]
    Fr[idx] = series[better]
    err[idx] = est[better]
