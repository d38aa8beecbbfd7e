"""Linear stability: the spectrum of the linearised fluidity dynamics.

About a base state ``g0(z)`` the dynamics ``g_t = kappa (g_zz + a g - b
g^2/sqrt(z + z_top))`` (docs/design.md, section 1; Eq. 7 with Eq. 9) linearises to
the Sturm--Liouville problem ::

    sigma g = kappa [ g_zz - kx^2 g + q(z) g ],   q = a - 2 b g0 / sqrt(z + z_top),

with the problem's Robin conditions; ``kx`` is the wavenumber of a
perturbation along the slope.  For the dimensional problem ``kappa = A^2``
and ``sigma`` is in ``1/t0``, i.e. ``q kappa = k (I_loc - 2 mu g0 /
sqrt(phi cos theta (z + z_top)))``.

The eigenproblem is discretised by :mod:`ngf_spectral.spectral.collocation` (constraints
eliminated, so no spurious or infinite eigenvalues enter), solved at two
resolutions, and only eigenvalues that agree between them are returned.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from ngf_spectral import validation as check
from ngf_spectral.blas import blas_capped
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import FluidityProblem
from ngf_spectral.results import Result, relative_error
from ngf_spectral.solvers.bvp import SteadyState
from ngf_spectral.solvers.collocated import collocated
from ngf_spectral.solvers.static_layer import static_hstop
from ngf_spectral.spectral.collocation import Mesh, build_mesh

__all__ = ["Spectrum", "spectrum", "growth_rate", "hstop_general", "hstop_chebyshev", "mesh_eigenvalues",
           "leading_eigenvalue", "leading_static_eigenvalue"]

BaseState = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, repr=False, eq=False)
class Spectrum(Result):
    """Leading eigenvalues of the linearised dynamics, all resolved.

    Headline quantity: the growth rates ``sigma``.  A spectrum is returned only
    when every asked-for eigenvalue is resolved (``ConvergenceError`` otherwise).

    Attributes
    ----------
    growth_rates : ndarray
        Eigenvalues ``sigma``, sorted in decreasing order (units of
        ``1/t0`` for dimensional problems).
    eigenfunctions : ndarray
        Columns: the eigenfunctions at ``z``, normalised to max |g| = 1, with
        positive mean (or positive where largest when the mean vanishes).
    z : ndarray
        Depths of the nodes of ``mesh``.
    N : int
        Total polynomial degree of the finer of the two resolutions compared.
    error_estimate : ndarray
        Per eigenvalue, the relative error estimate ``|sigma_N - sigma_N'| / |sigma|``
        between the two resolutions (a value >= 1 means the sign of that ``sigma`` is
        not determined: a neutral mode).
    mesh : Mesh
    growth_rate_errors : ndarray
        The same estimates in absolute terms, ``|sigma_N - sigma_N'|`` (units of ``sigma``).
    question : mapping or None
        What was asked, when a caller above this layer says so (e.g.
        :func:`ngf_spectral.analysis.stability.growth_spectrum`: the incline's description, the
        angle, the thickness, the state, ``modes``, ``kx``, ``tol``): a record holding it can be
        recomputed.  None for a spectrum of a bare problem (its record holds the problem's
        numbers only).
    """

    growth_rates: np.ndarray
    eigenfunctions: np.ndarray
    z: np.ndarray
    mesh: Mesh
    growth_rate_errors: np.ndarray
    question: Mapping[str, Any] | None = None

    def _derive_report(self) -> dict[str, Any]:
        # converged: returned only when resolved
        return {"converged": True,
                "message": f"{self.growth_rates.size} eigenvalues resolved at N = {self.N}"}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The problem (and the question, when known), the growth rates with their errors, and the
        eigenfunctions as columns."""
        params: dict[str, Any] = {**self.mesh.problem.describe(), **(self.question or {})}
        # error_estimate as in Python: one relative estimate per rate (the largest is the report's)
        scalars = {"growth_rates": [float(s) for s in self.growth_rates], "N": self.N,
                   "error_estimate": [float(e) for e in self.error_estimate],
                   "growth_rate_errors": [float(e) for e in self.growth_rate_errors]}
        modes: dict[str, np.ndarray] = {"z": np.asarray(self.z)}
        for j in range(self.eigenfunctions.shape[1]):
            modes[f"eigenfunction_{j + 1}"] = self.eigenfunctions[:, j]
        return params, scalars, modes

    @property
    def leading(self) -> float:
        return float(self.growth_rates[0])

    def as_dict(self) -> dict[str, object]:
        """The scalar results of :meth:`record_parts` (the one record path)."""
        return dict(self.record_parts()[1])


