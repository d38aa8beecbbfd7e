# %% [markdown]
# # 01 — The stopping height from the linear stability of $g = 0$
#
# Kamrin & Henann (2015), Section 3, Eqs. (6)–(11).  Every dynamical form of the
# nonlocal granular fluidity (NGF) model is one equation (docs/design.md, section 1),
#
# $$ t_0 g_t = A^2 d^2 g_{zz}
#    + k(\mu)\, g\,\bigl(I_{\rm loc}(\mu) - \mu g \sqrt{\rho_s d^2/P}\bigr), $$
#
# with $I_{\rm loc} = \mu_{\rm loc}^{-1}$ the inverse local rheology and $k > 0$ a rate.
# On an incline $\mu = \tan\theta$ is uniform, $z$ runs down from the free surface
# ($z = 0$, $g_z = 0$) to the rough base ($z = H$, $g = 0$).  A layer stops when the
# static state $g = 0$ is stable.  Everything below is derived with SymPy in
# `ngf_spectral.symbolic.equations`; this notebook walks through the steps and asserts the
# conclusions.  Run it as a plain script: `python derivations/01_stopping_height.py`.

# %%
import math

import numpy as np
import sympy as sp

from ngf_spectral import (
    GLASS_BEADS,
    L0_OVER_D_GLASS_BEADS,
    JopRheology,
    LinearRheology,
    hstop_empirical,
)
from ngf_spectral.symbolic import equations as S
from ngf_spectral.symbolic.notebook import check, show

# %% [markdown]
# ## 1. The local rheologies and the unified dynamics
#
# The inverse local rheologies are *solved* from $\mu = \mu_{\rm loc}(I)$: the linear
# fit (Eq. 2) and the Jop fit (Eq. 3), $I_0 = \Delta\mu/b$.  With $k = b$ the unified
# equation expands to the paper's Eq. 6 (linear) and Eq. 7 (Jop); the difference with
# the printed forms simplifies to zero.

# %%
for name in ("linear", "jop"):
    show(f"mu_loc(I), {name}", S.local_rheology(name))
    show(f"I_loc(mu) = mu_loc^-1(mu), {name}", S.inverse_local_rheology(name))
show("Jop dynamics, t0 g_t = RHS, RHS",
     sp.collect(S.full_dynamics("jop").rhs, S.g(S.z, S.t), sp.factor))
check("eq3_inverse_is_jop_I_loc")
check("eq6_full_dynamics_linear")
check("eq7_full_dynamics_jop")
check("eq7_to_eq6_as_mu2_to_infinity")

# %% [markdown]
# ## 2. Linearisation about $g = 0$
#
# The Fréchet derivative of the right-hand side at $g = 0$ ($g \to \epsilon g$,
# $\partial_\epsilon$ at $\epsilon = 0$) drops the $g^2$ term:
# $t_0 g_t = A^2 d^2 g_{zz} + k I_{\rm loc}\, g$.  The coefficient $k I_{\rm loc}$ is the
# "source"; for Jop it is $\Delta\mu(\mu - \mu_s)/(\mu_2 - \mu)$, negative below $\mu_s$.

# %%
for name in ("linear", "jop"):
    show(f"linearised RHS, {name}",
         sp.collect(S.linearised_dynamics(name).rhs, S.g(S.z, S.t), sp.factor))
check("eq6_linearised")
check("eq7_linearised")

# %% [markdown]
# ## 3. Separation of variables
#
# The ansatz $g = e^{\sigma t/t_0} Z(z)$ turns the linear PDE into $Z'' = \lambda Z$ with
# $\lambda = (\sigma - k I_{\rm loc})/(A^2 d^2)$.  `dsolve` gives the general solutions;
# with $Z'(0) = 0$ and $Z(H) = 0$ the $\lambda \ge 0$ cases only admit $Z = 0$, and for
# $\lambda = -\kappa^2$ the boundary-condition matrix is singular when
# $\kappa\cos(\kappa H) = 0$, i.e. $\kappa_n = (2n+1)\pi/(2H)$.  The least stable mode is
# $n = 0$: $\lambda = -(\pi/2H)^2$, $Z = \cos(\pi z/2H)$.

