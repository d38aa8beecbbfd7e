# %% [markdown]
# # 02 — The consistent local rheology and the exact Froude collapse
#
# Kamrin & Henann (2015), Section 5, Eqs. (12)–(20).  Jop et al. (2005) obtained their
# local rheology (Eq. 3) from incline data: a *local* flow has the Bagnold profile, its
# Froude number is set equal to the empirical collapse $Fr = \beta H/H_{\rm stop}$ (Eq. 13),
# and the empirical $H_{\rm stop}$ (Eq. 14) then fixes $\mu_{\rm loc}(I)$.  Repeating the
# argument with the NGF model's *own* $H_{\rm stop}$ (Eq. 11) gives a new local rheology
# (Eq. 16) whose nonlocal dynamics (Eq. 17) collapses $Fr$ onto a function of
# $H/H_{\rm stop}$ exactly (Eq. 18).  All steps are derived with SymPy in
# `ngf_spectral.symbolic.equations`; this notebook shows them and asserts the conclusions.

# %%
import math

import numpy as np
import sympy as sp

from ngf_spectral import (
    B_JOP,
    BETA_GLASS_BEADS,
    GLASS_BEADS,
    L0_OVER_D_GLASS_BEADS,
    ConsistentRheology,
)
from ngf_spectral.symbolic import equations as S
from ngf_spectral.symbolic.notebook import check, show

# %% [markdown]
# ## 1. The Bagnold argument (Eqs. 12, 13 → Eq. 15)
#
# With a local rheology and $\mu = \tan\theta$ uniform, $I$ is uniform through the depth;
# with $P = \phi\rho_s G z\cos\theta$ (Eq. 9) the shear rate is
# $\dot\gamma = I\sqrt{P/\rho_s d^2} \propto \sqrt z$.  No slip at the base gives
# $v(z) = \int_z^H \dot\gamma\,dz' \propto H^{3/2} - z^{3/2}$ (Bagnold, Eq. 12), then
# $\langle v\rangle = H^{-1}\int_0^H v\,dz$ and $Fr = \langle v\rangle/\sqrt{GH}$.
# Setting $Fr = \beta H/H_{\rm stop}$ and solving for $I$ gives Eq. 15.

# %%
bag = S.inertial_number_from_hstop()
show("shear rate", bag.shear_rate)
show("v(z)", bag.velocity)
show("<v>", bag.mean_velocity)
show("Fr = <v>/sqrt(G H)", bag.froude)
show("I from Fr = beta H/H_stop (Eq. 15)", bag.I)
show("B with I = d/(B H_stop)", bag.B)
check("eq12_bagnold_profile_and_froude")
check("eq15_inertial_number")

# %% [markdown]
# ## 2. The consistent rheology (Eq. 16)
#
# Substituting the theory's $H_{\rm stop}$ (Eq. 11, derived in notebook 01) into
# $I = d/(B H_{\rm stop})$ gives Eq. 16.  Its inverse $\mu_{\rm loc}(I)$ rises
# monotonically from $\mu_s$ at $I = 0$ to $\mu_2$ as $I \to \infty$, with
# $d\mu_{\rm loc}/dI = 0$ at $I = 0$ (the paper's closing remark) — unlike Eq. 3.

# %%
cons = S.consistent_rheology()
show("I_loc (Eq. 16)", cons.I_loc)
show("mu_loc(I), inverse of Eq. 16", sp.factor(cons.mu_loc - S.mu_s) + S.mu_s)
check("eq16_consistent_rheology")
check("eq16_inverse_flat_at_onset")

# %% [markdown]
# ## 3. The consistent dynamics (Eq. 17)
#
# "Only the $g^2$ term has changed": requiring the linear term $k I_{\rm loc}$ to stay the
# Jop one, $\pi^2A^2d^2/(4H_{\rm stop}^2)$, fixes $k = (\pi^2A^2B/4)\,d/H_{\rm stop}$.  The
# unified dynamics is then Eq. 17; its linear stability returns the same $H_{\rm stop}$
# (self-consistency), its cooperativity length is Eq. 8 and its $g_{\rm loc}$ is Eq. 4 with
# Eq. 16 (the paper's footnote).

