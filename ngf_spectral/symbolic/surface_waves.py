"""SymPy derivation of the linearised free-surface problem of :mod:`ngf_spectral.solvers.surface_waves`.

From the full 2D equations (module docstring there: momentum, incompressibility,
``sigma' = 2 (p/g) D``, ``gammadot = sqrt(2 D:D)``, ``mu = gammadot/g``, ``I = gammadot/sqrt(p)``
and the unified fluidity equation with a general ``k(mu)``, ``I_loc(mu)``), perturbed by
``eps q(z) exp(i k x + lambda t)`` about ``U(z), P(z), G(z)`` with ``U_z < 0``, this module
derives, by differentiating in ``eps`` at 0:

* the first-order system ``f_z = ...`` for ``(u, v, T, N, g, w)`` (:func:`first_order_system`),
  ``T`` and ``N`` the perturbations of ``sigma'_xz`` and ``-p + sigma'_zz``;
* the surface rows at the displaced surface ``z = -h`` (:func:`surface_rows`): the two
  traction components (the ambient traction a fixed vector, the weight of the ``z_top``
  overburden), the kinematic condition and the Robin fluidity condition.

The tests evaluate these expressions at collocation points and compare them with the
rows of :func:`ngf_spectral.solvers.surface_waves.assemble` (row sums over each field's
block recover a row's coefficient: resampling reproduces constants, differentiation kills them).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

__all__ = ["SYMBOLS", "first_order_system", "surface_rows", "check_momentum", "BASE_SYMBOLS"]

x, z, t, eps = sp.symbols("x z t epsilon", real=True)
k, lam = sp.symbols("k lambda")
phi, phi_i, theta, A, T0, P_top = sp.symbols("phi phi_i theta A T0 P_top", positive=True)
c_g, c_n = sp.symbols("c_g c_n", real=True)
# base-state values at a depth, and derivatives
U0, Uz, G0, Gz, Gzz, P0, Pz = sp.symbols("U0 U_z G0 G_z G_zz P0 P_z", real=True)
kk, dk, Iloc, dIloc = sp.symbols("k_mu dk_dmu I_loc dIloc_dmu", real=True)
# perturbation values and z-derivatives at a depth
u1, v1, p1, g1, T1, N1, w1, h = sp.symbols("u1 v1 p1 g1 T1 N1 w1 h")
u1z, v1z, p1z, g1z, g1zz, u1zz, v1zz, T1z, N1z, w1z = sp.symbols("u1z v1z p1z g1z g1zz u1zz v1zz T1z N1z w1z")

SYMBOLS = {"k": k, "lambda": lam, "phi": phi, "phi_i": phi_i, "theta": theta, "A": A, "T0": T0, "P_top": P_top}
BASE_SYMBOLS = {"U0": U0, "U_z": Uz, "G0": G0, "G_z": Gz, "G_zz": Gzz, "P0": P0, "P_z": Pz, "k_mu": kk,
                "dk_dmu": dk, "I_loc": Iloc, "dIloc_dmu": dIloc}


def _fields() -> tuple[dict[str, sp.Expr], sp.Expr]:
    """Full fields ``base + eps * mode * exp(i k x + lambda t)`` as functions of (x, z, t)."""
    E = sp.exp(sp.I * k * x + lam * t)
    Uf, Pf, Gf = sp.Function("U")(z), sp.Function("P")(z), sp.Function("G")(z)
    uh, vh, ph, gh = (sp.Function(n)(z) for n in ("uh", "vh", "ph", "gh"))
    return {"u": Uf + eps * uh * E, "v": eps * vh * E, "p": Pf + eps * ph * E, "g": Gf + eps * gh * E,
            "U": Uf, "P": Pf, "G": Gf, "uh": uh, "vh": vh, "ph": ph, "gh": gh}, E


def _to_symbols(expr: sp.Expr, f: dict[str, sp.Expr]) -> sp.Expr:
    """Replace the functions of z by point symbols (values and derivatives)."""
    subs = []
    for fun, names in ((f["uh"], (u1, u1z, u1zz)), (f["vh"], (v1, v1z, v1zz)), (f["ph"], (p1, p1z, None)),
                       (f["gh"], (g1, g1z, g1zz)), (f["U"], (U0, Uz, None)), (f["G"], (G0, Gz, Gzz)),
                       (f["P"], (P0, Pz, None))):
        for order in (2, 1):
            if names[order] is not None:
                subs.append((sp.Derivative(fun, (z, order)), names[order]))
        subs.append((fun, names[0]))
    return sp.expand(expr.subs(subs))


@cache
def _linearised() -> dict[str, sp.Expr]:
    """Linearised stresses, momentum residuals and fluidity residual (point symbols)."""
    f, E = _fields()
    u, v, p, g = f["u"], f["v"], f["p"], f["g"]
    Dxx, Dzz, Dxz = sp.diff(u, x), sp.diff(v, z), (sp.diff(u, z) + sp.diff(v, x)) / 2
    gd2 = 2 * (Dxx**2 + Dzz**2 + 2 * Dxz**2)
    gd0 = -sp.diff(f["U"], z)  # U_z < 0: the base shear rate is -U_z
    gd1 = sp.diff(gd2, eps).subs(eps, 0) / (2 * gd0)  # the eps-derivative of sqrt(gd2)
    gd = gd0 + eps * gd1  # first order is all that is kept
    sxx, szz, sxz = (2 * p / g * D for D in (Dxx, Dzz, Dxz))
    mu_f = gd / g
    I_f = gd / sp.sqrt(p)
    # F = k(mu) g (I_loc(mu) - I) linearised about mu0 = tan theta with the rheology's slopes
    mu0 = sp.tan(theta)
    mu_lin = mu0 + eps * sp.diff(mu_f, eps).subs(eps, 0)
    k_lin = kk + dk * (mu_lin - mu0)
    Il_lin = Iloc + dIloc * (mu_lin - mu0)
    F = k_lin * g * (Il_lin - I_f)
    xmom = (phi_i * (sp.diff(u, t) + u * sp.diff(u, x) + v * sp.diff(u, z))
            + sp.diff(p, x) - sp.diff(sxx, x) - sp.diff(sxz, z) - phi * sp.sin(theta))
    zmom = (phi_i * (sp.diff(v, t) + u * sp.diff(v, x) + v * sp.diff(v, z))
            + sp.diff(p, z) - sp.diff(sxz, x) - sp.diff(szz, z) - phi * sp.cos(theta))
    flu = T0 * (sp.diff(g, t) + u * sp.diff(g, x) + v * sp.diff(g, z)) - A**2 * (
        sp.diff(g, x, 2) + sp.diff(g, z, 2)) - F
    out = {}
    for name, ex in (("sxx", sxx), ("szz", szz), ("sxz", sxz), ("xmom", xmom), ("zmom", zmom), ("flu", flu),
                     ("cont", sp.diff(u, x) + sp.diff(v, z))):
        lin = sp.diff(ex, eps).subs(eps, 0) / E
        out[name] = _to_symbols(sp.simplify(lin), f)
    return out


@cache
def first_order_system() -> dict[str, sp.Expr]:
    """``{field: d field/dz}`` for u, v, T, N, g, w in terms of (u1, v1, T1, N1, g1, w1, h), base symbols.

    ``T1 = sigma'_xz1``, ``N1 = -p1 + sigma'_zz1`` define ``u1z`` and ``p1``; the x- and
    z-momentum give ``T1z`` and ``N1z`` (their ``d/dz`` of the stresses is ``T1z``, ``N1z`` by
    definition); the fluidity equation gives ``w1z``.
    """
    lin = _linearised()
    v_z = sp.solve(lin["cont"], v1z)[0]
    sol_uz = sp.solve(sp.Eq(T1, lin["sxz"].subs(v1z, v_z)), u1z)[0]
    sol_p = sp.solve(sp.Eq(N1, (-p1 + lin["szz"]).subs(v1z, v_z)), p1)[0]
    # momentum with its z-derivatives of the stresses named T1z, N1z (checked against the full
    # linearised momentum in check_momentum)
    xm = _momentum_with_stress_derivatives()
    T_z = sp.solve(xm["x"], T1z)[0].subs({p1: sol_p, u1z: sol_uz})
    N_z = sp.solve(xm["z"], N1z)[0].subs({p1: sol_p, u1z: sol_uz})
    w_z = sp.solve(lin["flu"].subs({g1zz: w1z, g1z: w1}).subs(v1z, v_z).subs({u1z: sol_uz}).subs(p1, sol_p), w1z)[0]
    return {"u": sp.expand(sol_uz.subs(p1, sol_p)), "v": sp.expand(v_z), "T": sp.expand(T_z),
            "N": sp.expand(N_z), "g": w1, "w": sp.expand(w_z)}


def check_momentum() -> dict[str, sp.Expr]:
    """The full linearised momentum minus its stress-derivative form: must be zero once ``T1z``
    and ``N1z`` are the z-derivatives of ``sigma'_xz1`` and ``(-p + sigma'_zz)1``."""
    lin = _linearised()
    xm = _momentum_with_stress_derivatives()
    f, _ = _fields()
    # d/dz of the stress perturbations, expressed through the point symbols of the second derivatives
    E = sp.exp(sp.I * k * x + lam * t)
    u, v, p, g = f["u"], f["v"], f["p"], f["g"]
    sxz = 2 * p / g * (sp.diff(u, z) + sp.diff(v, x)) / 2
    szz = 2 * p / g * sp.diff(v, z)
    dT = _to_symbols(sp.diff(sp.diff(sxz, eps).subs(eps, 0) / E, z), f)
    dN = _to_symbols(sp.diff(sp.diff(-p + szz, eps).subs(eps, 0) / E, z), f)
    return {"x": sp.simplify(lin["xmom"] - xm["x"].subs(T1z, dT)),
            "z": sp.simplify(lin["zmom"] - xm["z"].subs({N1z: dN, T1: lin["sxz"]}))}


def _momentum_with_stress_derivatives() -> dict[str, sp.Expr]:
    """The linearised momentum equations with ``d sigma'_xz/dz -> T1z`` and ``d(-p + sigma'_zz)/dz -> N1z``."""
    lin = _linearised()
    xm = (phi_i * (lam + sp.I * k * U0) * u1 + phi_i * Uz * v1 + sp.I * k * p1 - sp.I * k * lin["sxx"] - T1z)
    zm = (phi_i * (lam + sp.I * k * U0) * v1 - N1z - sp.I * k * T1)
    return {"x": xm, "z": zm}


@cache
def surface_rows() -> dict[str, sp.Expr]:
    """The surface conditions at ``z = -h`` linearised (each ``= 0``), in terms of the values at z = 0.

    The base state there: ``Sigma0 = [[-P, tau], [tau, -P]]`` with ``tau = -tan theta P`` (depth
    coordinates), ``P(0) = P_top``, ``P_z = phi cos theta``; the ambient traction is the fixed
    vector ``(tan theta, 1) P_top``.  ``T1``, ``N1`` are the perturbation stresses at z = 0.
    """
    ikh = sp.I * k * h
    tau0, tau_z = -sp.tan(theta) * P_top, -sp.tan(theta) * phi * sp.cos(theta)
    P_z = phi * sp.cos(theta)
    Sigma0 = sp.Matrix([[-P_top, tau0], [tau0, -P_top]])
    Sigma0_z = sp.Matrix([[-P_z, tau_z], [tau_z, -P_z]])
    Sigma1 = sp.Matrix([[sp.Symbol("Sxx1"), T1], [T1, N1]])
    n0 = sp.Matrix([0, -1])
    n1 = sp.Matrix([-ikh, 0])  # outward normal (zeta_x, -1) with the surface at zeta = -h exp(i k x + lambda t)
    # (Sigma(0) - h Sigma_z(0) + Sigma1)(n0 + n1) = fixed traction = Sigma0(0) n0, first order:
    trac = (Sigma1 - h * Sigma0_z) * n0 + Sigma0 * n1
    kin = lam * h + sp.I * k * U0 * h + v1
    robin = c_g * (g1 - h * Gz) - c_n * (w1 - h * Gzz)
    return {"x": sp.expand(-trac[0]), "z": sp.expand(-trac[1]), "kinematic": sp.expand(kin),
            "fluidity": sp.expand(robin)}