# %%
modes = S.vertical_eigenproblem()
show("separation constant lambda = Z''/Z (Jop)",
     sp.collect(sp.expand(S.linear_mode("jop").separation), S.sigma, sp.factor))
show("eigenvalues found (one period of cos(kappa H) = 0)", modes.eigenvalues)
show("lowest eigenvalue", modes.lam)
show("mode Z(z)", modes.mode)
check("eq10_lowest_eigenvalue_and_mode")

# %% [markdown]
# ## 4. Growth rate (Eq. 10)
#
# Solving $\lambda(\sigma) = -(\pi/2H)^2$ for $\sigma$ gives the exponent of Eq. 10,
# $\sigma = k I_{\rm loc} - \pi^2 A^2 d^2/(4H^2)$, and the mode
# $g = C e^{\sigma t/t_0}\cos(\pi z/2H)$ solves the linear PDE and both BCs.

# %%
for name in ("linear", "jop"):
    show(f"sigma(H, mu), {name} (units 1/t0)", S.linear_mode_growth_rate(name))
show("g(z, t), Jop", S.linear_mode("jop").solution)
check("eq10_exponent")
check("eq10_solution_printed")
check("eq10_mode_solves_pde_linear")
check("eq10_mode_solves_pde_jop")

# %% [markdown]
# ## 5. The stopping height (Eq. 11)
#
# The perturbation decays iff $\sigma < 0$.  `solve(sigma = 0, H)` in the flowing range
# $\mu_s < \mu < \mu_2$ (one positive root) gives $H_{\rm stop}$: Eq. 11 for the Jop
# rheology, and $(\pi A d/2)/\sqrt{\mu - \mu_s}$ for the linear one (mentioned but not
# printed in the paper).  $H_{\rm stop}$ diverges at $\theta_1 = \arctan\mu_s$ and vanishes
# at $\theta_2 = \arctan\mu_2$.

# %%
hs_jop = S.hstop_expression("jop")
hs_lin = S.hstop_expression("linear")
show("H_stop, Jop (Eq. 11)", hs_jop)
show("H_stop, linear", hs_lin)
check("eq11_hstop_jop")
check("hstop_linear")
assert sp.limit(hs_jop, S.mu, S.mu_s, "+") == sp.oo
assert sp.limit(hs_jop, S.mu, S.mu2, "-") == 0
assert sp.limit(hs_lin, S.mu, S.mu_s, "+") == sp.oo
print("H_stop -> oo at theta_1 and -> 0 at theta_2 (Jop): ok")

# %% [markdown]
# ## 6. The cooperativity length and $H_{\rm stop} = (\pi/2)\,\xi$
#
# Reduce the steady dynamics to the steady-state-only form $g = g_* + \xi^2 g_{zz}$
# (Eq. 4): with $S(g) = k g (I_{\rm loc} - \mu g\sqrt{\rho_s d^2/P})$, linearise about its
# stable root $g_*$ ($S'(g_*) < 0$: $g_{\rm loc}$ above $\mu_s$, $0$ below) to get
# $\xi^2 = -A^2 d^2/S'(g_*) = A^2 d^2/|k I_{\rm loc}|$.  This is Eq. 5 (linear) and Eq. 8
# (Jop), on both sides of $\mu_s$, and $g_{\rm loc}$ is that of Eq. 4.  Comparing with
# Section 5: $H_{\rm stop} = (\pi/2)\,\xi$, a consequence of the dynamics, not an input.

# %%
for name in ("linear", "jop"):
    red = S.steady_only_reduction(name)
    show(f"g_loc, {name}", red.g_loc)
    show(f"xi for mu > mu_s, {name}", red.xi_flowing)
    show(f"xi for mu < mu_s, {name}", red.xi_static)
