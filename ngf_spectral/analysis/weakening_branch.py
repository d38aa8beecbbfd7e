"""The flowing branch of a velocity-weakening layer, by construction (issue 20).

A velocity-weakening law (:mod:`ngf_spectral.model.velocity_weakening`) gives, at
one angle, an S-shaped branch of steady states in H: the stable upper branch of
thick layers comes down to a fold at H_stop and returns, unstable, to rest at
H_start (subcritical onset), or -- for wide bumps -- the branch leaves rest
forwards at H_start (supercritical, H_stop = H_start).  Newton from a guessed
profile finds such a state only sometimes, and a failed guess says nothing about
whether the state exists.  Here every state is *followed* from one that is known:

1. **the tall-layer state** (:func:`tall_layer_state`): Jop's flowing state
   (``delta_mu = 0``, found robustly from its own predictor) at a thick layer,
   continued by pseudo-arclength (:func:`ngf_spectral.solvers.fold.trace_branch`)
   in the homotopy ``mu_loc = Jop - t alpha x/(1 + x)^2``, ``t: 0 -> 1``.  The
   homotopy only deepens the dip, so the Maxwell angle (the thick-layer stopping
   angle) rises with ``t`` and a thick layer above the final law's ``theta_M``
   flows along the whole path.  Below ``theta_1`` (where Jop's law has no flow)
   the homotopy is done at an angle above ``theta_1`` and then continued in the
   angle at ``t = 1``; a turn of that leg means the layer was not thick enough,
   and ``H`` is doubled.
2. **the branch** (:func:`weakening_branch`): from that state, pseudo-arclength
   in ``H`` down through the fold and back along the lower branch until it
   meets rest (near H_start) or returns above the starting thickness.  Every
   point carries the leading growth rate of its linearisation (Sec. 5 of the
   design notes), so each state read off it comes with its stability.
3. **the states at one H** (:func:`weakening_states`): every crossing of the
   branch with that H, refined by Newton at fixed H from the interpolated point;
   above the branch's top, the tall-layer state at H itself.

A construction that fails raises :class:`ngf_spectral.errors.ConvergenceError`
with the reason: a failed construction is *unknown*, never "no flow".  Everything
is solved in the scaled form (:func:`canonical_scale`, g of order one) and
returned in the user's units.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ngf_spectral.analysis.hstop import stopping_height
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.errors import ConvergenceError, NgfError
from ngf_spectral.model.problem import FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology, VelocityWeakeningTerm
from ngf_spectral.results import Result
from ngf_spectral.solvers.bvp import (
    SteadyState,
    initial_state,
    rescaled_state,
    resolution,
    solve_from,
)
from ngf_spectral.solvers.continuation import LeadingGrowthRate, solve_direct
from ngf_spectral.solvers.eigen import spectrum
from ngf_spectral.solvers.fold import BranchTrace, TracePoint, trace_branch
from ngf_spectral.spectral.collocation import Mesh

__all__ = ["WeakeningBranch", "BranchState", "canonical_scale", "tall_layer_state", "weakening_branch",
           "weakening_states", "H_MAX"]

#: The thickest layer the construction starts from (d).
H_MAX = 2000.0
#: The default starting thickness in units of H_start (and at least _H_TOP_MIN d).
_H_TOP_FACTOR = 3.0
_H_TOP_MIN = 20.0
#: How often a trace that left the branch away from rest is retried at a quarter of the step.
_JUMP_RETRIES = 4
Family = Callable[[float], FluidityProblem]


def canonical_scale(rheology: VelocityWeakeningRheology) -> tuple[VelocityWeakeningRheology, float]:
    """``(same law with glass beads' b and phi, c)``: a flowing state of ``rheology`` is ``c`` times its.

    ``b`` and ``phi`` enter the steady problem only through ``I = c_I g/s`` measured in units of
    ``I0 = Delta mu/b``, i.e. through ``g b/sqrt(phi)`` (the law depends on ``I/I0`` only, and
    ``K (I0 + I) = Delta mu (1 + I/I0)/(A^2 (mu2 - mu))``): H_start, H_stop, the growth rates and
    the fold's null vector are independent of them exactly, and ``g`` scales with
    ``sqrt(phi)/b``.  The branch and the fold are therefore solved at glass beads' ``b, phi``
    (g of order one): at ``phi = 1e-100`` (g ~ 1e-50) the extended systems had condition
    numbers ~1e100 and at ``1e-300`` the trivial-state test failed.
    """
    m = rheology.material
    if m.b == GLASS_BEADS.b and m.phi == GLASS_BEADS.phi:
        return rheology, 1.0
    canon = VelocityWeakeningRheology(m.replace(b=GLASS_BEADS.b, phi=GLASS_BEADS.phi), rheology.delta_mu,
                                      rheology.width)
    c = (GLASS_BEADS.b / math.sqrt(GLASS_BEADS.phi)) * (math.sqrt(m.phi) / m.b)
    return canon, c


def _landed(family: Family, trace: BranchTrace, target: float, tol: float) -> SteadyState:
    """The state at parameter ``target`` by Newton from the trace's two points around it."""
    pts = trace.points
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if (a.H - target) * (b.H - target) <= 0.0:
            mesh = b.mesh.with_problem(family(target))
            return solve_from(mesh, _between(a, b, target), tol=tol, max_n=384)
    raise ConvergenceError(f"the continuation did not reach the parameter {target:.6g} ({trace.message})")


def _layer_problem(rheology: VelocityWeakeningRheology | JopRheology, theta_deg: float, H_over_d: float, *,
                    z_top: float, surface: str | RobinBC, base: str | RobinBC) -> FluidityProblem:
    """The layer's problem through the one Incline spec (:class:`ngf_spectral.analysis.spec.Incline`)."""
    return Incline(rheology, z_top, parse_bc(surface), parse_bc(base)).problem(theta_deg, H_over_d)


def _remeshed_trace(family: Family, state: SteadyState, p0: float, direction: float,
                    stop: Callable[[float, np.ndarray], str | None], *, ds: float = 0.02, ds_max: float = 0.04,
                    max_points: int = 600, g_scale: float | None = None,
                    leaves_at_rest: Callable[[TracePoint, TracePoint], bool] | None = None) -> BranchTrace:
    """:func:`ngf_spectral.solvers.fold.trace_branch` with a new mesh whenever a point is under-resolved.

    The trace keeps one mesh; a branch whose base layer sharpens (a thinner layer, a deeper dip)
    outruns it.  Here the trace stops at the first point whose tail exceeds 1e-9, that point is
    re-solved on an adapted mesh (:func:`ngf_spectral.solvers.bvp.solve_from`), and the trace goes
    on from it in the same direction; the pieces are joined into one trace.

    ``leaves_at_rest(prev, last)`` (optional) judges a trace that left the flowing branch: after a
    fold the continuation takes a step that lands off the branch as its end, which is right where
    the branch crosses rest and wrong where a long step jumped to a sign-changing solution (delta_mu
    0.09665, 25.845 deg, z_top 0: from the fold at 1.28 d to 2.65 d, H_start 1.84 d).  Where it
    says no, the trace goes on from its last point at a quarter of the last step, up to
    :data:`_JUMP_RETRIES` times; then it ends as not converged ("jumped off the branch").
    """
    points: list[TracePoint] = []
    turning: list[int] = []
    mesh, u, p, sign = state.mesh, state.u, p0, direction
    reason, worst, retries = "max_steps", 0.0, 0
    gs = g_scale if g_scale is not None else float(np.max(np.abs(state.g)))
    for _ in range(12 + _JUMP_RETRIES):
        def seg_stop(q: float, g: np.ndarray, seg_mesh: Mesh = mesh) -> str | None:
            why = stop(q, g)
            if why is not None:
                return why
            m = seg_mesh.with_problem(family(q))
            tail = resolution(m, m.join(g, np.zeros_like(g)), 1e-9)[1]
            return "remesh" if tail > 1e-9 else None

        tr = trace_branch(family, mesh, u, p, sign, stop=seg_stop, ds=ds, ds_max=ds_max,
                          max_steps=max(max_points - len(points), 1),
                          g_scale=g_scale)
        offset = len(points) - (1 if points else 0)
        turning += [offset + i for i in tr.turning_points if offset + i not in turning]
        if points:
            # a turn exactly at the joint: the new piece's direction differs from the old one's
            if len(points) >= 2 and len(tr.points) >= 2 and (
                    (points[-1].H - points[-2].H) * (tr.points[1].H - tr.points[0].H) < 0):
                turning.append(len(points) - 1)
        points += tr.points[1:] if points else tr.points
        worst = max(worst, tr.error_estimate)
        reason = tr.stop_reason
        jumped = (leaves_at_rest is not None and reason.startswith("left the flowing branch")
                  and len(points) >= 2 and not leaves_at_rest(points[-2], points[-1]))
        if jumped:
            retries += 1
            if retries > _JUMP_RETRIES:
                reason = (f"jumped off the branch after H = {points[-1].H:.6g}, away from rest also at "
                          f"{4.0**-_JUMP_RETRIES:g} of the step ({reason})")
                break
        elif reason != "remesh" or len(tr.points) < 2:
            break
        last, prev = points[-1], points[-2]
        step = math.hypot((last.H - prev.H) / max(abs(last.H), 1e-300),
                          (float(np.max(last.g)) - float(np.max(prev.g))) / gs)
        sign = 1.0 if last.H > prev.H else -1.0
        if jumped:
            # on from the last good point, shorter (its own mesh: it is a converged state on it)
            mesh, u, p = last.mesh, last.u, last.H
            ds = max(0.25 * step, 1e-5) if len(tr.points) >= 2 else 0.25 * ds
            continue
        try:
            st = solve_from(last.mesh, last.u, tol=1e-11, max_n=384)
        except ConvergenceError as e:
            reason = f"re-meshing failed at {last.H:.6g}: {e}"
            break
        points[-1] = dataclasses.replace(last, u=st.u, mesh=st.mesh)
        mesh, u, p = st.mesh, st.u, last.H
        ds = max(abs(last.H - prev.H) / max(abs(last.H), 1e-300), 1e-4)
    else:
        reason = "too many re-meshings"
    if reason == "remesh":
        reason = "max_steps"
    done = reason != "max_steps" and not reason.startswith(("step fell", "re-meshing", "too many", "jumped"))
    return BranchTrace(points, sorted(turning), reason, N=max(pt.mesh.N for pt in points), converged=done,
                       message=reason, error_estimate=worst)


def _homotopy(problem: FluidityProblem) -> Family:
    """``p -> problem`` with the bump scaled by ``p - 1`` (p = 1: Jop's law, p = 2: the law itself)."""
    term = problem.local
    assert isinstance(term, VelocityWeakeningTerm)
    return lambda p: dataclasses.replace(problem, local=dataclasses.replace(term, alpha=term.alpha * (p - 1.0)))


def _between(a: TracePoint, b: TracePoint, target: float) -> np.ndarray:
    """The state linearly interpolated between two trace points at parameter ``target``, on b's mesh."""
    ua = a.u if a.mesh.N == b.mesh.N and a.u.size == b.u.size else a.mesh.transfer(a.u, b.mesh)
    w = (target - a.H) / (b.H - a.H) if b.H != a.H else 0.0
    return ua + w * (b.u - ua)


def _jop_start_angle(rh: VelocityWeakeningRheology, theta: float, H: float, surface: RobinBC,
                     base: RobinBC) -> float:
    """An angle at which Jop's law flows at H (H_start <= H/3): ``theta`` itself if it does."""
    def hs(t: float) -> float:
        return stopping_height(rh, t, surface=surface, base=base).hstop_over_d

    t1, t2 = rh.theta_range_deg
    # a wide bump rises from mu_s before it dips: above its hump the thick layer's only
    # homogeneous state is the upper one, which the homotopy from Jop's then follows
    t_hump = math.degrees(math.atan(_hump(rh)))
    floor = t_hump + 0.02 * (t2 - t_hump) if t_hump > t1 else t1
    if theta > floor and hs(theta) <= H / _H_TOP_FACTOR:
        return theta
    lo, hi = max(theta, floor), floor + 0.9 * (t2 - floor)
    if hs(hi) > H / _H_TOP_FACTOR:
        return hi
    for _ in range(60):  # H_start falls with the angle: bisect for H_start = H/3
        mid = 0.5 * (lo + hi)
        if hs(mid) > H / _H_TOP_FACTOR:
            lo = mid
        else:
            hi = mid
    return hi


def _hump(rh: VelocityWeakeningRheology) -> float:
    """The largest ``mu_loc`` before its minimum (``mu_s`` unless the bump is wide)."""
    grid = rh.I_m * np.linspace(0.0, 1.0, 513)
    return float(np.max(np.asarray(rh.mu_loc(grid))))


def tall_layer_state(rheology: VelocityWeakeningRheology, theta_deg: float, H_over_d: float, *,
                     z_top: float = 0.5, surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                     tol: float = 1e-10) -> SteadyState:
    """The upper-branch state at a thick layer, continued from Jop's (module notes, step 1).

    Solved as given (call it on :func:`canonical_scale`'s law).  Raises ConvergenceError when
    the homotopy does not reach the law (the reason says where it stopped).
    """
    rh, H, sb, bb = rheology, H_over_d, parse_bc(surface), parse_bc(base)
    theta_a = _jop_start_angle(rh, theta_deg, H, sb, bb)
    jop = JopRheology(rh.material)
    jp = _layer_problem(jop, theta_a, H, z_top=z_top, surface=sb, base=bb)
    hs = stopping_height(jop, theta_a, surface=sb, base=bb).hstop_over_d
    try:
        # Jop's flowing state as solve_incline finds it: Newton from the leading-order predictor
        # at unit scale (b = a), rescaled (this module sits above incline.py's users, not on it)
        unit = dataclasses.replace(jp, b=jp.a)
        jop_state = rescaled_state(solve_direct(unit.with_H, hs, H, tol=tol), jp)
    except (ValueError, NgfError) as e:
        raise ConvergenceError(f"no Jop flowing state to start from at theta = {theta_a:.6g} deg, "
                               f"H = {H:.6g} d: {e}") from e
    problem = _layer_problem(rh, theta_a, H, z_top=z_top, surface=sb, base=bb)
    family = _homotopy(problem)
    mesh = jop_state.mesh.with_problem(family(1.0))
    start = solve_from(mesh, initial_state(mesh, jop_state), tol=tol, max_n=384)
    tr = _remeshed_trace(family, start, 1.0, 1.0, lambda p, g: "reached" if p >= 2.0 else None,
                         ds=0.05, ds_max=0.2)
    if tr.stop_reason != "reached":
        raise ConvergenceError(f"the homotopy from Jop's law stopped at t = {tr.H[-1] - 1.0:.3g} "
                               f"(theta = {theta_a:.6g} deg, H = {H:.6g} d): {tr.message}")
    state = _landed(family, tr, 2.0, tol)
    if theta_a == theta_deg:
        return state
    # below theta_1: continue in the angle at the full law, down to theta_deg
    def in_angle(t: float) -> FluidityProblem:
        return _layer_problem(rh, t, H, z_top=z_top, surface=sb, base=bb)

    state = dataclasses.replace(state, mesh=state.mesh.with_problem(in_angle(theta_a)))
    tr = _remeshed_trace(in_angle, state, theta_a, -1.0, lambda t, g: "reached" if t <= theta_deg else None,
                         ds=0.05, ds_max=0.2)
    if tr.stop_reason != "reached":
        raise ConvergenceError(f"the thick layer H = {H:.6g} d stopped flowing on the way down to "
                               f"theta = {theta_deg:g} deg (at {tr.H[-1]:.6g} deg): {tr.message}",
                               suggestion="a thicker layer")
    return _landed(in_angle, tr, theta_deg, tol)


@dataclass(frozen=True, repr=False, eq=False)
class WeakeningBranch(Result):
    """The flowing branch at one angle (module notes, step 2), in the user's units.

    Headline quantity: the branch's states; ``error_estimate`` is the largest relative error
    of their ``g`` (the trace's).  ``trace.points`` run from ``H_top`` (upper branch, stable)
    down through the fold; ``reaches_rest`` says the trace ended at the bifurcation from rest
    (near ``hstart_over_d``), ``returned`` that it came back above ``H_top`` (no H_start, the
    lower branch of a layer below theta_1).
    """

    theta_deg: float
    H_top: float
    hstart_over_d: float
    trace: BranchTrace = field(repr=False)
    reaches_rest: bool
    returned: bool
    onset_trace: BranchTrace | None = field(default=None, repr=False)

    @property
    def traces(self) -> list[BranchTrace]:
        """The branch from the tall layer, and (when it is another branch) the one from onset."""
        return [self.trace] + ([self.onset_trace] if self.onset_trace is not None else [])

    @property
    def H(self) -> np.ndarray:
        return self.trace.H

    @property
    def sigma(self) -> np.ndarray:
        return self.trace.sigma


def _default_top(hstart: float) -> float:
    """Where the trace starts: ``3 H_start`` (a thick layer on the scale of the fold), 20 d below theta_1."""
    return _H_TOP_FACTOR * hstart if math.isfinite(hstart) else _H_TOP_MIN


@lru_cache(maxsize=64)
def _branch_cached(rh: VelocityWeakeningRheology, theta: float, z_top: float, surface: RobinBC, base: RobinBC,
                   ds_max: float, H_top: float | None) -> WeakeningBranch:
    hs = stopping_height(rh, theta, surface=surface, base=base).hstop_over_d
    H0 = _default_top(hs) if H_top is None else H_top
    reasons = []
    while True:
        try:
            start = tall_layer_state(rh, theta, H0, z_top=z_top, surface=surface, base=base)
            break
        except ConvergenceError as e:
            reasons.append(f"H = {H0:g} d: {e}")
            if H0 * 2.0 > H_MAX or H_top is not None:
                raise ConvergenceError("no thick-layer state could be constructed; " + "; ".join(reasons)) from e
            H0 *= 2.0
    family = start.problem.with_H

    def stop(H: float, g: np.ndarray) -> str | None:
        return "returned above H_top" if H > 1.01 * H0 else None

    def at_rest(prev: TracePoint, last: TracePoint) -> bool:
        return _approaches_rest(prev, last, hs)

    tr = _remeshed_trace(family, start, H0, -1.0, stop, ds_max=ds_max, leaves_at_rest=at_rest)
    returned = tr.stop_reason == "returned above H_top"
    # met rest only where its last points approach it (H <= 1.2 H_start alone let a trace that
    # jumped off at the fold pass: its lower branch was missing)
    # A collapsed step counts too where the last points approach rest: there the branch crosses the
    # rest state (a bifurcation, where continuation's steps shrink); the deep fuzz's delta_mu 0.1079,
    # 25.154 deg, width 20, z_top 0 came back down to rest from above H_start after a second fold and
    # stalled 1e-5 H_start from it, max g 2e-5, its last two points in the ratio 0.50 (H) and 0.50 (g).
    rest = (tr.stop_reason.startswith(("left the flowing branch", "step fell below ds_min")) and len(tr.points) >= 2
            and _approaches_rest(tr.points[-2], tr.points[-1], hs))
    # one fold and an unstable branch after it: every stable state is on the traced part even if
    # the lower branch's far end was lost (below theta_1 it runs back up to thick layers)
    # (asked only when needed: the last point's growth rate is a dense eigen-solve, ~0.2 s at the
    # width-20 branch's 462 unknowns)
    ok = returned or rest or (bool(tr.turning_points) and tr.points[-1].sigma > 0.0)
    why = f"branch traced from H_top = {H0:g} d to " + ("rest near H_start" if rest else tr.message)
    if ok and not (returned or rest):
        why += " (after the fold, on the unstable lower branch: every stable state is on the traced part)"
    onset = None
    if ok and math.isfinite(hs):
        # the branch that leaves rest at H_start is traced too: where the tall layer's branch does
        # not come down to rest it is another one (a wide bump's supercritical onset), and even
        # where it does, a wide bump's onset branch may fold on its own (the deep fuzz: width 20,
        # delta_mu 0.19, 24 deg had a flow at H_start on it).  Needed only where the tall layer's
        # branch missed rest; elsewhere a failure to start it is noted, not fatal.
        try:
            first, direction = _onset_start(rh, theta, hs, z_top, surface, base)
            # (the trace's end lies a step short of rest: between it and rest the state is read
            # off the approach to rest, as weakening_states reads it)
            joined = _carries([*tr.points, _rest_point(tr.points[-1], hs)], family, first) if rest else None
            if joined is not None:
                # the onset branch passes through a state of the tall layer's: it is that branch
                # (one solution curve through a regular point), traced again backwards it added
                # no state and cost more than the tall layer's trace itself (issue 23)
                why += (f"; the branch from onset at H_start = {hs:.6g} d is this one (its state at "
                        f"H = {first.problem.H:.6g} d lies on it to {joined:.1g})")
            else:
                onset = _onset_trace(first, direction, hs, H0, ds_max, float(np.max(start.g)))
                why += f"; the branch from onset at H_start = {hs:.6g} d: {onset.message}"
                ok = onset.converged or rest
        except ConvergenceError as e:
            ok = rest
            why = f"{why}; the branch from onset at H_start could not be started: {e}"
    return WeakeningBranch(theta, H0, hs, tr, rest, returned, onset, N=max(tr.N, onset.N if onset else 0),
                           converged=ok, message=why if ok else f"incomplete: {why}",
                           error_estimate=max(tr.error_estimate, onset.error_estimate if onset else 0.0))


#: How far from H_start (relative) and from the linear approach to rest (relative, in the ratio
#: below) a trace's last two points may lie and still count as meeting rest.  Measured over the
#: fuzz's ranges (40 random layers): the traces that met rest ended within 0.034 H_start with the
#: ratio within 0.32 of 1; the five that had jumped ended 0.69-0.83 H_start away, ratio off by 0.44-0.63.
_REST_H_TOL, _REST_LINEAR_TOL = 0.05, 0.5


def _approaches_rest(prev: TracePoint, last: TracePoint, hs: float) -> bool:
    """Whether the trace's last two points lie on the branch's approach to rest at ``hs``.

    Near the bifurcation from rest the flowing state is ``g ~ c (H_start - H) phi`` (the weakly
    nonlinear state of :func:`_onset_trace`): the last point must lie within ``_REST_H_TOL H_start``
    of H_start, on the same side as the one before and nearer, with ``max g`` shrinking in the ratio
    of the two distances to within ``_REST_LINEAR_TOL``.
    """
    if not math.isfinite(hs) or prev.H == hs:
        return False
    r_H = (hs - last.H) / (hs - prev.H)
    r_g = float(np.max(last.g)) / float(np.max(prev.g))
    return 0.0 < r_H < 1.0 and abs(r_g / r_H - 1.0) <= _REST_LINEAR_TOL and abs(hs - last.H) <= _REST_H_TOL * hs


def _onset_start(rh: VelocityWeakeningRheology, theta: float, hs: float, z_top: float, surface: RobinBC,
                 base: RobinBC) -> tuple[SteadyState, float]:
    """The state on the branch that leaves rest at H_start, 1% from it, from the weakly nonlinear
    state ``c phi``, and the direction of H in which the branch leaves rest there.

    ``phi`` is the critical mode (max 1) and ``c = -lambda_1 int phi^2 / int f2 phi^3`` the
    steady equation projected on it, with ``f2 = (1/2) f_gg(0, s) = K c_I h'(0)/s`` of this law
    (the normal form of :mod:`ngf_spectral.analysis.hysteresis`); ``c > 0`` on the side of
    H_start where the branch lies (above it for a supercritical onset, ``h'(0) < 0``).
    """
    m = rh.material
    mu = math.tan(math.radians(theta))
    K = m.b / (m.A**2 * (m.mu2 - mu))
    c_I = mu / math.sqrt(m.phi * math.cos(math.radians(theta)))
    f2 = K * c_I * (mu - m.mu2 + rh.alpha * m.I0 / rh.I_w)
    H = hs * (1.0 + 1e-2) if f2 < 0 else hs * (1.0 - 1e-2)
    problem = _layer_problem(rh, theta, H, z_top=z_top, surface=surface, base=base)
    sp = spectrum(problem, modes=1)
    mesh = sp.mesh
    phi = np.asarray(sp.eigenfunctions[:, 0]).real  # at mesh's nodes (sp.z)
    phi = phi / phi[int(np.argmax(np.abs(phi)))]
    lam = sp.leading / problem.kappa
    amp = -lam * float(mesh.quadrature_weights @ (phi * phi)) / (f2 * mesh.integrate_rsq(phi**3))
    if not amp > 0:
        raise ConvergenceError(f"the weakly nonlinear amplitude at H = {H:.6g} d is {amp:.3g}, not > 0")
    u = initial_state(mesh, lambda z: amp * mesh.evaluate(phi, z))
    return solve_from(mesh, u, tol=1e-11, max_n=384), 1.0 if f2 < 0 else -1.0


#: How close (in max |g|, relative) the onset state and a state of the tall layer's trace at the
#: same H must be to be one state.  Both are solved to 1e-11 (on their own meshes); measured: they
#: agree to <= 2e-12 where the traces coincide, and a different state at the same H differs in
#: max g by O(1) relative (the onset state is 1% from rest, g ~ 1e-2 of the tall layer's).
_SAME_STATE = 1e-8


def _carries(pts: list[TracePoint], family: Family, state: SteadyState) -> float | None:
    """The relative distance (max |g|) of ``state`` to the traced state at the same H, refined by
    Newton between the two points around it (the crossings nearest the trace's end first), where
    it is within :data:`_SAME_STATE`; None if no crossing of the points is that state."""
    H = state.problem.H
    g = state.g
    scale = float(np.max(np.abs(g)))
    for a, b in reversed(list(zip(pts[:-1], pts[1:], strict=True))):
        if not (a.H - H) * (b.H - H) <= 0.0 or a.H == b.H:
            continue
        found = _refined_at(family, a, b, H, 1e-11)
        if found is None:
            continue
        # (at the state's depths: the two meshes may map y to z differently)
        distance = float(np.max(np.abs(found.mesh.evaluate(found.g, state.mesh.z) - g))) / scale
        if distance <= _SAME_STATE:
            return distance
    return None


def _onset_trace(start: SteadyState, direction: float, hs: float, H_top: float, ds_max: float,
                 g_scale: float) -> BranchTrace:
    """The branch that leaves rest at H_start, traced from :func:`_onset_start`'s state."""
    top = max(H_top, 2.0 * hs)

    def stop(h: float, g: np.ndarray) -> str | None:
        return "reached H_top" if h > top else None

    # steps measured against the flowing states' scale (the tall layer's), not the tiny onset amplitude
    tr = _remeshed_trace(start.problem.with_H, start, start.problem.H, direction, stop, ds_max=ds_max,
                         g_scale=g_scale)
    done = tr.stop_reason == "reached H_top" or (bool(tr.turning_points) and tr.points[-1].sigma > 0.0)
    return dataclasses.replace(tr, converged=done,
                               message=("traced to " if done else "incomplete: ") + tr.message)


def _key(rh: VelocityWeakeningRheology) -> VelocityWeakeningRheology:
    """A hashable stand-in with the law's identity (rheology objects hash by identity)."""
    return _canonical_cached(rh.material, rh.delta_mu, rh.width)


@lru_cache(maxsize=64)
def _canonical_cached(material: object, delta_mu: float, width: float) -> VelocityWeakeningRheology:
    return VelocityWeakeningRheology(material, delta_mu, width)  # type: ignore[arg-type]


def _user_trace(tr: BranchTrace, c: float, family: Family) -> BranchTrace:
    if c == 1.0:
        return tr
    points = [dataclasses.replace(p, u=p.u * c, mesh=p.mesh.with_problem(family(p.H))) for p in tr.points]
    return dataclasses.replace(tr, points=points)


def _check(rheology: object) -> VelocityWeakeningRheology:
    if not isinstance(rheology, VelocityWeakeningRheology) or rheology.delta_mu == 0.0:
        raise ValueError(f"rheology must be a VelocityWeakeningRheology with delta_mu > 0, got {rheology!r}")
    return rheology


def weakening_branch(rheology: VelocityWeakeningRheology, theta_deg: float, *, z_top: float = 0.5,
                     surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                     ds_max: float = 0.04, H_top: float | None = None, scaled: bool = False) -> WeakeningBranch:
    """The branch at ``theta_deg`` by construction (module notes); cached per law, angle and BCs.

    ``H_top`` is the thickness it starts from (default ``3 H_start``, or 20 d below theta_1,
    doubled until a thick-layer state is constructed).  ``scaled`` returns it in :func:`canonical_scale`'s units (what the fold solver works in).
    Raises ConvergenceError when no thick-layer state can be constructed up to H_MAX.
    """
    rh = _check(rheology)
    canon, c = canonical_scale(rh)
    br = _branch_cached(_key(canon), float(theta_deg), float(z_top), parse_bc(surface), parse_bc(base),
                        float(ds_max), None if H_top is None else float(H_top))
    if scaled or c == 1.0:
        return br
    family = _layer_problem(rh, theta_deg, 1.0, z_top=z_top, surface=surface, base=base).with_H
    return dataclasses.replace(br, trace=_user_trace(br.trace, c, family))


@dataclass(frozen=True)
class BranchState:
    """One steady flowing state at the asked H, read off the branch: the state and its leading
    growth rate (1/t0; < 0: stable) and which part of the branch it lies on."""

    state: SteadyState
    growth_rate: float
    part: str

    @property
    def stable(self) -> bool:
        return self.growth_rate < 0.0


def _user_state(st: SteadyState, c: float, problem: FluidityProblem) -> SteadyState:
    if c == 1.0:
        return st
    return dataclasses.replace(st, problem=problem, mesh=st.mesh.with_problem(problem), u=st.u * c)


#: The largest degree per piece :func:`_checked_by_refinement` goes to.
_CHECK_MAX_N = 768


def _checked_by_refinement(st: SteadyState, tol: float) -> SteadyState:
    """``st`` re-solved on meshes 1.5 times finer until two successive ones agree to ``tol``.

    :func:`ngf_spectral.solvers.bvp.solve_from` judges resolution by ``g``'s Chebyshev tail.  A
    lower-branch state near rest at ``z_top = 0`` has a local term that is sharp at the surface
    (``I = c_I g/sqrt(z)`` crosses the bump where ``sqrt(z) ~ c_I g/I_w``), and ``g``, two
    integrations smoother, hides it: at delta_mu 0.25, 24 deg, z_top 0, H = 0.97 H_start the tail
    was 5.4e-12 at N = 102 and g was wrong by 1.3e-7 (the shooting reference's and N = 300's
    value agree to 1e-14).  The difference between two resolutions is the measured error of the
    coarser one, so the coarser of the two that agree is returned, with that difference as its
    error estimate (returning the finer would carry a 1.5x larger mesh into every later
    question -- spectra, the wave pencils, whose dense eigen-solves cost ~3.4x more -- for
    digits the estimate does not claim).  Raises ConvergenceError past :data:`_CHECK_MAX_N`
    per piece.
    """
    while True:
        finer = st.mesh.refined(1.5)
        if max(p.n for p in finer.pieces) > _CHECK_MAX_N:
            raise ConvergenceError(f"the state at H = {st.problem.H:.6g} d is not resolved to tol = {tol:g} by "
                                   f"degree {_CHECK_MAX_N} per piece (two resolutions differ)")
        fine = solve_from(finer, st.mesh.transfer(st.u, finer), tol=tol, max_n=_CHECK_MAX_N)
        g_fine = fine.mesh.split(fine.u)[0]
        g_coarse = fine.mesh.split(st.mesh.transfer(st.u, fine.mesh))[0]
        change = float(np.max(np.abs(g_fine - g_coarse))) / float(np.max(np.abs(g_fine)))
        if change <= tol:
            return dataclasses.replace(st, error_estimate=max(st.error_estimate, change))
        st = fine


def _refined_at(family: Family, a: TracePoint, b: TracePoint, H: float, tol: float) -> SteadyState | None:
    guess = _between(a, b, H)
    mesh = b.mesh.with_problem(family(H))
    try:
        st = solve_from(mesh, guess, tol=tol, max_n=384)
    except ConvergenceError:
        return None
    g_guess = mesh.split(guess)[0]
    # the state must be the branch's (not a neighbouring branch Newton slid to)
    near = st.mesh.transfer(st.u, mesh) if st.mesh.N != mesh.N else st.u
    if float(np.max(np.abs(mesh.split(near)[0] - g_guess))) > 0.1 * float(np.max(np.abs(g_guess))):
        return None
    return st


def _retraced_at(family: Family, a: TracePoint, b: TracePoint, H: float, tol: float) -> SteadyState | None:
    """The crossing with H between two trace points too far apart to interpolate: the branch
    traced again from ``a`` in short steps until it passes H, then refined between the new pair."""
    if a.H == H:
        return None
    try:
        start = solve_from(a.mesh, a.u, tol=1e-11, max_n=384)
    except ConvergenceError:
        return None
    sign = 1.0 if b.H > a.H else -1.0
    tr = _remeshed_trace(family, start, a.H, sign, lambda q, g: "passed" if (q - H) * sign >= 0 else None,
                         ds=1e-3, ds_max=4e-3, max_points=400)
    if tr.stop_reason != "passed" or len(tr.points) < 2:
        return None
    return _refined_at(family, tr.points[-2], tr.points[-1], H, tol)


def _rest_point(near: TracePoint, hs: float) -> TracePoint:
    """The rest state ``g = 0`` at H_start as a point on ``near``'s mesh (where a trace meets rest)."""
    mesh = near.mesh.with_problem(near.mesh.problem.with_H(hs))
    zero = np.zeros_like(near.u)
    return TracePoint(hs, zero, mesh, LeadingGrowthRate(mesh, zero), 0)


def _closed_at_rest(br: WeakeningBranch, k: int) -> tuple[list[TracePoint], list[int]]:
    """The points of ``br.traces[k]`` (and its turning points) with the bifurcation from rest at
    H_start, ``g = 0``, added where the trace meets it: after the tall layer's last point when it
    reached rest, before the onset trace's first.  A trace's end lies a step short of rest (the step
    past it lands on the sign-changing side) and the onset trace starts 1% from H_start, so the
    states nearest rest lay on neither (delta_mu 0.107, 31.79 deg, z_top 0.25, width 2: the lower
    state at 0.995 H_start, Fr 5.4e-5, between the last point at 0.986 H_start and rest).  Between a
    point and rest the state is interpolated towards zero, the weakly nonlinear approach ``g ~
    (H_start - H)`` of :func:`_onset_trace`, and refined by Newton as every crossing is.
    """
    tr = br.traces[k]
    pts, turning = list(tr.points), list(tr.turning_points)
    if k == 0 and not br.reaches_rest:
        return pts, turning
    rest = _rest_point(pts[-1] if k == 0 else pts[0], br.hstart_over_d)
    if k == 0:
        return pts + [rest], turning
    return [rest] + pts, [i + 1 for i in turning]


def weakening_states(rheology: VelocityWeakeningRheology, theta_deg: float, H_over_d: float, *,
                     z_top: float = 0.5, surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet",
                     tol: float = 1e-10) -> list[BranchState]:
    """Every flowing steady state at ``H_over_d`` on the branch (module notes, step 3), thickest
    flow first, each with its stability; ``[]`` when the branch has none there.

    Above the branch's top only the upper (stable) state is returned, from
    :func:`tall_layer_state` at ``H_over_d``.  Raises ConvergenceError when the branch cannot be
    constructed, or a crossing of it cannot be refined: a state that may exist is not dropped.
    """
    rh = _check(rheology)
    canon, c = canonical_scale(rh)
    H = float(H_over_d)
    user = _layer_problem(rh, theta_deg, H, z_top=z_top, surface=surface, base=base)
    found = _states_cached(_key(canon), float(theta_deg), H, float(z_top), parse_bc(surface), parse_bc(base),
                           float(tol))
    return [BranchState(_user_state(s.state, c, user), s.growth_rate, s.part) for s in found]


@lru_cache(maxsize=64)
def _states_cached(canon: VelocityWeakeningRheology, theta_deg: float, H: float, z_top: float, sb: RobinBC,
                   bb: RobinBC, tol: float) -> tuple[BranchState, ...]:
    """:func:`weakening_states` in the scaled units, cached like the branch it is read off: the
    states' growth rates are dense eigen-solves (~0.1 s each at the lower branch's resolution),
    and a state is asked for again, e.g. by ``solve_incline`` after ``weakening_states``."""
    hs = stopping_height(canon, theta_deg, surface=sb, base=bb).hstop_over_d
    out: list[BranchState] = []
    if H >= _default_top(hs):
        st = _checked_by_refinement(tall_layer_state(canon, theta_deg, H, z_top=z_top, surface=sb, base=bb,
                                                     tol=tol), tol)
        out.append(BranchState(st, spectrum(st.problem, st, modes=1).leading, "upper"))
        return tuple(out)
    br = weakening_branch(canon, theta_deg, z_top=z_top, surface=sb, base=bb, scaled=True)
    if not br.converged:
        raise ConvergenceError(f"the flowing branch at theta = {theta_deg:g} deg is {br.message}")
    for k in range(len(br.traces)):
        pts, turning = _closed_at_rest(br, k)
        family = pts[0].mesh.problem.with_H
        turns = 0
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
            turns += i in turning
            # (a the rest state at H = H_start: the state there is rest itself)
            if not (a.H - H) * (b.H - H) <= 0.0 or b.H == H or (a.H == H and not a.u.any()):
                continue
            found = _refined_at(family, a, b, H, tol)
            if found is None:
                found = _retraced_at(family, a, b, H, tol)
            if found is None:
                raise ConvergenceError(f"the branch crosses H = {H:.6g} d between {a.H:.6g} and {b.H:.6g} d "
                                       "(on the trace) but Newton did not refine the state there")
            found = _checked_by_refinement(found, tol)
            mu = math.tan(math.radians(theta_deg))
            fr = found.froude_number(mu)
            if any(abs(o.state.froude_number(mu) - fr) <= 1e-8 * max(abs(fr), 1e-300) for o in out):
                continue  # the same state on the other trace (the onset branch is the tall layer's)
            sigma = spectrum(found.problem, found, modes=1).leading
            part = ("from onset" if k else "upper") if turns % 2 == 0 else "lower"
            out.append(BranchState(found, sigma, part))
    return tuple(out)
