"""Transients of the incline, checked against the eigen and steady solvers (paper Sec. 4).

The method of lines (:mod:`ngf_spectral.solvers.dynamics`) integrates
``t0 dg/dt = A^2 d^2 g_zz + k g (I_loc - I_g)`` (Eq. 7 with Eq. 9); this
module runs the paper's three numerical experiments with it and compares
each with the independent steady-state route:

* :func:`decay_to_rest` -- below H_stop (or tilted below theta_stop) the
  layer stops at the rate of the static state's leading eigenvalue (Eq. 10);
* :func:`growth_from_rest` -- above H_stop a tiny perturbation of ``g = 0``
  grows at that rate, then saturates on the flowing branch;
* :func:`relax_to_steady` -- from the Bagnold profile the layer relaxes to
  the continuation's steady state, at the flowing state's leading rate.

Units as in :mod:`ngf_spectral.solvers.dynamics`: time in t0, depths in d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.analysis.incline import incline_branch, incline_problem, solve_incline
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology, Material
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import SteadyState
from ngf_spectral.solvers.dynamics import (
    Evolution,
    Initial,
    RateFit,
    bagnold_fluidity,
    default_steady_tol,
    evolve,
    log_slope,
    semi_discretise,
)
from ngf_spectral.solvers.eigen import spectrum
from ngf_spectral.spectral.collocation import Mesh

__all__ = [
    "Transients",
    "transient_checks",
    "RateCheck",
    "OnsetCheck",
    "Relaxation",
    "decay_to_rest",
    "growth_from_rest",
    "relax_to_steady",
    "steady_branch_state",
]


# -- checks against the eigen solver and the BVP ----------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class RateCheck(Result):
    """A measured growth/decay rate against the eigen solver's leading ``sigma``.

    Attributes
    ----------
    evolution : Evolution
    fit : RateFit
        The measured rate (late-time log slope for decay, early-time for growth).
    sigma : float
        ``spectrum(problem).leading`` (static state ``g = 0``).
    sigma_error_estimate : float
    relative_error : float
        ``|fit.rate - sigma| / |sigma|``.
    N : int
        Degree of the eigen solve.
    """

    record_report = {"N": "relative_error"}

    evolution: Evolution
    fit: RateFit
    sigma: float
    sigma_error_estimate: float
    relative_error: float

    def _derive_report(self) -> dict[str, Any]:
        # error_estimate: relative error of the measured rate: its discrepancy with the (far more accurate) eigenvalue.
        return {"converged": self.evolution.converged,
                "message": f"measured rate {self.fit.rate:.10g} against sigma = {self.sigma:.10g}",
                "error_estimate": self.relative_error + relative_error(self.sigma_error_estimate, self.sigma)}


@dataclass(frozen=True, repr=False, eq=False)
class OnsetCheck(Result):
    """Growth from a small perturbation of ``g = 0`` and saturation on the flowing branch.

    Attributes
    ----------
    growth : RateCheck
        Early (linear) growth against ``sigma`` of the static state.
    steady : SteadyState
        The flowing state from continuation (:func:`steady_branch_state`).
    g_error : float
        ``max |g(T) - g_steady| / max |g_steady|`` at the end of the evolution.
    surface_velocity_steady : float
        ``mu int g_steady``, in sqrt(G d).
    """

    growth: RateCheck
    steady: SteadyState
    g_error: float
    surface_velocity_steady: float

    @property
    def evolution(self) -> Evolution:
        return self.growth.evolution

    def _derive_report(self) -> dict[str, Any]:
        # error_estimate: relative error of the saturated state against the continuation (and of the growth rate).
        return {"N": max(self.growth.N, self.evolution.N, self.steady.N),
                "converged": self.growth.converged,
                "message": f"grew at {self.growth.fit.rate:.6g}, saturated within {self.g_error:.2g} of the steady state",
                "error_estimate": max(self.growth.error_estimate, self.g_error)}


@dataclass(frozen=True, repr=False, eq=False)
class Relaxation(Result):
    """The paper's route to a steady state: evolve Eq. 7 from the Bagnold profile.

    Attributes
    ----------
    evolution : Evolution
        Stopped when ``max |g_t| <= steady_tol kappa a max |g|``.
    steady : SteadyState
        The continuation's solution at the same H.
    t_steady : float
        Time at which the stopping test was met (t0).
    g_error : float
        ``max |g(t_steady) - g_steady| / max |g_steady|`` (nodes of the evolution mesh).
    Fr_evolved, Fr_continuation : float
        Froude numbers of the two (Eq. 20).
    approach : RateFit
        Late-time log slope of ``max |g - g_steady|``.
    sigma_flowing : float
        Leading growth rate of the flowing state (``spectrum(problem, steady)``);
        the approach rate should equal it.
    """

    evolution: Evolution
    steady: SteadyState
    t_steady: float
    g_error: float
    Fr_evolved: float
    Fr_continuation: float
    approach: RateFit
    sigma_flowing: float

    def _derive_report(self) -> dict[str, Any]:
        # error_estimate: relative difference of the relaxed state from the continuation's (the measured error).
        return {"N": max(self.evolution.N, self.steady.N),
                "converged": self.evolution.converged,
                "message": f"steady at t = {self.t_steady:.6g} t0, within {self.g_error:.2g} of the continuation",
                "error_estimate": self.g_error}


def _rate_check(evo: Evolution, fit: RateFit, problem: FluidityProblem) -> RateCheck:
    sp = spectrum(problem, modes=1)
    sigma = sp.leading
    return RateCheck(evo, fit, sigma, float(sp.growth_rate_errors[0]), abs(fit.rate - sigma) / abs(sigma), N=sp.N)


def decay_to_rest(
    problem: FluidityProblem,
    initial: Initial = "bagnold",
    *,
    mu: float = 1.0,
    decades: float = 12.0,
    fit_decades: float = 4.0,
    t_max: float = 1e6,
    mesh: Mesh | None = None,
    n: int = 32,
    **evolve_kwargs: object,
) -> RateCheck:
    """A perturbed layer below H_stop stops; its decay rate against ``sigma``.

    Evolves until ``max |g|`` has fallen by ``10^decades`` and fits the log
    slope of ``max |g|`` over the last ``fit_decades`` decades: the late-time
    regime, where the higher modes (relative size ``exp((sigma_2 - sigma_1) t)``)
    and the ``g^2`` term (relative size ~ the amplitude) have died out.  With
    the defaults both are below 1e-8, and the measured rate matches the eigen
    solver's to ~1e-9.  ``evolve_kwargs`` go to :func:`evolve` (``rtol``,
    ``method``, ...).

    Raises
    ------
    ValueError
        If the layer does not decay by ``10^decades`` before ``t_max`` (H above H_stop).
    """
    decades = check.in_range("decades", decades, 1.0, 14.0)
    fit_decades = check.in_range("fit_decades", fit_decades, 0.5, decades)
    sd = semi_discretise(problem, mesh, n=n)
    a0 = float(np.max(np.abs(sd.collocation_values(initial))))
    evo = evolve(problem, initial, t_max, mu=mu, discretisation=sd, stop_below=a0 * 10.0**-decades,
                 **evolve_kwargs)  # type: ignore[arg-type]
    if evo.stop_reason != "amplitude":
        raise ValueError(f"the layer did not decay by 10^{decades:g} before t_max = {t_max:g}: is H below H_stop?")
    level = evo.amplitude[0] * 10.0 ** (fit_decades - decades)
    t_start = float(evo.t[np.argmax(evo.amplitude <= level)])
    return _rate_check(evo, evo.log_slope(t_start), problem)


def steady_branch_state(problem: FluidityProblem, tol: float = 1e-11) -> SteadyState:
    """The flowing steady state of ``problem`` by continuation in H from H_stop."""
    return incline_branch(problem, problem.H, tol=tol).points[-1].state


def growth_from_rest(
    problem: FluidityProblem,
    *,
    mu: float = 1.0,
    epsilon: float = 1e-14,
    linear_limit: float = 1e-7,
    settle: float = 100.0,
    steady_tol: float | None = None,
    t_max: float = 1e6,
    **kwargs: object,
) -> OnsetCheck:
    """Above H_stop a small perturbation of ``g = 0`` grows at ``sigma`` and saturates.

    The perturbation is ``epsilon`` times the Bagnold fluidity (a generic shape,
    not the eigenfunction).  The growth rate is the log slope while
    ``100 epsilon g_s < max |g| < linear_limit g_s`` (``g_s`` the Bagnold
    scale ``(a/b) sqrt(H + z_top)``): after the higher modes have decayed by
    ``~100`` relative to the growing one, and before the ``g^2`` term matters.
    The evolution then runs until steady (``steady_tol``) and is compared with
    the continuation's flowing state.
    """
    epsilon = check.in_range("epsilon", epsilon, 1e-300, 1e-3)
    g_loc = bagnold_fluidity(problem)
    scale = float(g_loc(np.array([problem.H]))[0])
    steady_tol = default_steady_tol(problem) if steady_tol is None else steady_tol
    evo = evolve(problem, lambda z: epsilon * g_loc(z), t_max, mu=mu, steady_tol=steady_tol,
                 **kwargs)  # type: ignore[arg-type]
    if evo.stop_reason != "steady":
        raise ValueError(f"no steady state reached before t_max = {t_max:g}: is H above H_stop?")
    amp = evo.amplitude
    i0 = int(np.argmax(amp >= settle * epsilon * scale))
    i1 = int(np.argmax(amp >= linear_limit * scale))
    fit = log_slope(evo.t, amp, float(evo.t[i0]), float(evo.t[i1]))
    growth = _rate_check(evo, fit, problem)
    st = steady_branch_state(problem)
    g_ref = st(evo.z)
    err = float(np.max(np.abs(evo.g_final - g_ref)) / np.max(np.abs(g_ref)))
    vs = mu * st.integral(st.g)
    return OnsetCheck(growth, st, err, float(vs))


def relax_to_steady(
    problem: FluidityProblem,
    initial: Initial = "bagnold",
    *,
    mu: float = 1.0,
    steady_tol: float | None = None,
    t_max: float = 1e6,
    steady: SteadyState | None = None,
    **kwargs: object,
) -> Relaxation:
    """The paper's route: evolve from the Bagnold profile until steady, compare with continuation.

    Parameters
    ----------
    steady : SteadyState, optional
        The continuation solution if already known (else :func:`steady_branch_state`).
    kwargs
        Passed to :func:`evolve` (e.g. ``mesh=steady.mesh``, ``n``, ``rtol``).
    """
    steady_tol = default_steady_tol(problem) if steady_tol is None else steady_tol
    evo = evolve(problem, initial, t_max, mu=mu, steady_tol=steady_tol, **kwargs)  # type: ignore[arg-type]
    if evo.stop_reason != "steady":
        raise ValueError(f"no steady state reached before t_max = {t_max:g}")
    st = steady if steady is not None else steady_branch_state(problem)
    g_ref = st(evo.z)
    dev = np.max(np.abs(evo.g - g_ref[None, :]), axis=1)
    err = float(dev[-1] / np.max(np.abs(g_ref)))
    # late-time approach: the last half of the decades travelled by the deviation
    lg = np.log10(np.maximum(dev, 1e-300))
    mid = 0.5 * (lg[0] + lg[-1]) if lg[0] > lg[-1] else lg[-1]
    t_start = float(evo.t[np.argmax(lg <= mid)])
    # stop the fit before the deviation reaches the discretisation-noise floor
    floor = 1e3 * max(dev[-1], 1e-14 * float(np.max(np.abs(g_ref))))
    t_stop = float(evo.t[np.argmax(dev <= floor)]) if np.any(dev <= floor) else evo.t_final
    if t_stop <= t_start:
        t_stop = evo.t_final
    approach = log_slope(evo.t, dev, t_start, t_stop)
    sigma_f = spectrum(st.problem, st, modes=1).leading
    Fr_cont = st.froude_number(mu)
    return Relaxation(evo, st, evo.t_final, err, float(evo.Fr()[-1]), float(Fr_cont), approach, sigma_f)


# -- the paper's four transients at 24 deg (the transients figure and the main job) --------
@dataclass(frozen=True, repr=False, eq=False)
class Transients(Result):
    """The time-dependent checks of :mod:`ngf_spectral.solvers.dynamics` at theta = 24 deg (z_top = d/2).

    Attributes
    ----------
    stop : RateCheck
        H below H_stop, from the Bagnold profile: the layer stops.
    tilt : RateCheck
        A steady flowing layer tilted below its theta_stop: it stops.
    onset : OnsetCheck
        H above H_stop, a 1e-14 perturbation of g = 0 grows and saturates.
    relax : Relaxation
        The paper's route: from the Bagnold profile to the steady state.
    labels : dict
    """

    stop: RateCheck
    tilt: RateCheck
    onset: OnsetCheck
    relax: Relaxation
    labels: dict[str, str] = field(default_factory=dict)

    def _parts(self) -> tuple[Any, ...]:
        return (self.stop, self.tilt, self.onset, self.relax)

    def _derive_report(self) -> dict[str, Any]:
        return {"N": max(p.N for p in self._parts()),
                "converged": all(p.converged for p in self._parts()),
                "message": "four transients: stop, tilt, onset, relaxation",
                "error_estimate": max(p.error_estimate for p in self._parts())}


def transient_checks(theta_deg: float = 24.0, *, H_stop_case: float = 2.0, H_tilt: float = 4.0,
                     theta_tilt: float = 21.5, H_onset: float = 4.0, H_relax: float = 10.7,
                     z_top: float = 0.5, n: int = 24, material: Material = GLASS_BEADS) -> Transients:
    """Run the four transients (a few seconds)."""
    jop = JopRheology(material)
    mu = math.tan(math.radians(theta_deg))
    mu_t = math.tan(math.radians(theta_tilt))
    p_stop = incline_problem(jop, theta_deg, H_stop_case, z_top=z_top)
    stop = decay_to_rest(p_stop, mu=mu, n=n)
    flowing = solve_incline(material, theta_deg, H_tilt, z_top=z_top)
    assert flowing.state is not None
    p_tilt = incline_problem(jop, theta_tilt, H_tilt, z_top=z_top)
    tilt = decay_to_rest(p_tilt, flowing.state, mu=mu_t, n=n)
    onset = growth_from_rest(incline_problem(jop, theta_deg, H_onset, z_top=z_top), mu=mu, n=n)
    relax = relax_to_steady(incline_problem(jop, theta_deg, H_relax, z_top=z_top), mu=mu, n=n)
    hs = float(jop.hstop(theta_deg))
    labels = {
        "stop": f"H = {H_stop_case:g} d < H_stop = {hs:.3g} d at {theta_deg:g}° (from Bagnold)",
        "tilt": f"H = {H_tilt:g} d flowing at {theta_deg:g}°, tilted to {theta_tilt:g}° "
                f"(H_stop = {float(jop.hstop(theta_tilt)):.3g} d)",
        "onset": f"H = {H_onset:g} d > H_stop at {theta_deg:g}°, g(z, 0) = 1e-14 g_Bagnold(z)",
        "relax": f"H = {H_relax:g} d at {theta_deg:g}° from the Bagnold profile",
    }
    return Transients(stop, tilt, onset, relax, labels)
