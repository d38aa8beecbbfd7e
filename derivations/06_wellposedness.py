# %% [markdown]
# # 06 — Is the model well-posed?  The symbol of local μ(I), regularised μ(I) and NGF
#
# Barker, Schaeffer, Bohorquez & Gray (JFM 779, 2015) showed that incompressible μ(I) flow is
# linearly ill-posed — growth rates unbounded as the wavenumber grows — outside a window
# $I_1 < I < I_2$; Barker & Gray (JFM 828, 2017) wrote the condition as
# $C(I) = 4\nu^2 - 4\nu + \mu^2(1-\nu/2)^2 \le 0$, $\nu = I\mu'(I)/\mu$ (their Eq. 3.9).
# Here we derive the symbol of the linearised equations about homogeneous simple shear for the
# NGF model, of which local μ(I) is the limit $A = 0$, $t_0 = 0$, and answer:
#
# 1. the symbol (SymPy, from the constitutive law), its singular mass matrix, the pressure eliminated;
# 2. the local limit: $\lambda = h(\varphi)k^2 + \lambda_0(\varphi)$ exactly, and $\max h > 0 \iff C > 0$;
# 3. NGF: the short-wave asymptote (bounded), and the finite-wavelength instability where the local
#    law is ill-posed, with its leading-order supremum $\propto A^{-2}$;
# 4. numbers for glass beads: the window, the supremum against $A$.
#
# Implemented in `ngf_spectral.model.wellposedness` (C and the window) and
# `ngf_spectral.analysis.wellposedness` (the symbol, growth rates, supremum); the assertions
# compare this notebook's expressions with that code.  Nothing is written to disk.

# %%
import math

import numpy as np
import sympy as sp

from ngf_spectral.analysis import wellposedness as wp
from ngf_spectral.model.barker_gray import RegularisedRheology
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.wellposedness import well_posed_window

# %% [markdown]
# ## 1. The linearisation
#
# Units: time $1/\dot\gamma_0$, length $d$, pressure $p_0$, fluidity $g_0 = \dot\gamma_0/\mu$.
# Base state $u = y\,e_x$, $p = 1$, $g = 1$.  The NGF stress $\sigma' = 2(p/g)D$ becomes
# $\hat\sigma = 2\mu\,\hat p\,\hat D/\hat g$; momentum $\varepsilon\,Du/Dt = -\nabla p + \nabla\cdot\sigma'$
# with $\varepsilon = \phi I^2 = \rho\dot\gamma_0^2 d^2/p_0$; the fluidity equation
# $T\,Dg/Dt = A^2\nabla^2 g + k(\mu)\,g\,(I_{\rm loc}(\mu) - I)$ with $T = t_0\dot\gamma_0$.
# Perturbations $\propto \exp(i\mathbf k\cdot\mathbf x + \lambda t)$ with frozen coefficients:
# the base advection $y\,\partial_x$ is removed by moving with the local velocity (a Doppler shift,
# imaginary); the base shear stays in $(\delta u\cdot\nabla)u_0 = \delta v\,e_x$.  No wave-vector
# stretching (Goddard & Lee 2017 would let $k_y$ drift as $-k_x t$).
#
# Linearising with a small parameter $\delta$: unknowns $u, v, P = \delta p/p_0, G = \delta g/g_0$.

# %%
k, phi, lam = sp.symbols("k varphi lambda")
mu, nu, eps, kap, A, T = sp.symbols("mu nu epsilon kappa A T", positive=True)
u, v, P, G, dl = sp.symbols("u v P G delta")
kx, ky = k * sp.cos(phi), k * sp.sin(phi)
ikv = sp.Matrix([sp.I * kx, sp.I * ky])  # gradient of a plane wave