def _problem_and_state(problem: Any, base_state: BaseState | None) -> tuple[FluidityProblem, BaseState | None]:
    """The problem and base state :func:`spectrum` linearises about, from what it was given."""
    if isinstance(problem, FluidityProblem):
        return problem, base_state
    state = problem if isinstance(problem, SteadyState) else getattr(problem, "state", problem)
    if isinstance(state, SteadyState):
        if base_state is not None:
            raise ValueError(f"base_state = {check.show(base_state)} conflicts with the state {type(problem).__name__} carries: "
                             "spectrum(flow) linearises about the flow's own state (leave base_state out)")
        return state.problem, state
    if state is None and hasattr(problem, "static_growth_rate"):
        raise ValueError(f"problem = {type(problem).__name__} at rest (H_over_d = {problem.H_over_d!r} <= H_stop = "
                         f"{problem.hstop_over_d!r}) carries no flowing state: the state at rest is g = 0, whose "
                         f"leading growth rate is static_growth_rate = {problem.static_growth_rate!r}; its "
                         "spectrum is spectrum(incline_problem(rheology, theta_deg, H_over_d))")
    raise ValueError(f"problem must be a FluidityProblem, a SteadyState or a flow carrying one, got {check.show(problem)}")


@blas_capped  # leading_eigenvalue, leading_static_eigenvalue and the fold's null vector call it directly
def mesh_eigenvalues(
    mesh: Mesh, g0: BaseState | None, kx: float, vectors: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """All finite eigenvalues ``sigma/kappa`` on one mesh (decreasing) and the eigenvectors ``[g; H w]``.

    No resolution check (:func:`spectrum` compares two meshes); for callers
    that choose the mesh themselves.  ``g0`` is the base state (None: ``g = 0``).
    """
    eq = collocated(mesh)
    # z_y q with q = df/dg at the base state (the static layer's a when g0 is None); z_y f_g is
    # finite on the sqrt map also at z = 0, where f_g alone is not
    if g0 is None:
        coef = eq.term.weighted_dg_at_rest(eq.points)
    else:
        coef = eq.term.weighted_dg(np.asarray(g0(mesh.z_t), dtype=float), eq.points)
    if kx != 0.0:
        coef = coef - (kx * kx) * mesh.zy_t
    rows = 2 * mesh.t.size
    L = eq.system_matrix(coef)[:rows]
    M = eq.mass_matrix[:rows]
    E = eq.elimination
    # the flux equation carries no sigma: the pencil has infinite eigenvalues,
    # one per flux unknown, which QZ returns as inf and we drop.
    if vectors:
        vals, vecs = sla.eig(L @ E, M @ E)
    else:
        vals, vecs = sla.eig(L @ E, M @ E, right=False), None
    finite = np.isfinite(vals)
    vals = vals[finite]
    order = np.argsort(-vals.real)
    if vecs is None:
        return vals[order], None
    return vals[order], E @ vecs[:, finite][:, order]


#: Most eigenvalues :func:`spectrum` returns.  The static state needs degree ~3 modes (two
#: resolutions of ~2 modes); 200 modes took 10 s (static) and minutes (flowing) on 2 cores.
MODES_MAX = 100

#: Growth rates are kept below this magnitude, so that sums and differences of them and their
#: error estimates stay finite (``-kappa kx^2`` overflowed for kx = 1e55 with A = 1e100).
SIGMA_MAX = 1e300


class FlowLike(Protocol):
    """What :func:`spectrum` takes for a flow: anything carrying its steady state (an
    :class:`~ngf_spectral.analysis.incline.InclineFlow`; ``state`` is None at rest)."""

    @property
    def state(self) -> SteadyState | None: ...


@blas_capped
def spectrum(
    problem: FluidityProblem | SteadyState | FlowLike,
    base_state: BaseState | None = None,
    *,
    modes: int = 3,
    kx: float = 0.0,
    n: int | None = None,
    tol: float = 1e-10,
    max_n: int = 512,
    coordinate: str | None = None,
) -> Spectrum:
    """Leading ``modes`` eigenvalues of the linearised dynamics about ``base_state``.

    Parameters
    ----------
    problem : FluidityProblem, SteadyState or a flow (InclineFlow)
        The problem; or a steady state, or a flowing layer (``solve_incline``'s result), whose
        own spectrum is wanted: ``spectrum(flow)`` linearises about ``flow.state`` on its problem
        (then ``base_state`` is left out).  A layer at rest carries no state: a ``ValueError``
        says so (its leading growth rate is ``flow.static_growth_rate``).
    base_state : callable z -> g0(z), optional
        The state linearised about; ``None`` is the static layer ``g = 0``.
    modes : int
        How many eigenvalues to return, in ``[1, MODES_MAX = 100]``.
    kx : float
        Wavenumber along the slope (>= 0), in inverse units of length.  It
        shifts every eigenvalue by exactly ``-kappa kx^2`` (the operator is
        ``kappa (d^2/dz^2 - kx^2 + q)``, and so is its discretisation), so the
        spectrum is solved at ``kx = 0`` and shifted: the matrices never carry
        ``kx^2``.  ``kappa kx^2 <= 1e300``.
    n : int, optional
        Starting degree per piece (default: from the layer height).
    tol : float
        Eigenvalues are accepted when they agree to ``tol`` (relative to
        ``max(|sigma|, kappa/H^2)`` at ``kx = 0``) between two resolutions,
        degree ``N`` and ``1.5 N``.
    max_n : int
        Largest total degree ``N`` of a refinement, in ``[4, 4096]``.  The
        eigen-solve is dense, its cost grows like ``N^3`` (about 2 s at
        N = 357, 10 s at 618 on 2 cores): the first comparison always runs
        (its start is the base state's own mesh), a refinement beyond
        ``max_n`` is refused at once instead of run.
    coordinate : {"sqrt", "linear"}, optional
        Default ``"linear"`` for the static state, ``"sqrt"`` otherwise.

    Raises
    ------
    ValueError
        Bad ``modes``, ``kx``, ``tol``, ``n`` or ``max_n``.
    ConvergenceError
        If ``modes`` eigenvalues are not resolved within degree ``max_n``
        (the message says how many leading ones were).
    """
    problem, base_state = _problem_and_state(problem, base_state)
    # 1/H^2 sets the eigenvalue scale: keep it representable
    check.in_range("problem.H", problem.H, 1e-100, 1e100)
    modes = check.integer("modes", modes, 1, MODES_MAX)
    kx = check.nonnegative("kx", kx)
    tol = check.tolerance("tol", tol)
    max_n = check.integer("max_n", max_n, 4, 4096)
    k = problem.kappa
    shift = k * kx * kx
    if not shift <= SIGMA_MAX:
        raise ValueError(f"kx = {check.show(kx)} is outside the valid range [0, {math.sqrt(SIGMA_MAX / k):.4g}] "
                         f"here: the growth rates -kappa kx^2 (kappa = {k:.4g}, A^2 for an incline) would "
                         "overflow")
    if coordinate is None:
        coordinate = "linear" if base_state is None else "sqrt"
    if base_state is None:
        # all modes are trigonometric: n ~ 2 modes + a margin resolves them
        n0 = max(16, 2 * modes + 12) if n is None else check.integer("n", n, 4, max_n)
        mesh = Mesh(problem, [0.0, 1.0], n0, coordinate)
    elif hasattr(base_state, "mesh"):
        mesh = base_state.mesh.with_problem(problem)  # type: ignore[attr-defined]
    else:
        mesh = build_mesh(problem, n=32 if n is None else check.integer("n", n, 4, max_n),
                          coordinate=coordinate)
    history: list[tuple[int, list[float]]] = []
    # the coarse solve is only compared with: its eigenvectors would double its cost
    # (QZ without them gives the same eigenvalues, bit for bit, measured on 114 pencils)
    s1, _ = mesh_eigenvalues(mesh, base_state, 0.0, vectors=False)
    lead, ok = np.zeros(0, dtype=complex), np.zeros(0, dtype=bool)
    while True:
        fine = mesh.refined(1.5)
        if history and fine.N > max_n:
            raise _unresolved(modes, tol, max_n, mesh.N, history, lead, ok)
        s2, v2 = mesh_eigenvalues(fine, base_state, 0.0)
        lead = s2[: max(modes, 1) + 4]
        errs = np.array([np.min(np.abs(s1 - s)) if s1.size else np.inf for s in lead])
        rel = errs / np.maximum(np.abs(lead), 1.0 / problem.H**2)
        ok = (rel < tol) & (np.abs(lead.imag) <= tol * np.maximum(np.abs(lead.real), 1.0 / problem.H**2))
        history.append((fine.N, rel[:modes].tolist()))
        if ok.size >= modes and np.all(ok[:modes]):
            break
        mesh, s1 = fine, s2  # the fine mesh's eigenvalues are the next comparison's coarse ones
    sig = lead[:modes].real * k - shift
    err = errs[:modes] * k
    if not (np.all(np.isfinite(sig)) and np.all(np.isfinite(err)) and np.max(np.abs(sig)) <= SIGMA_MAX):
        # kappa/H^2 or kappa a beyond the doubles (a raw problem with kappa = 1e300, say)
        raise ValueError(f"the growth rates of this problem overflow (kappa = {k:.4g}, a = {problem.a:.4g}, "
                         f"H = {problem.H:.4g}): rescale it, e.g. kappa = 1 (sigma scales with kappa)")
    assert v2 is not None  # asked for with vectors
    vecs = v2[: fine.S, :modes].real
    w = fine.quadrature_weights
    for j in range(modes):
        v = vecs[:, j]
        i = int(np.argmax(np.abs(v)))
        v = v / abs(v[i])
        # sign: positive mean (ties, e.g. cos(pi z/H), broken by the largest value)
        mean = float(w @ v)
        sign = np.sign(mean) if abs(mean) > 1e-8 * float(np.sum(np.abs(w))) else np.sign(v[i])
        vecs[:, j] = sign * v
    return Spectrum(growth_rates=sig, eigenfunctions=vecs, z=fine.z, N=fine.N,
                    error_estimate=relative_error(err, sig), mesh=fine, growth_rate_errors=err)


def _unresolved(modes: int, tol: float, max_n: int, N: int, history: list[tuple[int, list[float]]],
                lead: np.ndarray, ok: np.ndarray) -> ConvergenceError:
    """The ConvergenceError of :func:`spectrum`: how many leading eigenvalues were resolved."""
    flags = [bool(f) for f in ok[:modes]] + [False] * (modes - min(modes, ok.size))
    good = flags.index(False) if False in flags else modes
    return ConvergenceError(
        f"modes = {modes}: only the {good} leading eigenvalues are resolved to tol = {tol:g} at degree "
        f"N = {N}, and a finer mesh would exceed max_n = {max_n} (the dense eigen-solve's cost grows like N^3)",
        N=N, history=history, best=lead[:modes].real.tolist(), resolved=good,
        suggestion=f"ask for at most {max(good, 1)} modes, a looser tol, or a larger max_n",
    )


def growth_rate(problem: FluidityProblem, base_state: BaseState | None = None, **kwargs: object) -> float:
    """The leading growth rate ``sigma_max`` (see :func:`spectrum`)."""
    return spectrum(problem, base_state, modes=1, **kwargs).leading  # type: ignore[arg-type]


def leading_eigenvalue(mesh: Mesh, u: np.ndarray) -> float:
    """Leading eigenvalue ``sigma/kappa`` of the linearisation about the state ``u = [g; H w]``
    on ``mesh`` (one resolution, no check)."""
    g = mesh.split(u)[0]
    vals, _ = mesh_eigenvalues(mesh, lambda z: mesh.evaluate(g, z), 0.0, vectors=False)
    return float(vals[0].real)


def leading_static_eigenvalue(mesh: Mesh) -> float:
    """The leading eigenvalue ``sigma/kappa`` of the static state ``g = 0`` on ``mesh`` (Eq. 10)."""
    vals, _ = mesh_eigenvalues(mesh, None, 0.0, vectors=False)
    return float(vals[0].real)


def hstop_general(problem: FluidityProblem, *, rtol: float = 1e-14, n: int = 16) -> float:
    """Stopping height for any Robin BCs: where the static state's leading growth rate crosses zero.

    ``problem.H`` is ignored; ``a`` and the BCs matter.  Returns ``inf`` when
    ``a <= 0`` (no flow at any thickness) and ``0`` for Neumann at both ends
    (the uniform mode grows at rate ``kappa a`` for every H).  Otherwise the
    closed-form root of the static layer's scalar equation,
    ``H_stop = (arctan(1/(ell_s sqrt a)) + arctan(1/(ell_b sqrt a)))/sqrt(a)``
    (:func:`ngf_spectral.solvers.static_layer.static_hstop`, which also
    returns the error bound): ``pi/(2 sqrt(a))`` for the paper's BCs (Eq. 11).
    Its relative rounding error is below ``HSTOP_RTOL = 4 eps < 1e-15``, so every
    accepted ``rtol`` is met.  :func:`hstop_chebyshev` is the independent
    (eigen-solver) route.

    Parameters
    ----------
    rtol : float
        Requested relative accuracy, in ``[1e-15, 1e-2]``.
    n : int
        Unused (no discretisation); checked and kept for the signature
        shared with :func:`hstop_chebyshev`.
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    if not (type(rtol) is float and 1e-15 <= rtol <= 1e-2):  # the check costs more than the formula
        rtol = check.in_range("rtol", rtol, 1e-15, 1e-2)
    if not (type(n) is int and 4 <= n <= 512):
        check.integer("n", n, 4, 512)
    res = static_hstop(problem)
    # the bound is 4 eps < 1e-15 <= rtol: kept as a guard should the formula change
    if res.error_estimate > rtol:
        raise ConvergenceError(f"H_stop error bound {res.error_estimate:.3g} exceeds rtol = {rtol:g} relative",
                               best=res.hstop, suggestion="use a looser rtol")
    return res.hstop


@blas_capped
def hstop_chebyshev(problem: FluidityProblem, *, rtol: float = 1e-14, n: int = 16) -> float:
    """H_stop by the Chebyshev eigen solver: Brent's root of ``sigma_max(H) = 0``.

    The route :func:`hstop_general` took before the closed form; kept as the
    independent check (tests) and the speed baseline (benchmarks/bench_hstop.py).
    ``inf`` for ``a <= 0``, ``0`` for Neumann at both ends.

    The leading eigenvalue ``lambda_1`` of ``-d^2/dz^2`` is at most its
    Dirichlet--Dirichlet value ``(pi/H)^2``, so with ``s = 1/H^2`` the root of
    ``lambda_1 - a`` lies above ``s = a/pi^2``: a bracket is always known.  In
    ``s`` the function is exactly linear for Dirichlet/Neumann ends and nearly
    so for Robin ends, which Brent's method exploits (5-7 eigen-solves).
    The static modes are trigonometric, resolved to round-off by ``n = 16``.
    Loses accuracy when ``lambda_1 H^2 = omega^2 = a H_stop^2`` is small (large Robin
    lengths ``ell >> H_stop``): the eigenvalue's round-off ~ n^2 eps/H^2 is then comparable
    to it.  ``n^2 eps/omega^2`` bounds the relative error of the result (measured 2-1000x
    above it for ell = 1 ... 1e12); when a tenth of it exceeds ``rtol`` a ConvergenceError
    is raised instead of a value (ell = 1e12 returned 7.8e-8 for H_stop = 2.8e-12).
    """
    if not isinstance(problem, FluidityProblem):
        raise ValueError(f"problem must be a FluidityProblem, got {problem!r}")
    rtol = check.in_range("rtol", rtol, 1e-15, 1e-2)
    n = check.integer("n", n, 4, 512)
    if problem.a <= 0:
        return math.inf
    if math.isinf(problem.surface.ell) and math.isinf(problem.base.ell):
        return 0.0
    # H_stop ~ a^(-1/2) must lie in the eigen-solver's range of H (see spectrum)
    check.in_range("problem.a", problem.a, 1e-200, 1e200)
    a = problem.a
    memo: dict[float, float] = {}

    def f(s: float) -> float:
        if s not in memo:  # brentq re-evaluates the bracket ends
            memo[s] = -leading_static_eigenvalue(Mesh(problem.with_H(1.0 / math.sqrt(s)), [0.0, 1.0], n, "linear"))  # = lambda_1 - a
        return memo[s]

    s_lo = a / math.pi**2 * (1 - 1e-12)
    s_hi = 4.0 * a / math.pi**2
    for _ in range(200):
        if f(s_hi) > 0:
            break
        s_lo, s_hi = s_hi, 4.0 * s_hi
    # the eigenvalue is known to ~1e-15 relative, so asking Brent for more than
    # a few ulps in s only bisects round-off
    bracketed = f(s_lo) < 0 < f(s_hi)
    if bracketed:
        s_root = brentq(f, s_lo, s_hi, xtol=1e-300, rtol=max(rtol, 8 * np.finfo(float).eps), maxiter=200)
        H = 1.0 / math.sqrt(s_root)
    else:  # round-off has flipped the sign at an end (ell = 1e11 leaked brentq's "different signs")
        raise ConvergenceError(
            "the Chebyshev eigen solver cannot resolve H_stop here: the round-off of its leading eigenvalue "
            "exceeds sigma_max itself at the ends of the bracket (Robin lengths >> H_stop)",
            best=math.nan, N=n, suggestion="use hstop_general (the closed form, exact to 4 eps)")
    omega = math.sqrt(a) * H
    bound = n * n * np.finfo(float).eps / omega**2
    if bound / 10 > rtol:
        raise ConvergenceError(
            f"the Chebyshev eigen solver cannot resolve H_stop here: sqrt(a) H_stop = {omega:.3g} (Robin lengths "
            f">> H_stop), so its round-off bound n^2 eps/omega^2 = {bound:.3g} exceeds rtol = {rtol:g}",
            best=H, N=n, suggestion="use hstop_general (the closed form, exact to 4 eps)")
    return H
