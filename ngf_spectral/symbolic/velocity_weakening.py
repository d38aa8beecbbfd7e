"""SymPy derivation of the velocity-weakening dynamics and its reduction to Eq. 7 (issue 13).

Model inputs (:mod:`ngf_spectral.model.velocity_weakening`): the local law
``mu_loc(I) = mu_s + Delta mu I/(I0 + I) - alpha x/(1 + x)^2``, ``x = I/I_w``,
and the dynamics ``t0 g_t = A^2 d^2 g_zz + Pf(mu, I_g) g (mu - mu_loc(I_g))``
with ``Pf = b (I0 + I_g)/(mu2 - mu)``, ``I_g = mu g sqrt(rho_s d^2/P)``.

:func:`derivation` returns the derived objects and :func:`check_all` the
identities, each a difference that must simplify to zero:

* ``reduces_to_eq7``: at ``alpha = 0`` the right-hand side *is* the paper's
  printed Eq. 7 (transcribed in :func:`ngf_spectral.symbolic.equations.paper_forms`);
* ``jop_identity``: ``mu - mu_J(I) = (mu2 - mu)(I_loc - I)/(I0 + I)`` (why the
  prefactor is ``Pf``);
* ``rest_linearisation``: ``d RHS/dg`` at ``g = 0`` is Jop's ``k I_loc`` for
  every ``alpha`` (H_start is Eq. 11);
* ``fixed_point_stability``: at a homogeneous fixed point ``mu_loc(I*) = mu``
  the local growth rate is ``-Pf g mu_loc'(I*) dI/dg``: stable iff ``mu_loc' > 0``;
* ``quadratic_coefficient``: ``(1/2) d^2 RHS/dg^2`` at ``g = 0`` equals
  ``b (mu - mu2 + alpha I0/I_w) mu sqrt(rho_s d^2/P)/(mu2 - mu)`` -- the
  normal-form coefficient's integrand (its sign decides sub/supercritical);
* ``solver_form``: in the solver's variables (lengths in d, g in sqrt(G/d),
  ``P = phi rho_s G cos(theta) s^2 d``, i.e. ``I = c_I g/s``) ``RHS/A^2``
  equals ``K g h(I)`` of :class:`~ngf_spectral.model.velocity_weakening.VelocityWeakeningTerm`.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ngf_spectral.symbolic.equations import (
    A,
    G,
    P,
    b,
    d,
    mu,
    mu2,
    mu_s,
    paper_forms,
    phi,
    rho_s,
    t,
    theta,
    z,
)

__all__ = ["alpha", "I_w", "Ig", "gs", "s", "c_I", "derivation", "check_all"]

alpha, I_w = sp.symbols("alpha I_w", positive=True)
Ig = sp.Symbol("I_g", nonnegative=True)
gs = sp.Symbol("g", nonnegative=True)
s, c_I = sp.symbols("s c_I", positive=True)


@cache
def derivation() -> dict[str, sp.Expr]:
    """The derived expressions: ``mu_loc``, ``prefactor``, ``rhs`` (of ``t0 g_t``), ``f2``, ``solver_f``."""
    dmu = mu2 - mu_s
    I0 = dmu / b
    x = Ig / I_w
    mu_loc = mu_s + dmu * Ig / (I0 + Ig) - alpha * x / (1 + x) ** 2
    pref = b * (I0 + Ig) / (mu2 - mu)
    gg = sp.Function("g")(z, t)
    I_of_g = mu * gg * sp.sqrt(rho_s * d**2 / P)
    rhs = A**2 * d**2 * gg.diff(z, 2) + (pref * gg * (mu - mu_loc)).subs(Ig, I_of_g)
    local = (pref * gs * (mu - mu_loc)).subs(Ig, mu * gs * sp.sqrt(rho_s * d**2 / P))
    f2 = sp.diff(local, gs, 2).subs(gs, 0) / 2
    K = b / (A**2 * (mu2 - mu))
    h = (I0 + Ig) * (mu - mu_loc)
    solver_f = K * gs * h.subs(Ig, c_I * gs / s)
    return {"mu_loc": mu_loc, "prefactor": pref, "rhs": rhs, "local": local, "f2": f2, "solver_f": solver_f,
            "h": h, "I0": I0}


def _zero(expr: sp.Expr) -> bool:
    return sp.simplify(sp.together(sp.expand(expr))) == 0


@cache
def check_all() -> dict[str, bool]:
    """Every identity of the module docstring, True when its difference simplifies to zero."""
    D = derivation()
    dmu = mu2 - mu_s
    I0 = D["I0"]
    mu_J = mu_s + dmu * Ig / (I0 + Ig)
    I_loc = I0 * (mu - mu_s) / (mu2 - mu)
    eq7 = paper_forms()["eq7"]
    out: dict[str, bool] = {}
    out["reduces_to_eq7"] = _zero(D["rhs"].subs(alpha, 0) - eq7)
    out["jop_identity"] = _zero((mu - mu_J) - (mu2 - mu) * (I_loc - Ig) / (I0 + Ig))
    lin = sp.diff(D["local"], gs).subs(gs, 0)
    out["rest_linearisation"] = _zero(lin - b * I_loc)
    # fixed point: the local growth rate d/dg [Pf g (mu - mu_loc(I(g)))] where mu = mu_loc(I*)
    Istar = sp.Symbol("I_star", positive=True)
    kI = sp.Symbol("k_I", positive=True)  # dI/dg
    expr = D["prefactor"].subs(Ig, kI * gs) * gs * (mu - D["mu_loc"].subs(Ig, kI * gs))
    rate = sp.diff(expr, gs).subs(gs, Istar / kI)
    rate_at_fp = rate.subs(mu, D["mu_loc"].subs(Ig, Istar))
    expected = -D["prefactor"].subs(Ig, Istar).subs(mu, D["mu_loc"].subs(Ig, Istar)) * Istar * \
        sp.diff(D["mu_loc"], Ig).subs(Ig, Istar)
    out["fixed_point_stability"] = _zero(rate_at_fp - expected)
    c = mu * sp.sqrt(rho_s * d**2 / P)
    out["quadratic_coefficient"] = _zero(D["f2"] - b * (mu - mu2 + alpha * I0 / I_w) * c / (mu2 - mu))
    # solver variables: g = g_hat sqrt(G/d), P = phi rho_s G cos(theta) d s^2 (z in d); time in t0, /A^2
    ghat = gs
    P_solver = phi * rho_s * G * sp.cos(theta) * d * s**2
    local_solver = D["local"].subs(P, P_solver).subs(gs, ghat * sp.sqrt(G / d)) / sp.sqrt(G / d) / A**2
    cI = mu / sp.sqrt(phi * sp.cos(theta))
    out["solver_form"] = _zero(local_solver - D["solver_f"].subs(c_I, cI))
    return out