# %%
show("k (in terms of mu)", cons.k)
show("Eq. 17 with H_stop kept symbolic, t0 g_t = RHS",
     sp.collect(cons.rhs_in_hstop, S.g(S.z, S.t), sp.factor))
for name in ("eq17_rate_k", "eq17_same_linear_term_as_eq7", "eq17_full_dynamics_consistent",
             "eq17_with_symbolic_hstop", "eq17_linearised", "eq10_mode_solves_pde_consistent",
             "hstop_consistent_is_eq11", "hstop_pi_half_xi_consistent",
             "footnote_xi_consistent_is_eq8", "xi_steady_only_reduction_consistent",
             "eq4_gloc_consistent"):
    check(name)

# %% [markdown]
# ## 4. Scaling to Eq. 18
#
# In the steady Eq. 17 put $P = \phi\rho_s G z\cos\theta$, $z = H\tilde z$ and
# $g = \sqrt{GH}\,\tilde g(z/H)/(\mu H_{\rm stop})$ (SymPy does the chain rule on the
# undefined function $\tilde g$), multiply by $\mu H_{\rm stop}H^2/(A^2d^2\sqrt{GH})$ and write
# $H = R H_{\rm stop}$.  With the exact $B = 2\sqrt{\phi\cos\theta}/(5\beta)$ every material
# parameter drops out: Eq. 18, one parameter $R = H/H_{\rm stop}$.  With a constant $B$ the
# $g^2$ coefficient is $B/\sqrt{\phi\cos\theta}$ instead of $2/(5\beta)$.

# %%
show("Eq. 18 (exact B), 0 = RHS", S.scaled_problem(True))
show("constant B, 0 = RHS", S.scaled_problem(False))
check("eq18_scaled_problem")
check("eq18_constant_B_variant")

# %% [markdown]
# ## 5. Velocity and Froude number (Eqs. 19, 20)
#
# $v(z) = \int_z^H \mu g\,dz'$; the substitution $z' = Hs$ gives
# $v = \sqrt{GH}\,\tilde V(z/H)$ with $\tilde V(\tilde z) = R\int_{\tilde z}^1\tilde g\,ds$,
# and $Fr = \int_0^1\tilde V\,d\tilde z = R\int_0^1 \tilde z\,\tilde g\,d\tilde z$ by parts
# ($\frac{d}{d\tilde z}(\tilde z\tilde V) = \tilde V - R\tilde z\tilde g$, $\tilde V(1) = 0$).
# Both identities are also checked on a test fluidity $\sum_i c_i \tilde z^{i/2}$.

# %%
vf = S.velocity_and_froude()
show("v(z) after z' = H s", vf.velocity)
show("Vtilde", vf.Vtilde)
show("Fr", vf.froude)
show("Fr by parts", vf.froude_by_parts)
check("eq19_velocity")
check("eq20_froude_by_parts")

# %% [markdown]
# ## 6. Tall layers: $Fr \to \beta R$
#
# For $R \gg 1$ the $\tilde g''$ term of Eq. 18 is negligible (away from a base boundary
# layer).  The remaining algebraic equation has the non-trivial root
# $\tilde g = (5\beta/2)\sqrt{\tilde z}$ — the scaled local fluidity of the Bagnold flow
# of Section 1 — so $\tilde V \propto 1 - \tilde z^{3/2}$ and $Fr = \beta R$ exactly: Eq. 13.

# %%
show("local solution of Eq. 18", vf.tall_gtilde)
show("its velocity", vf.tall_Vtilde)
show("its Froude number", vf.tall_froude)
check("tall_layer_froude_beta_R")

# %% [markdown]
# ## 7. The historical remark: Eqs. 14 + 15 give Eq. 3
#
# With a constant $B$ and the empirical $H_{\rm stop} = L_0\bigl((\mu_2-\mu_s)/(\tan\theta-\mu_s)
# - 1\bigr)$, $I = d/(B H_{\rm stop})$ simplifies to $I_0(\mu-\mu_s)/(\mu_2-\mu)$ with
# $I_0 = d/(BL_0)$, whose inverse is exactly the Jop rheology, Eq. 3.  For glass beads
# $d/(BL_0) = 1/(2.17\cdot1.65)$ is within 0.4% of $I_0 = \Delta\mu/b$ of Jop et al.