for name in ("eq4_gloc_linear", "eq4_gloc_jop", "eq5_xi_linear", "eq8_xi_jop",
             "eq8_to_eq5_as_mu2_to_infinity", "xi_steady_only_reduction_linear",
             "xi_steady_only_reduction_jop", "hstop_pi_half_xi_linear", "hstop_pi_half_xi_jop"):
    check(name)

# %% [markdown]
# ## 7. Glass beads
#
# $\mu_s = 0.382$, $\mu_2 = 0.643$, $b = 0.938$, $A = 0.48$ ($\theta_1 = 20.9°$,
# $\theta_2 = 32.76°$).  The lambdified Eq. 11 agrees with the NumPy closed form of
# `JopRheology.hstop` to $10^{-12}$; an exact-rational SymPy evaluation confirms the digits.
# For comparison, the empirical fit of Forterre & Pouliquen (Eq. 14, $L_0/d = 1.65$)
# and the linear rheology's own $H_{\rm stop}$.

# %%
mat = GLASS_BEADS
jop, lin = JopRheology(mat), LinearRheology(mat)
thetas = np.array([22.5, 24.0, 25.5, 27.0, 28.5, 30.0])
mus = np.tan(np.radians(thetas))
args = (mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, 1.0)
h_sym = S.hstop_function("jop")(mus, *args)
h_num = jop.hstop(thetas)
h_lin = S.hstop_function("linear")(mus, *args)
h_emp_sym = S.hstop_empirical_function()(np.radians(thetas), mat.mu_s, mat.mu2,
                                         L0_OVER_D_GLASS_BEADS)
h_emp = hstop_empirical(thetas, mat, L0_OVER_D_GLASS_BEADS)
exact = {S.A: sp.Rational("0.48"), S.mu_s: sp.Rational("0.382"), S.mu2: sp.Rational("0.643"),
         S.d: 1}
h_exact = [float(hs_jop.subs(exact).subs(S.mu, sp.tan(sp.rad(sp.Rational(str(th))))).evalf(30))
           for th in thetas]

print(f"theta_1 = {mat.theta1_deg:.3f} deg, theta_2 = {mat.theta2_deg:.3f} deg")
print(f"{'theta':>6} {'Eq.11 sympy':>14} {'JopRheology':>14} {'rel.diff':>9} "
      f"{'linear':>9} {'Eq.14 emp.':>10}")
for th, hs, hn, hl, he in zip(thetas, h_sym, h_num, h_lin, h_emp, strict=True):
    print(f"{th:6.1f} {hs:14.10f} {hn:14.10f} {abs(hs - hn) / hn:9.1e} {hl:9.4f} {he:10.4f}")

np.testing.assert_allclose(h_num, h_sym, rtol=1e-12, atol=0)
np.testing.assert_allclose(h_exact, h_sym, rtol=1e-12, atol=0)
np.testing.assert_allclose(lin.hstop(thetas), h_lin, rtol=1e-12, atol=0)
np.testing.assert_allclose(h_emp, h_emp_sym, rtol=1e-12, atol=0)
assert np.all(np.diff(h_sym) < 0) and np.all(np.diff(h_emp) < 0)
# H_stop = (pi/2) xi, numerically too
np.testing.assert_allclose(h_num, 0.5 * math.pi * jop.xi(mus), rtol=1e-12, atol=0)

# %% [markdown]
# The theory (Eq. 11) and the empirical fit (Eq. 14) share the asymptotes $\theta_1$ and
# $\theta_2$ and are of the same size in between (a few grain diameters), but the theory
# lies *below* the fit near $\theta_1$ (a factor 3 at 22.5°) and above it at steep angles
# (they cross near 28°): the deviations "which magnify as one approaches the asymptote at
# $\theta_1$" that Section 5.1 of the paper links to the imperfect Froude collapse.

# %%
ratio = h_sym / h_emp
print("H_stop(Eq. 11) / H_stop(Eq. 14):", np.array2string(ratio, precision=3))
assert np.all((ratio > 0.3) & (ratio < 3.0))
assert ratio[0] < 0.5 and ratio[-1] > 1.0 and np.all(np.diff(ratio) > 0)
print("\nall stopping-height derivations verified")