vel = sp.Matrix([u, v])
grad_u0 = sp.Matrix([[0, 0], [1, 0]])  # (grad u0)_ij = d_i u0_j: d_y u_x = 1
gradu = grad_u0 + dl * ikv * vel.T
D = (gradu + gradu.T) / 2
p_hat, g_hat = 1 + dl * P, 1 + dl * G
sigma = 2 * mu * p_hat * D / g_hat
div_sigma = sp.Matrix([sum(ikv[i] * sigma[i, j] for i in range(2)) for j in range(2)])  # only the perturbation has gradients
gamma = sp.sqrt(2 * sum(D[i, j] ** 2 for i in range(2) for j in range(2)))
# momentum: eps (lambda du + (du.grad)u0) = -ik P + ik.d(sigma)
momentum = [sp.diff(div_sigma[j], dl).subs(dl, 0) - ikv[j] * P - eps * (lam * vel[j] + (vel.T * grad_u0)[j])
            for j in range(2)]
continuity = (ikv.T * vel)[0]
# fluidity: T lambda G = -A^2 k^2 G + kappa [(dmu/mu)/nu - dI/I], mu = gamma/g, I = gamma/sqrt(p):
# d(k g (I_loc(mu) - I)) / g0 = k I [(I_loc' mu / I) dmu/mu - dI/I] and I_loc' mu/I = 1/nu
dgamma = sp.diff(gamma, dl).subs(dl, 0)
dmu_rel = sp.simplify(dgamma - G)
dI_rel = sp.simplify(dgamma - P / 2)
fluidity = -A**2 * k**2 * G + kap * (dmu_rel / nu - dI_rel) - T * lam * G
print("d gamma =", sp.simplify(dgamma))
assert sp.simplify(dgamma - sp.I * (kx * v + ky * u)) == 0

# %% [markdown]
# The pencil $\lambda B x = L x$ in $x = (u, v, P, G)$: $B = \mathrm{diag}(\varepsilon, \varepsilon, 0, T)$ is
# singular (the pressure has no time derivative; for $t_0 = 0$ the fluidity neither).  Compare it with the
# code's `primitive_symbol` at a random point:

# %%
eqs = [sp.expand(e) for e in (*momentum, continuity, fluidity)]
xs = [u, v, P, G]
L = sp.Matrix([[sp.diff(e.subs(lam, 0), x) for x in xs] for e in eqs])
B = sp.Matrix([[-sp.diff(e, lam).diff(x) for x in xs] for e in eqs])
assert sp.simplify(B - sp.diag(eps, eps, 0, T)) == sp.zeros(4, 4)
values = {mu: 0.41, nu: 0.07, eps: 0.003, kap: 0.04, A: 0.3, T: 0.02, k: 1.7, phi: 0.9}
state = wp.ShearState("check", 0.07, 0.41, 0.07, 0.003, 0.04, 0.3, 0.02, 0.0)
L_code, B_code = wp.primitive_symbol(state, 1.7, 0.9)
assert np.allclose(np.array(L.subs(values).evalf(), dtype=complex), L_code, rtol=1e-13, atol=1e-13)
print("primitive pencil: SymPy == code")

# %% [markdown]
# Eliminate continuity by $u = -a\sin\varphi$, $v = a\cos\varphi$, project the momentum onto the velocity
# direction and onto $\mathbf k$, solve the latter (no $\lambda$) for $P$: a 2 × 2 system in $(a, G)$,
# $\lambda\,\mathrm{diag}(\varepsilon, T)\,(a, G) = M\,(a, G)$.

# %%
a = sp.symbols("a")
c, s = sp.cos(phi), sp.sin(phi)
sub = {u: -a * s, v: a * c}
along = sp.expand((-s * momentum[0] + c * momentum[1]).subs(sub))
across = sp.expand((c * momentum[0] + s * momentum[1]).subs(sub))
P_sol = sp.solve(across, P)[0]
m_eq = sp.expand(along.subs(P, P_sol))
g_eq = sp.expand(fluidity.subs(sub).subs(P, P_sol))
M = sp.Matrix([[sp.diff(m_eq.subs(lam, 0), x) for x in (a, G)], [sp.diff(g_eq.subs(lam, 0), x) for x in (a, G)]])
m11, m12, m21, m22 = wp.reduced_symbol(state, 1.7, 0.9)
assert np.allclose(np.array(M.subs(values).evalf(), dtype=complex),
                   np.array([[m11, m12], [m21, m22]], dtype=complex), rtol=1e-12)
