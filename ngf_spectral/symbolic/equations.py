"""Symbolic (SymPy) derivations of the NGF incline results of Kamrin & Henann (2015).

Everything here is *derived* with SymPy from a small set of model inputs -- the
local rheologies (Eqs. 2, 3), the rates ``k`` of the unified dynamics
(docs/design.md, section 1), the incline stresses (Eq. 9), the boundary conditions
``g_z(0) = 0``, ``g(H) = 0`` and the Froude collapse (Eq. 13).  The paper's
printed equations are transcribed separately, in :func:`paper_forms`, *only* as
references: :func:`check_all` compares every derived expression with its printed
counterpart (their difference must simplify to zero).

Equation numbers (1)..(20) count the paper's displayed equations in order, the
footnote's xi(mu) included (see docs/design.md):

(1) inertial rheology, (2) linear mu(I), (3) Jop mu(I), (4) steady-only NGF,
(5) xi(mu), (6) small-mu dynamics, (7) big-mu dynamics, (8) xi(mu) for (7),
(9) incline stresses, (10) linear mode, (11) H_stop theory, (12) Bagnold,
(13) Froude collapse, (14) empirical H_stop, (15) I from H_stop, (16) consistent
rheology, (17) consistent dynamics, (18) scaled BVP, (19) velocity, (20) Froude.

Conventions: ``z`` points down from the free surface (``z = 0``) to the rough
base (``z = H``); ``mu = tan(theta)``; the dynamics is written
``t0 g_t = RHS`` and the steady problems ``0 = RHS``.  Rheology names are
``"linear"``, ``"jop"`` and ``"consistent"``.  The derivations are cached
(:func:`functools.cache`); the returned SymPy objects are immutable.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import NamedTuple

import numpy as np
import sympy as sp

__all__ = [
    # symbols
    "A", "d", "H", "mu_s", "mu2", "b", "phi", "rho_s", "G", "beta", "B", "z", "t", "t0",
    "mu", "theta", "P", "H_stop", "L0", "I0", "I", "R", "ztilde", "sigma", "lam", "C",
    "g", "gtilde", "Z", "RHEOLOGIES", "NUMERIC_ARGS", "QUANTITIES",
    # model inputs
    "local_rheology", "inverse_local_rheology", "rate_k", "incline_pressure",
    # derivations
    "full_dynamics", "linearised_dynamics", "LinearMode", "linear_mode",
    "linear_mode_growth_rate", "VerticalModes", "vertical_eigenproblem", "hstop_expression",
    "SteadyOnlyReduction", "steady_only_reduction", "xi_expression", "BagnoldDerivation",
    "inertial_number_from_hstop", "B_exact", "ConsistentDerivation", "consistent_rheology",
    "scaled_problem", "VelocityFroude", "velocity_and_froude", "JopFromEmpirical",
    "jop_from_empirical_hstop", "steady_coefficients_expression",
    # references and checks
    "paper_forms", "CHECKS", "run_check", "check_all",
    # numerics
    "lambdified", "hstop_function", "xi_function", "B_exact_function",
    "hstop_empirical_function",
]

# ---------------------------------------------------------------------------
# Symbols
# ---------------------------------------------------------------------------
A, d, H, mu_s, mu2, b, phi, rho_s, G, beta, B, z, t, t0, mu = sp.symbols(
    "A d H mu_s mu_2 b phi rho_s G beta B z t t_0 mu", positive=True
)
#: inclination angle (mu = tan theta), pressure, stopping height, empirical length
theta, P, H_stop, L0 = sp.symbols("theta P H_stop L_0", positive=True)
#: I0 of the Jop rheology, inertial number, relative height H/H_stop, scaled depth z/H
I0, I, R, ztilde = sp.symbols("I_0 I R ztilde", positive=True)
#: growth rate (units 1/t0), separation constant, mode amplitude
sigma, lam, C = sp.symbols("sigma lambda C", real=True)
#: fluidity g(z, t), scaled fluidity gtilde(ztilde), vertical mode Z(z)
g = sp.Function("g")
gtilde = sp.Function("gtilde")
Z = sp.Function("Z")

#: rheology names understood by every function below
RHEOLOGIES: tuple[str, ...] = ("linear", "jop", "consistent")

# private positive helpers: flowing range mu_s = mu - _x, mu2 = mu + _y; static
# range mu_s = mu + _x, mu2 = mu + _x + _y.  They make every square root real.
_x, _y = sp.symbols("x_ y_", positive=True)
_kappa = sp.Symbol("kappa", positive=True)
_k = sp.Symbol("k", positive=True)
_eps = sp.Symbol("epsilon")
_s = sp.Symbol("s", positive=True)
_gs = sp.Symbol("g_s", real=True)  # a value of the fluidity (not a function)
_c = sp.symbols("c0:5", real=True)
_cos_theta = sp.Symbol("cos_theta", positive=True)

_FLOWING = {mu_s: mu - _x, mu2: mu + _y}
_FLOWING_BACK = {_x: mu - mu_s, _y: mu2 - mu}
_STATIC = {mu_s: mu + _x, mu2: mu + _x + _y}
_STATIC_BACK = {_x: mu_s - mu, _y: mu2 - mu_s}


def _check_name(rheology: str) -> str:
    if rheology not in RHEOLOGIES:
        raise ValueError(f"rheology = {rheology!r} is not one of {', '.join(RHEOLOGIES)}")
    return rheology


def _is_zero(expr: sp.Expr, subs: dict | None = None) -> bool:
    """True if ``expr`` (after ``subs``) simplifies to exactly zero.

    ``cos(theta)`` is treated as a positive quantity (``0 < theta < pi/2``); the
    cheap rewritings are tried before :func:`sympy.simplify`.
    """
    e = sp.sympify(expr)
    if subs:
        e = e.subs(subs)
    e = e.doit().subs(sp.cos(theta), _cos_theta)
    for simplify in (sp.expand, sp.cancel, lambda u: sp.cancel(sp.radsimp(sp.expand(u))),
                     sp.simplify):
        if simplify(e) == 0:
            return True
    return False


def _same(lhs: sp.Expr, rhs: sp.Expr, subs: dict | None = None) -> bool:
    return _is_zero(sp.sympify(lhs) - sp.sympify(rhs), subs)


# ---------------------------------------------------------------------------
# Model inputs
# ---------------------------------------------------------------------------
def local_rheology(rheology: str) -> sp.Expr:
    """The local rheology ``mu_loc(I)`` (a model input).

    Parameters
    ----------
    rheology : {"linear", "jop"}
        ``"linear"``: ``mu_s + b I`` (Eq. 2); ``"jop"``: ``mu_s + Delta mu/(I0/I + 1)``
        with ``I0 = Delta mu / b`` (Eq. 3).  The consistent rheology is defined by its
        inverse (Eq. 15), see :func:`consistent_rheology`.

    Returns
    -------
    sympy.Expr
        ``mu_loc`` as a function of the symbol :data:`I`.
    """
    if rheology == "linear":
        return mu_s + b * I
    if rheology == "jop":
        return mu_s + (mu2 - mu_s) / ((mu2 - mu_s) / b / I + 1)
    raise ValueError(f"local_rheology is defined for 'linear' and 'jop', not {rheology!r}")


@cache
def inverse_local_rheology(rheology: str) -> sp.Expr:
    """``I_loc(mu) = mu_loc^{-1}(mu)``, solved with SymPy from Eqs. 2, 3 (or Eqs. 15, 11).

    Parameters
    ----------
    rheology : {"linear", "jop", "consistent"}

    Returns
    -------
    sympy.Expr
        ``I_loc`` in terms of :data:`mu` (and :data:`B` for "consistent", where
        ``I_loc = d/(B H_stop(mu))`` with ``H_stop`` of Eq. 11, i.e. Eq. 16).
    """
    _check_name(rheology)
    if rheology == "consistent":
        return consistent_rheology().I_loc
    Ireal = sp.Symbol("I_r", real=True)  # allow the negative branch (mu < mu_s)
    sols = sp.solve(sp.Eq(mu, local_rheology(rheology).subs(I, Ireal)), Ireal)
    if len(sols) != 1:  # pragma: no cover - the rheologies are monotone
        raise RuntimeError(f"expected a unique inverse, got {sols}")
    return sp.factor(sols[0])


@cache
def rate_k(rheology: str) -> sp.Expr:
    """The rate ``k(mu)`` of the unified dynamics (docs/design.md, section 1).

    ``k = b`` for the linear and Jop rheologies (the thermodynamic derivation of
    Henann & Kamrin 2014, reproduced by Eqs. 6, 7).  For the consistent rheology
    ``k`` is *derived*: the paper keeps the linear term of Eq. 7 ("only the g^2 term
    has changed"), so ``k I_loc`` must equal the Jop source, whence
    ``k = (pi^2 A^2 B / 4) d/H_stop`` (Eq. 17).
    """
    _check_name(rheology)
    if rheology in ("linear", "jop"):
        return b
    return consistent_rheology().k


def incline_pressure(z_top: sp.Expr = 0) -> sp.Expr:
    """``P = phi rho_s G (z + z_top) cos(theta)`` (Eq. 9, with an optional surcharge)."""
    return phi * rho_s * G * (z + z_top) * sp.cos(theta)


# ---------------------------------------------------------------------------
# Dynamics and its linearisation (Eqs. 6, 7, 17; 10; 11)
# ---------------------------------------------------------------------------
def _unified_rhs(I_loc: sp.Expr, k: sp.Expr, field: sp.Expr, field_zz: sp.Expr) -> sp.Expr:
    """``A^2 d^2 g_zz + k g (I_loc - mu g sqrt(rho_s d^2/P))`` for a given field."""
    return A**2 * d**2 * field_zz + k * field * (I_loc - mu * field * sp.sqrt(rho_s * d**2 / P))


@cache
def full_dynamics(rheology: str) -> sp.Eq:
    """The fluidity dynamics ``t0 g_t = A^2 d^2 g_zz + k g (I_loc - I_g)``.

    Built from :func:`inverse_local_rheology` and :func:`rate_k`; it expands to the
    printed Eq. 6 ("linear"), Eq. 7 ("jop") and Eq. 17 ("consistent").

    Returns
    -------
    sympy.Eq
        ``Eq(t0 * Derivative(g(z, t), t), RHS)`` with ``P`` a free symbol.
    """
    gg = g(z, t)
    rhs = _unified_rhs(inverse_local_rheology(rheology), rate_k(rheology), gg, gg.diff(z, 2))
    return sp.Eq(t0 * gg.diff(t), sp.expand(rhs))


@cache
def linearised_dynamics(rheology: str) -> sp.Eq:
    """The dynamics linearised about ``g = 0``: ``t0 g_t = A^2 d^2 g_zz + k I_loc g``.

    Obtained as the Frechet derivative of :func:`full_dynamics` at ``g = 0``
    (``d/d eps`` of the right-hand side at ``g -> eps g``, ``eps = 0``).  For the Jop
    rheology this is the PDE solved by Eq. 10.
    """
    eq = full_dynamics(rheology)
    rhs = eq.rhs.subs(g(z, t), _eps * g(z, t)).doit()
    lin = sp.diff(rhs, _eps).subs(_eps, 0)
    return sp.Eq(eq.lhs, sp.expand(lin))


def _source(rheology: str) -> sp.Expr:
    """Coefficient of ``g`` in the linearised dynamics, ``k I_loc``."""
    lin = linearised_dynamics(rheology).rhs
    return sp.factor(sp.expand(lin).coeff(g(z, t)))


class VerticalModes(NamedTuple):
    """Eigenproblem ``Z'' = lambda Z``, ``Z'(0) = 0``, ``Z(H) = 0`` (rheology independent).

    Attributes
    ----------
    eigenvalues : tuple[sympy.Expr, ...]
        The admissible ``lambda = -kappa^2`` returned by SymPy's solve of the BC
        determinant ``kappa cos(kappa H) = 0`` (one period: ``n = 0, 1``; in general
        ``kappa_n = (2n + 1) pi/(2H)``).
    lam : sympy.Expr
        The lowest (largest) eigenvalue ``-(pi/(2H))^2``.
    mode : sympy.Expr
        Its eigenfunction ``Z(z) = cos(pi z/(2H))``, normalised to ``Z(0) = 1``.
    """

    eigenvalues: tuple[sp.Expr, ...]
    lam: sp.Expr
    mode: sp.Expr


def _only_trivial(general: sp.Expr, consts: list[sp.Symbol]) -> bool:
    """True if the BCs Z'(0) = 0, Z(H) = 0 force every constant to vanish."""
    bcs = [general.diff(z).subs(z, 0), general.subs(z, H)]
    M = sp.Matrix([[sp.diff(bc, c) for c in consts] for bc in bcs])
    det = sp.simplify(M.det())
    return det != 0 and det.is_zero is False


@cache
def vertical_eigenproblem() -> VerticalModes:
    """Solve ``Z'' = lambda Z`` with ``Z'(0) = 0`` (free surface), ``Z(H) = 0`` (base).

    ``dsolve`` gives the general solution for ``lambda = kappa^2 > 0``, ``lambda = 0``
    and ``lambda = -kappa^2 < 0``.  For the first two the BC matrix is non-singular
    (only ``Z = 0``); for the third its determinant ``kappa cos(kappa H)`` vanishes at
    ``kappa = (2n + 1) pi/(2H)``, and the lowest root gives ``lambda = -(pi/(2H))^2``
    with ``Z = cos(pi z/(2H))``.
    """
    c1, c2 = sp.symbols("C1 C2")
    gen_pos = sp.dsolve(Z(z).diff(z, 2) - _kappa**2 * Z(z), Z(z)).rhs
    gen_zero = sp.dsolve(Z(z).diff(z, 2), Z(z)).rhs
    if not (_only_trivial(gen_pos, [c1, c2]) and _only_trivial(gen_zero, [c1, c2])):
        raise RuntimeError("unexpected non-trivial mode for lambda >= 0")  # pragma: no cover
    gen_neg = sp.dsolve(Z(z).diff(z, 2) + _kappa**2 * Z(z), Z(z)).rhs
    bcs = [gen_neg.diff(z).subs(z, 0), gen_neg.subs(z, H)]
    M = sp.Matrix([[sp.diff(bc, c) for c in (c1, c2)] for bc in bcs])
    kappas = sp.solve(sp.simplify(M.det()), _kappa)
    kappa0 = min(kappas, key=lambda k: float((k * H).subs(H, 1)))
    null = M.subs(_kappa, kappa0).nullspace()[0]
    mode = sp.simplify(gen_neg.subs({c1: null[0], c2: null[1], _kappa: kappa0}))
    mode = sp.simplify(mode / mode.subs(z, 0))
    return VerticalModes(eigenvalues=tuple(-(k**2) for k in kappas), lam=-(kappa0**2),
                         mode=mode)


class LinearMode(NamedTuple):
    """The least stable separable solution of the linearised dynamics (Eq. 10).

    Attributes
    ----------
    separation : sympy.Expr
        ``lambda = Z''/Z`` in terms of the growth rate ``sigma`` (from the ansatz).
    lam : sympy.Expr
        Lowest eigenvalue ``-(pi/(2H))^2`` of :func:`vertical_eigenproblem`.
    mode : sympy.Expr
        ``Z(z) = cos(pi z/(2H))``.
    sigma : sympy.Expr
        Growth rate ``sigma(H, mu)`` in units of ``1/t0``.
    solution : sympy.Expr
        ``g(z, t) = C exp(sigma t/t0) cos(pi z/(2H))``.
    """

    separation: sp.Expr
    lam: sp.Expr
    mode: sp.Expr
    sigma: sp.Expr
    solution: sp.Expr


@cache
def linear_mode(rheology: str) -> LinearMode:
    """Separation of variables for the linearised dynamics with ``Z'(0) = 0``, ``Z(H) = 0``.

    The ansatz ``g = exp(sigma t/t0) Z(z)`` gives ``Z'' = lambda Z`` with
    ``lambda = (sigma - k I_loc)/(A^2 d^2)``; the least stable admissible ``lambda`` is
    ``-(pi/(2H))^2`` (:func:`vertical_eigenproblem`), hence (Eq. 10)
    ``sigma = k I_loc - pi^2 A^2 d^2/(4 H^2)``.
    """
    lin = linearised_dynamics(rheology)
    ansatz = sp.exp(sigma * t / t0) * Z(z)
    residual = sp.expand(
        sp.powsimp((lin.lhs - lin.rhs).subs(g(z, t), ansatz).doit() / sp.exp(sigma * t / t0))
    )
    Zpp = sp.solve(residual, Z(z).diff(z, 2))[0]
    separation = sp.simplify(Zpp / Z(z))
    modes = vertical_eigenproblem()
    sig = sp.solve(sp.Eq(separation, modes.lam), sigma)[0]
    sig = sp.Add(*[sp.factor(term) for term in sp.Add.make_args(sp.apart(sp.factor(sig), H))])
    solution = C * sp.exp(sig * t / t0) * modes.mode
    return LinearMode(separation=separation, lam=modes.lam, mode=modes.mode, sigma=sig,
                      solution=solution)


def linear_mode_growth_rate(rheology: str) -> sp.Expr:
    """Growth rate ``sigma(H, mu)`` (units ``1/t0``) of the least stable mode (Eq. 10 exponent)."""
    return linear_mode(rheology).sigma


@cache
def hstop_expression(rheology: str) -> sp.Expr:
    """Stopping height: the ``H > 0`` with ``sigma(H, mu) = 0`` (Eq. 11 for "jop").

    Solved with SymPy in the flowing range ``mu_s < mu < mu2`` (where the root is
    unique and real), then written back in ``mu``.  "linear" gives
    ``(pi A d/2)/sqrt(mu - mu_s)``; "consistent" gives back Eq. 11 (self-consistency).
    """
    sig = linear_mode_growth_rate(rheology)
    sols = sp.solve(sig.subs(_FLOWING), H)
    if len(sols) != 1:  # pragma: no cover
        raise RuntimeError(f"expected one positive root, got {sols}")
    out = sp.simplify(sols[0].subs(_FLOWING_BACK))
    return out


class SteadyOnlyReduction(NamedTuple):
    """The steady-state-only form ``g = g_stable + xi^2 g_zz`` of a dynamics (Eq. 4).

    Attributes
    ----------
    g_loc : sympy.Expr
        Non-zero root of the source ``k g (I_loc - mu g sqrt(rho_s d^2/P))``.
    xi_flowing : sympy.Expr
        ``xi`` for ``mu > mu_s`` (linearisation about ``g_loc``, the stable root).
    xi_static : sympy.Expr or None
        ``xi`` for ``mu < mu_s`` (linearisation about ``g = 0``, then stable);
        None for the consistent rheology (defined for ``mu > mu_s`` only).
    """

    g_loc: sp.Expr
    xi_flowing: sp.Expr
    xi_static: sp.Expr | None


@cache
def steady_only_reduction(rheology: str) -> SteadyOnlyReduction:
    """Reduce the steady dynamics to ``g = g* + xi^2 g_zz`` (Eqs. 4, 5, 8).

    With ``S(g) = k g (I_loc - mu g sqrt(rho_s d^2/P))`` the steady equation is
    ``A^2 d^2 g_zz + S(g) = 0``.  Linearising ``S`` about its stable root ``g*``
    (``S'(g*) < 0``: ``g_loc`` for ``mu > mu_s``, ``0`` for ``mu < mu_s``) gives
    ``g = g* + xi^2 g_zz`` with ``xi^2 = -A^2 d^2 / S'(g*) = A^2 d^2/|k I_loc|``.
    """
    _check_name(rheology)
    S = _unified_rhs(inverse_local_rheology(rheology), rate_k(rheology), _gs, 0)
    dS = sp.diff(S, _gs)
    roots = sp.solve(S, _gs)
    nonzero = [r for r in roots if r != 0]
    g_loc = sp.simplify(nonzero[0])

    def xi_at(branch: dict, back: dict) -> sp.Expr:
        candidates = [sp.simplify(r.subs(branch)) for r in roots]
        for root in candidates:
            slope = sp.simplify(dS.subs(branch).subs(_gs, root))
            if slope.is_negative:
                return sp.simplify(sp.sqrt(-(A**2) * d**2 / slope).subs(back))
        raise RuntimeError("no stable root")  # pragma: no cover

    xi_f = xi_at(_FLOWING, _FLOWING_BACK)
    xi_s = None if rheology == "consistent" else xi_at(_STATIC, _STATIC_BACK)
    return SteadyOnlyReduction(g_loc=g_loc, xi_flowing=xi_f, xi_static=xi_s)


@cache
def xi_expression(rheology: str) -> sp.Expr:
    """Cooperativity length ``xi(mu) = A d / sqrt(|k I_loc|)`` (Eq. 5 linear, Eq. 8 Jop).

    The unified form valid on both sides of ``mu_s``; :func:`check_all` verifies that
    it equals the flowing and static lengths of :func:`steady_only_reduction`.
    """
    return A * d / sp.sqrt(sp.Abs(_source(rheology)))


# ---------------------------------------------------------------------------
# Froude number of a local (Bagnold) flow and the consistent rheology (12-17)
# ---------------------------------------------------------------------------
class BagnoldDerivation(NamedTuple):
    """Local flow of uniform ``I`` on an incline and the rheology it implies (Eqs. 12, 13, 15)."""

    shear_rate: sp.Expr  #: gamma_dot(z) = I sqrt(P/(rho_s d^2)), P of Eq. 9
    velocity: sp.Expr  #: v(z) = int_z^H gamma_dot, proportional to H^(3/2) - z^(3/2) (Eq. 12)
    mean_velocity: sp.Expr  #: <v> = (1/H) int_0^H v
    froude: sp.Expr  #: <v>/sqrt(G H) = (2/5) I sqrt(phi cos theta) H/d
    I: sp.Expr  #: I solved from Fr = beta H/H_stop (Eq. 15, first line)
    B: sp.Expr  #: B with I = d/(B H_stop): 2 sqrt(phi cos theta)/(5 beta)
    I_with_B: sp.Expr  #: d/(B H_stop) (Eq. 15, second line; B a symbol)


@cache
def inertial_number_from_hstop() -> BagnoldDerivation:
    """Jop et al.'s argument: uniform local flow + Froude collapse gives I(H_stop) (Eq. 15).

    With ``mu = tan theta`` uniform, a local rheology gives a uniform ``I``, so
    ``gamma_dot = I sqrt(P/(rho_s d^2))`` with ``P = phi rho_s G z cos theta``;
    ``v = int_z^H gamma_dot`` (no slip at the base; Bagnold, Eq. 12), ``<v> = (1/H) int_0^H v``
    and ``Fr = <v>/sqrt(G H) = (2/5) I sqrt(phi cos theta) H/d``.  Setting
    ``Fr = beta H/H_stop`` (Eq. 13) and solving for ``I`` gives Eq. 15,
    ``I = 5 beta d /(2 sqrt(phi cos theta) H_stop) = d/(B H_stop)``.
    """
    zp = sp.Symbol("zp", positive=True)
    gdot = I * sp.sqrt(incline_pressure() / (rho_s * d**2))
    v = sp.integrate(gdot.subs(z, zp), (zp, z, H))
    vmean = sp.integrate(v, (z, 0, H)) / H
    Fr = sp.simplify(vmean / sp.sqrt(G * H))
    I_sol = sp.solve(sp.Eq(Fr, beta * H / H_stop), I)[0]
    B_sol = sp.solve(sp.Eq(I_sol, d / (B * H_stop)), B)[0]
    return BagnoldDerivation(
        shear_rate=gdot, velocity=sp.simplify(v), mean_velocity=sp.simplify(vmean),
        froude=Fr, I=sp.simplify(I_sol), B=B_sol, I_with_B=d / (B * H_stop),
    )


def B_exact(in_mu: bool = True) -> sp.Expr:
    """``B = 2 sqrt(phi cos theta)/(5 beta)`` from :func:`inertial_number_from_hstop`.

    Parameters
    ----------
    in_mu : bool
        If True (default) written with ``theta = arctan mu``:
        ``2 sqrt(phi/sqrt(1 + mu^2))/(5 beta)``.
    """
    expr = inertial_number_from_hstop().B
    return expr.subs(theta, sp.atan(mu)) if in_mu else expr


class ConsistentDerivation(NamedTuple):
    """The consistent local rheology (Eq. 16) and its dynamics (Eq. 17)."""

    hstop: sp.Expr  #: H_stop(mu) of Eq. 11, derived from the Jop dynamics
    I_loc: sp.Expr  #: d/(B H_stop(mu)) = Eq. 16
    k: sp.Expr  #: (pi^2 A^2 B/4) d/H_stop(mu)
    rhs_in_hstop: sp.Expr  #: RHS of Eq. 17 with H_stop kept as the symbol H_stop
    mu_loc: sp.Expr  #: the inverse of Eq. 16, mu_loc(I)


@cache
def consistent_rheology() -> ConsistentDerivation:
    """Substitute the theory's own ``H_stop`` (Eq. 11) into Eq. 15: Eqs. 16 and 17.

    ``I_loc = d/(B H_stop(mu))`` becomes Eq. 16; requiring the linear term of the
    dynamics to stay the Jop one (``k I_loc = Delta mu (mu - mu_s)/(mu2 - mu)``, so the
    stability argument returns the same ``H_stop``) fixes ``k = (pi^2 A^2 B/4) d/H_stop``,
    and the unified dynamics becomes Eq. 17.
    """
    hs = hstop_expression("jop")
    I_sym = inertial_number_from_hstop().I_with_B
    I_loc = sp.simplify(I_sym.subs(H_stop, hs).subs(_FLOWING)).subs(_FLOWING_BACK)
    k_sol = sp.solve(sp.Eq(_k * I_loc, _source("jop")).subs(_FLOWING), _k)[0]
    k_expr = sp.simplify(k_sol.subs(_FLOWING_BACK))
    # the same with H_stop kept symbolic (the printed form of Eq. 17): sigma = 0 at
    # H = H_stop says that the source is k I_loc = -A^2 d^2 lambda(H_stop)
    src = sp.Symbol("s_src", positive=True)
    sig_at_hstop = src + A**2 * d**2 * vertical_eigenproblem().lam.subs(H, H_stop)
    src_h = sp.solve(sig_at_hstop, src)[0]
    I_h = I_sym
    k_h = sp.solve(sp.Eq(_k * I_h, src_h), _k)[0]
    gg = g(z, t)
    rhs_h = sp.expand(_unified_rhs(I_h, k_h, gg, gg.diff(z, 2)))
    Ipos = sp.Symbol("I_p", positive=True)
    mu_loc_sol = sp.solve(sp.Eq(I_loc.subs(mu, sp.Symbol("m")), Ipos), sp.Symbol("m"))
    mu_loc = sp.simplify(mu_loc_sol[0].subs(Ipos, I)) if mu_loc_sol else sp.nan
    return ConsistentDerivation(hstop=hs, I_loc=I_loc, k=k_expr, rhs_in_hstop=rhs_h,
                                mu_loc=mu_loc)


# ---------------------------------------------------------------------------
# The scaled steady problem (Eq. 18), velocity and Froude number (Eqs. 19, 20)
# ---------------------------------------------------------------------------
@cache
def scaled_problem(exact_B: bool = True) -> sp.Expr:
    """Scale the steady Eq. 17 on the incline: Eq. 18, ``0 = RHS(gtilde(ztilde))``.

    Substitutes ``P = phi rho_s G z cos theta``, ``z = H ztilde`` and
    ``g = sqrt(G H) gtilde(z/H)/(mu H_stop)`` (chain rule done by SymPy on the
    undefined function), multiplies by ``mu H_stop H^2/(A^2 d^2 sqrt(G H))`` and writes
    ``H = R H_stop``.  With ``exact_B`` the ``B`` of Eq. 15 (``2 sqrt(phi cos theta)/(5
    beta)``) is used and the result is Eq. 18::

        gtilde'' + (pi^2/4) R^2 (gtilde - (2/(5 beta)) ztilde^(-1/2) gtilde^2)

    With a constant ``B`` the ``2/(5 beta)`` is ``B/sqrt(phi cos theta)`` instead,
    so the collapse is then only approximate.
    """
    zz = sp.Symbol("zz", positive=True)
    rhs = consistent_rheology().rhs_in_hstop
    field = sp.sqrt(G * H) * gtilde(zz / H) / (mu * H_stop)
    steady = rhs.subs(g(z, t).diff(z, 2), field.diff(zz, 2)).subs(g(z, t), field)
    steady = steady.subs(P, incline_pressure()).subs(z, zz)
    if exact_B:
        steady = steady.subs(B, inertial_number_from_hstop().B)
    steady = steady.subs(zz, H * ztilde).doit()
    scaled = sp.expand(steady * mu * H_stop * H**2 / (A**2 * d**2 * sp.sqrt(G * H)))
    scaled = sp.expand(sp.powsimp(sp.powdenest(scaled.subs(H, R * H_stop), force=True)))
    return sp.collect(sp.simplify(scaled), gtilde(ztilde))


class VelocityFroude(NamedTuple):
    """Velocity and Froude number of the scaled problem (Eqs. 19, 20) and the tall layer."""

    velocity: sp.Expr  #: v(z) after the substitution z' = H s (an Integral)
    Vtilde: sp.Expr  #: R int_ztilde^1 gtilde(s) ds
    froude: sp.Expr  #: int_0^1 Vtilde dztilde (an Integral)
    froude_by_parts: sp.Expr  #: R int_0^1 s gtilde(s) ds
    by_parts_identity: sp.Expr  #: d/dz(z Vtilde) - Vtilde + R z gtilde (must be 0)
    tall_gtilde: sp.Expr  #: local solution of Eq. 18 without gtilde'': (5 beta/2) sqrt(ztilde)
    tall_Vtilde: sp.Expr  #: its velocity, (5 beta R/3)(1 - ztilde^(3/2)) (Bagnold, Eq. 12)
    tall_froude: sp.Expr  #: beta R (Eq. 13, exactly)


@cache
def velocity_and_froude() -> VelocityFroude:
    """Eqs. 19-20 in scaled form and the tall-layer limit ``Fr = beta R``.

    ``v(z) = int_z^H mu g dz'`` with ``g = sqrt(G H) gtilde(z/H)/(mu H_stop)`` becomes,
    with ``z' = H s``, ``sqrt(G H) Vtilde(z/H)`` with ``Vtilde(ztilde) = R int_ztilde^1
    gtilde``; ``Fr = <v>/sqrt(G H) = int_0^1 Vtilde = R int_0^1 ztilde gtilde`` by parts
    (``d/dz(z Vtilde) = Vtilde - R z gtilde``, ``Vtilde(1) = 0``).  Dropping ``gtilde''`` in
    Eq. 18 leaves the local solution ``gtilde = (5 beta/2) sqrt(ztilde)``, the Bagnold
    profile, and ``Fr = beta R``.
    """
    zp = sp.Symbol("zp", positive=True)
    field = sp.sqrt(G * H) * gtilde(zp / H) / (mu * H_stop)
    v_int = sp.Integral(mu * field, (zp, z, H)).transform(zp, (H * _s, _s))
    v_int = sp.simplify(v_int)
    Vt = R * sp.Integral(gtilde(_s), (_s, ztilde, 1))
    Fr = sp.Integral(Vt, (ztilde, 0, 1))
    Fr_parts = R * sp.Integral(_s * gtilde(_s), (_s, 0, 1))
    identity = sp.diff(ztilde * Vt, ztilde) - Vt + R * ztilde * gtilde(ztilde)
    # tall layer: drop gtilde'' in Eq. 18 and take the non-trivial root
    eq18 = scaled_problem(True)
    q = sp.Symbol("q", positive=True)
    local = eq18.subs(gtilde(ztilde).diff(ztilde, 2), 0).subs(gtilde(ztilde), q)
    tall = [r for r in sp.solve(local, q) if r != 0][0]
    tall_V = sp.simplify(R * sp.integrate(tall.subs(ztilde, _s), (_s, ztilde, 1)))
    tall_Fr = sp.simplify(sp.integrate(tall_V, (ztilde, 0, 1)))
    return VelocityFroude(velocity=v_int, Vtilde=Vt, froude=Fr, froude_by_parts=Fr_parts,
                          by_parts_identity=identity, tall_gtilde=tall, tall_Vtilde=tall_V,
                          tall_froude=tall_Fr)


class JopFromEmpirical(NamedTuple):
    """Eq. 15 (constant B) with the empirical H_stop of Eq. 14: the Jop rheology (Eq. 3)."""

    I_loc: sp.Expr  #: d/(B H_stop_emp(mu)), simplified to I0 (mu - mu_s)/(mu2 - mu)
    I0: sp.Expr  #: d/(B L0)
    mu_loc: sp.Expr  #: the inverse, mu_s + Delta mu/(I0/I + 1) with I0 = d/(B L0)


@cache
def jop_from_empirical_hstop() -> JopFromEmpirical:
    """The paper's historical remark (Jop et al. 2005, App. A): Eqs. 14 + 15 give Eq. 3.

    ``I = d/(B H_stop)`` with ``H_stop = L0((mu2 - mu_s)/(tan theta - mu_s) - 1)``
    simplifies to ``I0 (mu - mu_s)/(mu2 - mu)`` with ``I0 = d/(B L0)``, whose inverse is
    Eq. 3.
    """
    hs_emp = paper_forms()["eq14"].subs(theta, sp.atan(mu))
    I_loc = sp.factor(sp.simplify(inertial_number_from_hstop().I_with_B.subs(H_stop, hs_emp)))
    I0_expr = sp.simplify(I_loc * (mu2 - mu) / (mu - mu_s))
    m = sp.Symbol("m", positive=True)
    sols = sp.solve(sp.Eq(I_loc.subs(mu, m), I), m)
    mu_loc = sp.simplify(sols[0]) if len(sols) == 1 else sp.nan
    return JopFromEmpirical(I_loc=I_loc, I0=I0_expr, mu_loc=mu_loc)


@cache
def steady_coefficients_expression(rheology: str) -> tuple[sp.Expr, sp.Expr]:
    """Coefficients ``(a, b_coef)`` of ``g'' + a g - b_coef g^2/sqrt(z + z_top) = 0``.

    Lengths in ``d`` and ``g`` in ``sqrt(G/d)``: substitute ``z = d zhat``,
    ``g = sqrt(G/d) ghat`` and ``P = phi rho_s G (z + z_top) cos theta`` into the steady
    unified dynamics and divide by ``A^2 sqrt(G/d)`` (the coefficient of ``ghat''``); then
    ``a = k I_loc/A^2`` and ``b_coef = k mu/(A^2 sqrt(phi cos theta))``.  For the
    consistent rheology ``d`` is set to 1 (``H_stop`` in grain diameters).
    """
    zh, zth, gh, gpp = sp.symbols("zhat zhat_top ghat ghat_pp", positive=True)
    I_loc, k = inverse_local_rheology(rheology), rate_k(rheology)
    # g_zz = sqrt(G/d) ghat''/d^2 ; the equation is then divided by A^2 sqrt(G/d)
    rhs = _unified_rhs(I_loc, k, sp.sqrt(G / d) * gh, sp.sqrt(G / d) * gpp / d**2)
    pressure = incline_pressure(d * zth).subs(z, d * zh).subs(sp.cos(theta), _cos_theta)
    rhs = sp.expand(rhs.subs(P, pressure) / (A**2 * sp.sqrt(G / d)))
    if not _is_zero(rhs.coeff(gpp) - 1):  # pragma: no cover
        raise RuntimeError("unexpected normalisation")
    a_coef = sp.factor(rhs.coeff(gh, 1).subs(gpp, 0))
    b_coef = sp.factor(-rhs.coeff(gh, 2) * sp.sqrt(zh + zth)).subs(_cos_theta, sp.cos(theta))
    if rheology == "consistent":
        a_coef, b_coef = a_coef.subs(d, 1), b_coef.subs(d, 1)
    return a_coef, b_coef


# ---------------------------------------------------------------------------
# The paper's printed forms (references only)
# ---------------------------------------------------------------------------
@cache
def paper_forms() -> dict[str, sp.Expr]:
    """The paper's printed expressions, transcribed *only* to compare against.

    Keys: ``eq4_gloc`` (g_loc of Eq. 4, the symbol ``I`` standing for ``mu_loc^-1(mu)``),
    ``eq5``, ``eq6``, ``eq7``,
    ``eq8``, ``eq10`` (g(z, t)), ``eq10_exponent`` (sigma), ``eq11``, ``eq12``
    (``H^(3/2) - z^(3/2)``, up to a factor), ``eq13`` (Fr), ``eq14``, ``eq15``
    (first line), ``eq15_B`` (second line), ``eq16``, ``eq17``, ``eq18``, ``eq3``.
    Dynamics are right-hand sides of ``t0 g_t = ...`` with ``g = g(z, t)``; Eq. 18 is the
    right-hand side of ``0 = ...`` in ``gtilde(ztilde)`` and ``R``.
    """
    dmu = mu2 - mu_s
    gg = g(z, t)
    tan = sp.tan(theta)
    sqrt_rho = sp.sqrt(rho_s * d**2 / P)
    ex10 = -sp.pi**2 * A**2 * d**2 / (4 * H**2) + dmu * (tan - mu_s) / (mu2 - tan)
    gt = gtilde(ztilde)
    return {
        "eq3": mu_s + dmu / (I0 / I + 1),
        "eq4_gloc": I * sp.sqrt(P / (rho_s * d**2)) / mu,  # I stands for mu_loc^-1(mu)
        "eq5": A * d / sp.sqrt(sp.Abs(mu - mu_s)),
        "eq6": A**2 * d**2 * gg.diff(z, 2) - (mu_s - mu) * gg - b * sqrt_rho * mu * gg**2,
        "eq7": A**2 * d**2 * gg.diff(z, 2) - dmu * ((mu_s - mu) / (mu2 - mu)) * gg
        - b * sqrt_rho * mu * gg**2,
        "eq8": A * sp.sqrt((mu2 - mu) / (dmu * sp.Abs(mu - mu_s))) * d,
        "eq10": C * sp.exp(ex10 * t / t0) * sp.cos(sp.pi * z / (2 * H)),
        "eq10_exponent": ex10,
        "eq11": sp.pi * A * d / 2 * sp.sqrt((mu2 - tan) / (dmu * (tan - mu_s))),
        "eq12": H**sp.Rational(3, 2) - z**sp.Rational(3, 2),
        "eq13": beta * H / H_stop,
        "eq14": L0 * (dmu / (tan - mu_s) - 1),
        "eq15": 5 * beta / (2 * sp.sqrt(phi * sp.cos(sp.atan(mu)))) * d / H_stop,
        "eq15_B": d / (B * H_stop),
        "eq16": 2 * sp.sqrt(dmu) / (sp.pi * A * B) * sp.sqrt((mu - mu_s) / (mu2 - mu)),
        "eq17": A**2 * d**2 * gg.diff(z, 2) + sp.pi**2 * A**2 / 4
        * ((d / H_stop) ** 2 * gg - B * sqrt_rho * (d / H_stop) * mu * gg**2),
        "eq18": gt.diff(ztilde, 2) + sp.pi**2 / 4 * R**2
        * (gt - 2 / (5 * beta) * sp.sqrt(1 / ztilde) * gt**2),
    }


# ---------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------
def _mu_of_theta(expr: sp.Expr) -> sp.Expr:
    return sp.sympify(expr).subs(theta, sp.atan(mu))


def _check_dynamics(rheology: str, key: str) -> bool:
    rhs = full_dynamics(rheology).rhs
    printed = paper_forms()[key]
    if rheology == "consistent":
        printed = printed.subs(H_stop, hstop_expression("jop"))
    return _same(rhs, printed, _FLOWING)


def _check_linear_part(rheology: str, key: str) -> bool:
    printed = paper_forms()[key]
    if rheology == "consistent":
        printed = printed.subs(H_stop, hstop_expression("jop"))
    printed_lin = sp.expand(printed).coeff(g(z, t), 1) * g(z, t) + A**2 * d**2 * g(z, t).diff(
        z, 2
    )
    return _same(linearised_dynamics(rheology).rhs, printed_lin, _FLOWING)


def _check_mode_solves_pde(rheology: str) -> bool:
    m = linear_mode(rheology)
    lin = linearised_dynamics(rheology)
    res = (lin.lhs - lin.rhs).subs(g(z, t), m.solution).doit()
    ok_pde = _is_zero(res)
    ok_bc = _is_zero(m.solution.diff(z).subs(z, 0)) and _is_zero(m.solution.subs(z, H))
    return ok_pde and ok_bc


def _check_eigenvalues() -> bool:
    m = vertical_eigenproblem()
    lowest = -(sp.pi / (2 * H)) ** 2
    return _same(m.lam, lowest) and all(
        sp.simplify(e - lowest).is_nonpositive for e in m.eigenvalues
    ) and _same(m.mode, sp.cos(sp.pi * z / (2 * H)))


def _check_xi_branches(rheology: str) -> bool:
    red = steady_only_reduction(rheology)
    xi = xi_expression(rheology)
    ok = _same(xi, red.xi_flowing, _FLOWING)
    if red.xi_static is not None:
        ok = ok and _same(xi, red.xi_static, _STATIC)
    return ok


def _check_hstop_is_pi_half_xi(rheology: str) -> bool:
    return _same(hstop_expression(rheology), sp.pi / 2 * xi_expression(rheology), _FLOWING)


def _check_gloc(rheology: str) -> bool:
    printed = paper_forms()["eq4_gloc"].subs(I, inverse_local_rheology(rheology))
    return _same(steady_only_reduction(rheology).g_loc, printed, _FLOWING)


def _check_eq5_limit() -> bool:
    """Footnote: Eq. 8 tends to Eq. 5 as mu2 -> infinity (printed and derived)."""
    forms = paper_forms()
    ok = True
    for xi8, xi5 in ((forms["eq8"], forms["eq5"]),
                     (xi_expression("jop"), xi_expression("linear"))):
        lim = sp.limit(xi8, mu2, sp.oo)
        ok = ok and _same(lim, xi5, _FLOWING) and _same(lim, xi5, _STATIC)
    return ok


def _check_eq7_to_eq6() -> bool:
    """Eq. 7 tends to Eq. 6 as mu2 -> infinity at fixed b (derived and printed)."""
    lim = sp.limit(sp.expand(full_dynamics("jop").rhs), mu2, sp.oo)
    lim_printed = sp.limit(sp.expand(paper_forms()["eq7"]), mu2, sp.oo)
    return _same(lim, full_dynamics("linear").rhs) and _same(lim_printed, paper_forms()["eq6"])


def _check_bagnold_profile() -> bool:
    bag = inertial_number_from_hstop()
    ratio = sp.simplify(bag.velocity / paper_forms()["eq12"])
    return ratio.has(z) is False and _same(
        bag.froude, sp.Rational(2, 5) * I * sp.sqrt(phi * sp.cos(theta)) * H / d
    )


def _check_eq15() -> bool:
    bag = inertial_number_from_hstop()
    forms = paper_forms()
    return _same(_mu_of_theta(bag.I), forms["eq15"]) and _same(
        bag.I_with_B.subs(B, bag.B), bag.I
    )


def _check_eq16() -> bool:
    return _same(consistent_rheology().I_loc, paper_forms()["eq16"], _FLOWING)


def _check_eq16_onset() -> bool:
    """Eq. 16 inverted has d mu_loc/dI = 0 at I = 0 and runs from mu_s to mu2."""
    m = consistent_rheology().mu_loc
    slope0 = sp.limit(sp.diff(m, I), I, 0, "+")
    return (
        _same(m.subs(I, 0), mu_s)
        and slope0 == 0
        and _same(sp.limit(m, I, sp.oo), mu2)
        and _same(consistent_rheology().I_loc.subs(mu, m), I, {mu2: mu_s + _y})
    )


def _check_k_consistent() -> bool:
    k = consistent_rheology().k
    return _same(k, sp.pi**2 * A**2 * B * d / (4 * hstop_expression("jop")), _FLOWING)


def _check_same_source() -> bool:
    return _same(_source("consistent"), _source("jop"), _FLOWING)


def _check_hstop_consistent() -> bool:
    return _same(hstop_expression("consistent"), hstop_expression("jop"), _FLOWING)


def _check_eq17_symbolic_hstop() -> bool:
    return _same(consistent_rheology().rhs_in_hstop, paper_forms()["eq17"])


def _check_eq18() -> bool:
    return _same(scaled_problem(True), paper_forms()["eq18"])


def _check_eq18_constant_B() -> bool:
    gt = gtilde(ztilde)
    expected = gt.diff(ztilde, 2) + sp.pi**2 / 4 * R**2 * (
        gt - B / sp.sqrt(phi * sp.cos(theta)) / sp.sqrt(ztilde) * gt**2
    )
    return _same(scaled_problem(False), expected)


def _check_velocity() -> bool:
    vf = velocity_and_froude()
    expected = sp.sqrt(G * H) * (H / H_stop) * sp.Integral(gtilde(_s), (_s, z / H, 1))
    # compare v(z) and sqrt(G H) Vtilde(z/H) as integrals of an undefined function
    lhs = sp.simplify(vf.velocity)
    ok_general = _is_zero(lhs - sp.simplify(expected))
    # and with a test fluidity containing half-integer powers (like the real solutions)
    test_g = sum(c * _s ** sp.Rational(i, 2) for i, c in enumerate(_c))
    v_test = lhs.replace(gtilde, sp.Lambda(_s, test_g)).doit()
    V_test = (sp.sqrt(G * H) * vf.Vtilde.subs(R, H / H_stop)).subs(ztilde, z / H)
    V_test = V_test.replace(gtilde, sp.Lambda(_s, test_g)).doit()
    return ok_general and _is_zero(v_test - V_test)


def _check_froude_by_parts() -> bool:
    vf = velocity_and_froude()
    ok_identity = _is_zero(vf.by_parts_identity)
    ok_boundary = _is_zero(vf.Vtilde.subs(ztilde, 1))
    test_g = sum(c * _s ** sp.Rational(i, 2) for i, c in enumerate(_c))
    lam_g = sp.Lambda(_s, test_g)
    ok_test = _is_zero(vf.froude.replace(gtilde, lam_g).doit()
                       - vf.froude_by_parts.replace(gtilde, lam_g).doit())
    return ok_identity and ok_boundary and ok_test


def _check_tall_layer() -> bool:
    vf = velocity_and_froude()
    ok_g = _same(vf.tall_gtilde, sp.Rational(5, 2) * beta * sp.sqrt(ztilde))
    ok_fr = _same(vf.tall_froude, paper_forms()["eq13"].subs(H, R * H_stop))
    ok_bag = sp.simplify(vf.tall_Vtilde / (1 - ztilde ** sp.Rational(3, 2))).has(ztilde) is False
    # the local fluidity g_loc with I of Eq. 15, scaled, is the same profile
    g_loc = steady_only_reduction("consistent").g_loc
    g_loc = g_loc.subs(B, inertial_number_from_hstop().B).subs(P, incline_pressure())
    g_loc = (g_loc * mu / sp.sqrt(G * H)).subs(_FLOWING)
    hs = hstop_expression("jop").subs(_FLOWING)
    scaled_loc = (g_loc * hs).subs(z, H * ztilde)
    ok_loc = _same(scaled_loc, sp.Rational(5, 2) * beta * sp.sqrt(ztilde))
    return ok_g and ok_fr and ok_bag and ok_loc


def _check_jop_from_empirical() -> bool:
    res = jop_from_empirical_hstop()
    forms = paper_forms()
    return (
        _same(res.I_loc, d / (B * L0) * (mu - mu_s) / (mu2 - mu))
        and _same(res.I0, d / (B * L0))
        and _same(res.mu_loc, forms["eq3"].subs(I0, d / (B * L0)))
    )


def _check_jop_inverse() -> bool:
    return _same(inverse_local_rheology("jop"), sp.solve(
        sp.Eq(paper_forms()["eq3"].subs(I0, (mu2 - mu_s) / b), mu), I)[0])


def _check_steady_coefficients(rheology: str) -> bool:
    a_c, b_c = steady_coefficients_expression(rheology)
    src = _source(rheology)
    k = rate_k(rheology)
    if rheology == "consistent":
        src, k = src.subs(d, 1), k.subs(d, 1)
    return _same(a_c, src / A**2, _FLOWING) and _same(
        b_c, k * mu / (A**2 * sp.sqrt(phi * sp.cos(theta))), _FLOWING
    )


CHECKS: dict[str, Callable[[], bool]] = {
    "eq6_full_dynamics_linear": lambda: _check_dynamics("linear", "eq6"),
    "eq7_full_dynamics_jop": lambda: _check_dynamics("jop", "eq7"),
    "eq17_full_dynamics_consistent": lambda: _check_dynamics("consistent", "eq17"),
    "eq17_with_symbolic_hstop": _check_eq17_symbolic_hstop,
    "eq6_linearised": lambda: _check_linear_part("linear", "eq6"),
    "eq7_linearised": lambda: _check_linear_part("jop", "eq7"),
    "eq17_linearised": lambda: _check_linear_part("consistent", "eq17"),
    "eq7_to_eq6_as_mu2_to_infinity": _check_eq7_to_eq6,
    "eq3_inverse_is_jop_I_loc": _check_jop_inverse,
    "eq10_lowest_eigenvalue_and_mode": _check_eigenvalues,
    "eq10_exponent": lambda: _same(linear_mode_growth_rate("jop"),
                                   _mu_of_theta(paper_forms()["eq10_exponent"])),
    "eq10_solution_printed": lambda: _same(linear_mode("jop").solution,
                                           _mu_of_theta(paper_forms()["eq10"])),
    "eq10_mode_solves_pde_linear": lambda: _check_mode_solves_pde("linear"),
    "eq10_mode_solves_pde_jop": lambda: _check_mode_solves_pde("jop"),
    "eq10_mode_solves_pde_consistent": lambda: _check_mode_solves_pde("consistent"),
    "eq11_hstop_jop": lambda: _same(hstop_expression("jop"),
                                    _mu_of_theta(paper_forms()["eq11"]), _FLOWING),
    "hstop_linear": lambda: _same(hstop_expression("linear"),
                                  sp.pi * A * d / 2 / sp.sqrt(mu - mu_s), _FLOWING),
    "hstop_consistent_is_eq11": _check_hstop_consistent,
    "eq4_gloc_linear": lambda: _check_gloc("linear"),
    "eq4_gloc_jop": lambda: _check_gloc("jop"),
    "eq4_gloc_consistent": lambda: _check_gloc("consistent"),
    "eq5_xi_linear": lambda: _same(xi_expression("linear"), paper_forms()["eq5"], _FLOWING)
    and _same(xi_expression("linear"), paper_forms()["eq5"], _STATIC),
    "eq8_xi_jop": lambda: _same(xi_expression("jop"), paper_forms()["eq8"], _FLOWING)
    and _same(xi_expression("jop"), paper_forms()["eq8"], _STATIC),
    "footnote_xi_consistent_is_eq8": lambda: _same(xi_expression("consistent"),
                                                   paper_forms()["eq8"], _FLOWING),
    "eq8_to_eq5_as_mu2_to_infinity": _check_eq5_limit,
    "xi_steady_only_reduction_linear": lambda: _check_xi_branches("linear"),
    "xi_steady_only_reduction_jop": lambda: _check_xi_branches("jop"),
    "xi_steady_only_reduction_consistent": lambda: _check_xi_branches("consistent"),
    "hstop_pi_half_xi_linear": lambda: _check_hstop_is_pi_half_xi("linear"),
    "hstop_pi_half_xi_jop": lambda: _check_hstop_is_pi_half_xi("jop"),
    "hstop_pi_half_xi_consistent": lambda: _check_hstop_is_pi_half_xi("consistent"),
    "eq12_bagnold_profile_and_froude": _check_bagnold_profile,
    "eq15_inertial_number": _check_eq15,
    "eq16_consistent_rheology": _check_eq16,
    "eq16_inverse_flat_at_onset": _check_eq16_onset,
    "eq17_rate_k": _check_k_consistent,
    "eq17_same_linear_term_as_eq7": _check_same_source,
    "eq18_scaled_problem": _check_eq18,
    "eq18_constant_B_variant": _check_eq18_constant_B,
    "eq19_velocity": _check_velocity,
    "eq20_froude_by_parts": _check_froude_by_parts,
    "tall_layer_froude_beta_R": _check_tall_layer,
    "eq14_eq15_give_eq3": _check_jop_from_empirical,
    "steady_coefficients_linear": lambda: _check_steady_coefficients("linear"),
    "steady_coefficients_jop": lambda: _check_steady_coefficients("jop"),
    "steady_coefficients_consistent": lambda: _check_steady_coefficients("consistent"),
}


@cache
def run_check(name: str) -> bool:
    """Run (once; the result is cached) the check ``name`` of :data:`CHECKS`."""
    if name not in CHECKS:
        raise ValueError(f"check = {name!r} is not one of the names in CHECKS")
    return bool(CHECKS[name]())


def check_all() -> dict[str, bool]:
    """Run every comparison of :data:`CHECKS` (derived vs printed, or identities).

    Returns
    -------
    dict[str, bool]
        Check name -> True if the difference simplified to zero (or the identity held).
    """
    return {name: run_check(name) for name in CHECKS}


# ---------------------------------------------------------------------------
# Numeric (lambdified) versions
# ---------------------------------------------------------------------------
#: argument order of every function returned by :func:`lambdified` (``d = 1``)
NUMERIC_ARGS: tuple[str, ...] = ("mu", "A", "mu_s", "mu2", "b", "phi", "B")
_NUMERIC_SYMBOLS = (mu, A, mu_s, mu2, b, phi, B)

#: quantities understood by :func:`lambdified`
QUANTITIES: tuple[str, ...] = ("hstop", "xi", "source", "I_loc", "k", "steady_a", "steady_b")


@cache
def _quantity(quantity: str, rheology: str) -> sp.Expr:
    _check_name(rheology)
    if quantity == "hstop":
        expr = hstop_expression(rheology)
    elif quantity == "xi":
        expr = xi_expression(rheology)
    elif quantity == "source":
        expr = _source(rheology)
    elif quantity == "I_loc":
        expr = inverse_local_rheology(rheology)
    elif quantity == "k":
        expr = rate_k(rheology)
    elif quantity == "steady_a":
        expr = steady_coefficients_expression(rheology)[0]
    elif quantity == "steady_b":
        expr = steady_coefficients_expression(rheology)[1]
    else:
        raise ValueError(f"quantity = {quantity!r} is not one of {', '.join(QUANTITIES)}")
    return _mu_of_theta(expr).subs(d, 1)


@cache
def lambdified(quantity: str, rheology: str) -> Callable[..., object]:
    """A NumPy function ``f(mu, A, mu_s, mu2, b, phi, B)`` of a derived quantity (``d = 1``).

    Parameters
    ----------
    quantity : str
        One of :data:`QUANTITIES`: ``hstop`` and ``xi`` (in ``d``), ``source`` (``k I_loc``),
        ``I_loc``, ``k``, ``steady_a``, ``steady_b`` (:func:`steady_coefficients_expression`,
        with ``theta = arctan mu``).
    rheology : {"linear", "jop", "consistent"}
        For "consistent", ``B`` is an argument: pass a constant or
        ``B_exact_function()(mu, phi, beta)``.  Unused arguments are ignored.
    """
    raw = sp.lambdify(_NUMERIC_SYMBOLS, _quantity(quantity, rheology), modules="numpy")

    def f(*args: float | np.ndarray) -> float | np.ndarray:
        out = np.asarray(raw(*args), dtype=float)
        shape = np.broadcast_shapes(*(np.shape(a) for a in args))
        return np.broadcast_to(out, shape).copy() if shape else float(out)

    f.__doc__ = f"{quantity} of the {rheology} rheology, f{NUMERIC_ARGS} (d = 1)"
    return f


def hstop_function(rheology: str) -> Callable[..., object]:
    """``H_stop/d`` as ``f(mu, A, mu_s, mu2, b, phi, B)`` (Eq. 11; see :func:`lambdified`)."""
    return lambdified("hstop", rheology)


def xi_function(rheology: str) -> Callable[..., object]:
    """``xi/d`` as ``f(mu, A, mu_s, mu2, b, phi, B)`` (Eqs. 5, 8; see :func:`lambdified`)."""
    return lambdified("xi", rheology)


@cache
def B_exact_function() -> Callable[..., object]:
    """``B(mu, phi, beta) = 2 sqrt(phi cos(arctan mu))/(5 beta)`` (Eq. 15) for NumPy."""
    return sp.lambdify((mu, phi, beta), B_exact(True), modules="numpy")


@cache
def hstop_empirical_function() -> Callable[..., object]:
    """Eq. 14 as ``f(theta_rad, mu_s, mu2, L0)`` for NumPy (the printed empirical fit)."""
    return sp.lambdify((theta, mu_s, mu2, L0), paper_forms()["eq14"], modules="numpy")