# %%
hist = S.jop_from_empirical_hstop()
show("I from Eqs. 14 + 15", hist.I_loc)
show("I0", hist.I0)
show("mu_loc(I)", hist.mu_loc)
check("eq14_eq15_give_eq3")
I0_hist = float(hist.I0.subs({S.d: 1, S.B: B_JOP, S.L0: L0_OVER_D_GLASS_BEADS}))
I0_jop = GLASS_BEADS.I0
print(f"d/(B L0) = {I0_hist:.5f},  Delta mu / b = {I0_jop:.5f},  "
      f"relative difference {abs(I0_hist - I0_jop) / I0_jop:.2%}")
assert abs(I0_hist - I0_jop) / I0_jop < 5e-3

# %% [markdown]
# ## 8. Exact $B$ versus $B = 2.17$
#
# Over the flowing range of glass beads, $20.9° \le \theta \le 32.8°$, with $\phi = 0.6$
# and $\beta = 0.136$, the exact $B = 2\sqrt{\phi\cos\theta}/(5\beta)$ varies by about 5%
# around Jop et al.'s constant 2.17 — the reason the constant was a fair approximation,
# and the size of the collapse error it introduces in Eq. 18.

# %%
theta_deg = np.linspace(20.9, 32.8, 120)
mu_vals = np.tan(np.radians(theta_deg))
B_vals = S.B_exact_function()(mu_vals, GLASS_BEADS.phi, BETA_GLASS_BEADS)
B_lo, B_hi = float(B_vals.min()), float(B_vals.max())
print(f"B exact over 20.9-32.8 deg (phi = {GLASS_BEADS.phi}, beta = {BETA_GLASS_BEADS}): "
      f"{B_lo:.4f} (at 32.8 deg) to {B_hi:.4f} (at 20.9 deg); constant B = {B_JOP}")
print(f"deviation of 2.17 from B exact: {100 * (B_JOP / B_hi - 1):+.2f}% "
      f"to {100 * (B_JOP / B_lo - 1):+.2f}%")
theta_match = math.degrees(math.acos((5 * BETA_GLASS_BEADS * B_JOP / 2) ** 2 / GLASS_BEADS.phi))
print(f"B exact = 2.17 at theta = {theta_match:.2f} deg")
assert B_lo < B_JOP < B_hi
assert np.all(np.diff(B_vals) < 0)
assert 2.08 < B_lo < 2.10 and 2.19 < B_hi < 2.21
rh = ConsistentRheology(GLASS_BEADS, beta=BETA_GLASS_BEADS)
np.testing.assert_allclose(rh.B(mu_vals), B_vals, rtol=1e-12, atol=0)

# %% [markdown]
# ## 9. The consistent rheology in `rheology.py`
#
# The NumPy `ConsistentRheology` (exact and constant $B$) agrees with the lambdified
# Eqs. 16, 17 and with the steady coefficients derived from them.

# %%
inside = np.radians(np.array([22.5, 24.0, 25.5, 27.0, 28.5, 30.0]))
mus = np.tan(inside)
mat = GLASS_BEADS
for rh in (ConsistentRheology(mat, beta=BETA_GLASS_BEADS), ConsistentRheology(mat, B=B_JOP)):
    Bv = np.asarray(rh.B(mus))
    args = (mus, mat.A, mat.mu_s, mat.mu2, mat.b, mat.phi, Bv)
    for q, num in (("I_loc", rh.I_loc(mus)), ("k", rh.k(mus)), ("source", rh.source(mus)),
                   ("xi", rh.xi(mus))):
        np.testing.assert_allclose(num, S.lambdified(q, "consistent")(*args), rtol=1e-12, atol=0)
    coeffs = np.array([rh.steady_coefficients(math.degrees(th)) for th in inside])
    np.testing.assert_allclose(coeffs[:, 0], S.lambdified("steady_a", "consistent")(*args),
                               rtol=1e-12)
    np.testing.assert_allclose(coeffs[:, 1], S.lambdified("steady_b", "consistent")(*args),
                               rtol=1e-12)
for name in ("steady_coefficients_linear", "steady_coefficients_jop",
             "steady_coefficients_consistent"):
    check(name)
print("\nall consistent-rheology and scaling derivations verified")