print("reduced symbol: SymPy == code")
S2, C2 = sp.sin(2 * phi), sp.cos(2 * phi)
D1 = 1 - mu * S2
Dm = 1 - mu * (1 - nu / 2) * S2
assert sp.simplify(M[1, 1] - (-A**2 * k**2 - kap * Dm / (nu * D1))) == 0

# %% [markdown]
# ## 2. The local limit and Barker & Gray's C
#
# For $T = 0$ the fluidity is slaved, $\lambda = (m_{11} - m_{12}m_{21}/m_{22})/\varepsilon$.  With $A = 0$
# this is exactly $h k^2 + \lambda_0$:

# %%
lam_local = sp.cancel(((M[0, 0] - M[0, 1] * M[1, 0] / M[1, 1]) / eps).subs(A, 0))
h = sp.diff(lam_local, k, 2) / 2
lam0 = lam_local - h * k**2
assert sp.cancel(sp.diff(lam0, k)) == 0  # no other power of k: lambda = h k^2 + lambda_0 exactly
h_claim = (mu / eps) * (-1 + (1 - nu) * C2**2 / Dm)


def same(e1, e2, n=5):
    """Trigonometric identities: equal at n random points to 30 digits (sp.simplify takes seconds)."""
    rng = np.random.default_rng(6)
    syms = sorted((e1 - e2).free_symbols, key=str)
    for _ in range(n):
        point = {x: sp.Rational(int(rng.integers(1, 999)), 1000) for x in syms}
        if abs(sp.N((e1 - e2).subs(point), 30)) > 1e-25:
            return False
    return True


assert same(h, h_claim)
print("h(phi) =", h_claim)

# %% [markdown]
# $h > 0$ for some $\varphi$ iff $(1-\nu)(1 - S^2) > 1 - mS$ for some $S = \sin 2\varphi \in [-1, 1]$,
# $m = \mu(1 - \nu/2)$ (with $D > 0$), i.e. iff $q(S) = (1-\nu)S^2 - mS + \nu < 0$ somewhere.  For
# $0 \le \nu < 1$ and a vertex $m/(2(1-\nu))$ inside $[-1, 1]$ that is: the discriminant is positive,
# $m^2 - 4\nu(1-\nu) > 0$ — which is exactly Barker & Gray's $C$:

# %%
Ssym, m_sym = sp.symbols("S m")
q = (1 - nu) * Ssym**2 - m_sym * Ssym + nu
disc = sp.discriminant(q, Ssym)
C_bg = 4 * nu**2 - 4 * nu + mu**2 * (1 - nu / 2) ** 2
assert sp.simplify(disc.subs(m_sym, mu * (1 - nu / 2)) - C_bg) == 0
assert sp.simplify(sp.expand((1 - nu) * (1 - Ssym**2) - (1 - m_sym * Ssym)) + q) == 0
print("discriminant of q = C(I) of Barker & Gray (2017), Eq. 3.9")

# %% [markdown]
# The window of Jop's law for glass beads, and the regularised law (Barker & Gray's Eqs. 6.3–6.4,
# $\alpha = 1.9$), whose branch has $\nu = \mu^2/(2\alpha)$ and $C = \mu^2(1 - 2/\alpha) + O(\mu^4) < 0$:

# %%
jop = JopRheology(GLASS_BEADS)
w = well_posed_window(jop)
print(f"Jop, glass beads: well-posed for {w.I_min:.6g} <= I <= {w.I_max:.6g}")
assert 0.0193 < w.I_min < 0.0194 and 0.849 < w.I_max < 0.850
alpha_s, mu_s_ = sp.symbols("alpha mu", positive=True)
nu_branch = mu_s_**2 / (2 * alpha_s)
print("C on the branch ~", sp.series(C_bg.subs({nu: nu_branch, mu: mu_s_}), mu_s_, 0, 4))
reg = RegularisedRheology(GLASS_BEADS)
rw = well_posed_window(reg)
print(f"regularised: I_1 = {reg.I1:.6g}, A_r = {reg.A_r:.6g}; well-posed for {rw.I_min:g} <= I <= {rw.I_max:.6g}")

# %% [markdown]
# The check the issue asks for: in the local limit, $\max_\varphi \mathrm{Re}\,\lambda/k^2$ from the eigenvalues
# changes sign at the roots of C and is the same at $kd = 10^3$ and $10^4$ (Hadamard's $k^2$):

# %%
ph = np.linspace(0.0, math.pi, 20001)
print("   I          C(I)        max Re lambda/k^2 at k d = 1e3     at 1e4")
for I in (w.I_min * 0.99, w.I_min * 1.01, w.I_max * 0.99, w.I_max * 1.01):
    st = wp.shear_state(jop, I, A=0.0)
    h3, h4 = (float(np.max(wp.leading_growth_rate(st, kk, ph))) / kk**2 for kk in (1e3, 1e4))
    print(f"{I:.6f}  {st.C:+.4e}  {h3:+.10e}  {h4:+.10e}")
    assert (h3 > 0) == (h4 > 0) == (st.C > 0) and abs(h3 - h4) < 1e-6

# %% [markdown]
# ## 3. NGF: the short-wave asymptote
#
# With $A > 0$ and $T = 0$, $m_{22} \approx -A^2k^2$ and the coupling term is $O(1)$:
# $\lambda = -\mu k^2/\varepsilon + \lambda_\infty(\varphi) + O(k^{-2})$ — short waves decay.  SymPy's
# series in $1/k$:

# %%
z = sp.symbols("z", positive=True)  # z = 1/k
lam_ngf = (M[0, 0] - M[0, 1] * M[1, 0] / M[1, 1]) / eps
scaled = sp.cancel(lam_ngf.subs(k, 1 / z) * z**2)  # a rational function of z = 1/k, even in z
a2 = sp.cancel(scaled.subs(z, 0))
a0 = sp.cancel(sp.diff(scaled, z, 2).subs(z, 0) / 2)
assert sp.cancel(sp.diff(scaled, z).subs(z, 0)) == 0 and same(a2, -mu / eps)
state_ngf = wp.ShearState("check", 0.07, 0.41, 0.07, 0.003, 0.04, 0.3, 0.0, 0.0)
a2_code, a0_code = wp.short_wave_asymptote(state_ngf, np.array([0.9]))
assert abs(float(a0.subs(values)) - a0_code[0]) < 1e-10 * abs(a0_code[0])
print("t0 = 0: Re lambda ~ -mu k^2/eps +", sp.simplify(a0))

# %% [markdown]
# With $T > 0$ the two branches tend to $-\mu k^2/\varepsilon$ and $-A^2k^2/T$, shifted at $O(1)$ by
# $\pm\kappa\mu C_2^2(1/\nu - 1)/(D_1(\mu T - \varepsilon A^2))$ (second-order perturbation of the diagonal);
# check numerically against the exact eigenvalues at large $k$:

# %%
for I, A_, t0 in ((0.005, 0.48, 1.0), (2.0, 0.2, 0.5), (0.005, 0.0, 1.0)):
    st = wp.shear_state(jop, I, A=A_, t0=t0)
    ph = np.linspace(0.1, 3.0, 7)
    b2, b0 = wp.short_wave_asymptote(st, ph)
    rem = [np.max(np.abs(wp.leading_growth_rate(st, kk, ph) - (b2 * kk**2 + b0))) for kk in (1e2, 1e3, 1e4)]
    print(f"I = {I}, A = {A_}, t0 = {t0}: remainder at k d = 1e2, 1e3, 1e4:", ", ".join(f"{r:.2e}" for r in rem))
    assert rem[2] < 2e-2 * rem[1] + 1e-8 * np.max(np.abs(b2)) * 1e8

# %% [markdown]
# With $A = 0$, $T > 0$ the fluidity branch tends to a *constant*,
# $\kappa((1-\nu)C_2^2 - D)/(\nu D_1 T)$, positive exactly where $h > 0$: bounded (well-posed in
# Hadamard's sense) but with no short-wave cut-off, and $\propto 1/t_0$.
#
# ## 4. The finite-wavelength instability and its $A^{-2}$ bound
#
# For $T = 0$, neglecting the $O(1)$ inertial terms, $\lambda\varepsilon/\mu = k^2[-1 + Q/(D + y)]$ with
# $Q = (1-\nu)C_2^2$, $y = \nu D_1 A^2k^2/\kappa$, i.e. $(\kappa/(\nu D_1A^2))\,f(y)$,
# $f = y(Q - D - y)/(D + y)$, maximal at $y^* = \sqrt{DQ} - D$:

# %%
y, Qs, Ds = sp.symbols("y Q D", positive=True)
f = y * (Qs - Ds - y) / (Ds + y)
ystar = sp.sqrt(Ds * Qs) - Ds
assert sp.simplify(sp.diff(f, y).subs(y, ystar)) == 0
assert sp.simplify(f.subs(y, ystar) - (sp.sqrt(Qs) - sp.sqrt(Ds)) ** 2) == 0
print("max f = (sqrt Q - sqrt D)^2: sup Re lambda ~ (mu kappa/(eps nu A^2)) max_phi (sqrt Q - sqrt D)^2/D1")

# %%
print("  I       A     sup Re lambda   k d at sup   phi (deg)   leading-order bound   sup A^2")
for I in (0.005, 2.0):
    for A_ in (0.48, 0.1, 0.05, 0.025):
        r = wp.well_posedness(jop, I, A=A_)
        print(f"{I:5g}  {A_:6g}  {r.sup_growth_rate:14.6g}  {r.k_at_sup:11.4g}  {r.phi_at_sup_deg:9.4g}"
              f"  {r.nonlocal_bound:19.6g}  {r.sup_growth_rate * A_**2:8.4g}")
r1, r2 = wp.well_posedness(jop, 0.005, A=0.05), wp.well_posedness(jop, 0.005, A=0.025)
slope = math.log(r2.sup_growth_rate / r1.sup_growth_rate) / math.log(0.5)
print(f"d ln sup / d ln A between A = 0.05 and 0.025 at I = 0.005: {slope:.4f}")
assert abs(slope + 2) < 1e-2

# %% [markdown]
# A relaxing fluidity ($t_0 > 0$, in units of $d\sqrt{\rho_s/p_0}$, so $t_0\dot\gamma_0 = t_0 I$) lowers the
# peak further: the fluidity cannot follow the fastest modes.

# %%
print("  t0     sup Re lambda   k d at sup   (I = 0.005, A = 0.48)")
for t0 in (0.0, 0.3, 1.0, 3.0):
    r = wp.well_posedness(jop, 0.005, t0=t0)
    print(f"{t0:4g}  {r.sup_growth_rate:14.6g}  {r.k_at_sup:11.4g}")

# %% [markdown]
# **Summary.**  Local μ(I) is ill-posed outside $[I_1, I_2] \approx [0.0194, 0.849]$ (glass beads).  NGF
# with $A > 0$ is well-posed at every $I$: short waves decay like $-\mu k^2/\varepsilon$.  Where the local
# law is ill-posed it keeps a finite-wavelength instability at $kd \sim \sqrt{\kappa/\nu}/A$ with a growth
# rate $\propto A^{-2}$ (at $I = 0.005$, $A = 0.48$: about $8.6\,\dot\gamma_0$ at $kd \approx 0.15$, a
# wavelength of about 40 d); where it is well-posed NGF adds none.  All states share the frozen base shear's
# long-wave rate $\approx \dot\gamma_0/2$ at $\varphi \approx 50°$, an artefact of freezing (with wave-vector
# stretching it is the transient Orr mechanism).
