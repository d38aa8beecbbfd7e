# %% [markdown]
# # 04 — A closed-form NGF flow rule
#
# Experimentalists quote Pouliquen's $Fr = \beta H/H_{\rm stop}$ because it is one line that
# inverts by hand.  The NGF answer (Kamrin & Henann 2015, Eq. 18–20) is a curve $Fr(R)$,
# $R = H/H_{\rm stop}$, known exactly at both ends (notebook 03) and numerically in between.
# Here we build **one explicit formula valid for every $R \ge 1$**, with a measured error bound,
# and its inverses:
#
# 1. where the constants come from (closed forms from the two expansions);
# 2. why the variable is $u = R^{-1/2}$ and why a plain two-point Padé is not enough;
# 3. the construction: $Fr_{\rm rule} = \beta \,P(u)/S(u)$, $P$ fixed by eight asymptotic
#    conditions, $S$ a relative-minimax fit (a linear programme) to the continuation;
# 4. the rule in SymPy/LaTeX, its exact limits checked symbolically;
# 5. the error against the continuation (the figure), the inverse, the dimensional rule and the
#    implied $H_{\rm stop}$ and $A$ from a measured $(\langle v\rangle, H, \theta)$.
#
# Implemented in `ngf_spectral.analysis.flow_rule`.  The dense validation (3196 points,
# worst $6.05\times10^{-7}$) is too slow for a notebook (~13 s); here 60 points up to $R = 10^3$ are
# used and the same bound is asserted.  Nothing is written to disk.

# %%
import math
import time

import matplotlib

matplotlib.use("Agg")
import mpmath as mp
import numpy as np
import sympy as sp

from ngf_spectral import GLASS_BEADS, JopRheology, solve_incline
from ngf_spectral.analysis import flow_rule as fr
from ngf_spectral.analysis.asymptotics import tall_layer_expansion
from ngf_spectral.plotting.flow_rule_figure import flow_rule_figure

BETA = 0.136
k = fr.flow_rule_constants()
tall = tall_layer_expansion(1.0)

# %% [markdown]
# ## 1. The constants
#
# $Fr(R;\beta) = \beta F(R)$ exactly ($\tilde g = G/k$ removes $\beta$ from Eq. 18), so everything is
# per unit $\beta$:
#
# * onset (solvability, notebook 03): $F = \sigma_1\varepsilon + \sigma_2\varepsilon^2 + O(\varepsilon^3)$,
#   $\varepsilon = R-1$, $\sigma_1 = \tfrac52(2/\pi - 4/\pi^2)/J_3$,
#   $J_3 = \tfrac32 C(1) + C(\sqrt3)/(2\sqrt3)$ (Fresnel); $\sigma_2$ from a quadrature;
# * tall layers: $F = R - \gamma_0 + \gamma_1/R + \gamma_{3/2}R^{-3/2} + O(R^{-2})$,
#   $\gamma_0 = 5(3-\sqrt3)/\pi$, $\gamma_1 = (78\ln(3-\sqrt3) - 6\sqrt3 - 1)/\pi^2$,
#   $\gamma_{3/2} = 5(2/\pi)^{3/2}D/\pi$ with $D$ from the free-surface inner problem.

# %%
with mp.workdps(30):
    J3 = mp.mpf(3) / 2 * mp.fresnelc(1) + mp.fresnelc(mp.sqrt(3)) / (2 * mp.sqrt(3))
    sigma1 = mp.mpf(5) / 2 * (2 / mp.pi - 4 / mp.pi**2) / J3
    gamma0 = 5 * (3 - mp.sqrt(3)) / mp.pi
    gamma1 = (78 * mp.log(3 - mp.sqrt(3)) - 6 * mp.sqrt(3) - 1) / mp.pi**2
for name, exact, used in (("sigma1", sigma1, k.sigma1), ("gamma0", gamma0, k.gamma0),
                          ("gamma1", gamma1, k.gamma1)):
    print(f"{name:9s} = {mp.nstr(exact, 20):>24s}   (rule uses {used!r})")
    assert abs(float(exact) - used) <= 2e-16 * abs(used)
print(f"sigma2    = {k.sigma2!r}   (stated digits; onset_expansion().second / beta)")
print(f"gamma3_2  = {k.gamma3_2!r}   (tall_layer_expansion(1).c3_2 = {tall.c3_2!r})")
assert abs(k.gamma3_2 - tall.c3_2) < 1e-13
assert (k.gamma0, k.gamma1) == (tall.c0, tall.c1)

# %% [markdown]
# ## 2. The variable $u = R^{-1/2}$
#
# Divide out the bifurcation: $Q(R) = F/(R-1)$ is finite at onset ($Q(1) = \sigma_1$) and tends to 1.
# The surface layer enters Fr at $R^{-3/2}$, so the tall series is a power series in $u = R^{-1/2}$
# (not in $1/R$), and $R\in[1,\infty)$ is $u\in(0,1]$.  SymPy gives the series of $Q$ in $u$ that
# the numerator must reproduce:

# %%
u, R = sp.symbols("u R", positive=True)
g0, g1, g32 = sp.symbols("gamma_0 gamma_1 gamma_3/2")
F_tall = 1 / u**2 - g0 + g1 * u**2 + g32 * u**3   # R - gamma0 + gamma1/R + gamma3/2 R^-3/2
Q_series = sp.series(F_tall / (1 / u**2 - 1), u, 0, 6).removeO()
print("Q(u) =", sp.collect(sp.expand(Q_series), u), "+ O(u^6)")
q = [sp.expand(Q_series).coeff(u, i) for i in range(6)]
assert q == [1, 0, 1 - g0, 0, 1 - g0 + g1, g32]

# %% [markdown]
# A *plain two-point Padé* — every coefficient from the two expansions, nothing fitted — is the
# obvious first try.  It fails in between (the tall series is divergent, $c_6 = -10\beta$ and growing):

# %%
R_chk = fr.comparison_grid(60, R_max=1e3)
cmp = fr.flow_rule_comparison(R_chk, beta=BETA)          # continuation of Eq. 18, tol 1e-12 (~1 s)
F_num = cmp.Fr_continuation / BETA
qn = np.array([1.0, 0.0, 1 - k.gamma0, 0.0, 1 - k.gamma0 + k.gamma1, k.gamma3_2])


def two_point_pade(m):
    """[m/m] in u: P - Q S = O(u^(2m-1)) at u = 0, plus Q(1) = sigma1 and dQ/du(1) = -2 sigma2."""
    n_c = 2 * m + 1
    rows, rhs = [], []
    qq = np.concatenate([qn, np.zeros(max(0, 2 * m - 6))])
    for i in range(2 * m - 1):
        row = np.zeros(n_c)
        if i <= m:
            row[i] = 1
        for j in range(1, m + 1):
            if i - j >= 0:
                row[m + j] = -qq[i - j]
        rows.append(row)
        rhs.append(qq[i])
    rows.append(np.r_[np.ones(m + 1), -k.sigma1 * np.ones(m)])
    rhs.append(k.sigma1)
    rows.append(np.r_[np.arange(m + 1), -k.sigma1 * np.arange(1, m + 1) + 2 * k.sigma2])
    rhs.append(-2 * k.sigma2)
    c = np.linalg.solve(np.array(rows), np.array(rhs))
    return c[: m + 1], np.r_[1.0, c[m + 1:]]


uu = R_chk**-0.5
for m in (2, 3):
    P2, S2 = two_point_pade(m)
    err = np.max(np.abs((R_chk - 1) * np.polyval(P2[::-1], uu) / np.polyval(S2[::-1], uu) / F_num - 1))
    print(f"two-point Pade [{m}/{m}] (nothing fitted): max relative error {err:.2e}")
    assert err > 1e-2

# %% [markdown]
# ## 3. The construction
#
# $$Fr_{\rm rule}(R) = \beta\,(R-1)\,\frac{P(u)}{S(u)},\qquad u = R^{-1/2},\quad \deg P = 7,\ \deg S = 10.$$
#
# *Eight conditions fix $P$ given $S$* (linear): $P - QS = O(u^6)$ at $u=0$ (six: the series above,
# i.e. $\beta R - c_0 + c_1/R + c_{3/2}R^{-3/2}$ exactly) and $P(1) = \sigma_1S(1)$,
# $P'(1) = \sigma_1S'(1) - 2\sigma_2S(1)$ (two: $Fr(1) = 0$, slope $s_1$ and curvature $s_2$ exactly).
#
# *Ten denominator coefficients are fitted*: for a level $\delta$, $|P(u_i) - Q_iS(u_i)| \le \delta Q_iS(u_i)$
# is linear in $S$, so "is $\delta$ attainable?" is a linear programme; bisection on $\delta$ gives the
# relative minimax (with $S \ge 0.01$ on $[0,1]$: no poles).  The published $S$ came from 600
# continuation points plus the tall expansion beyond $R = 10^4$; refitting on this notebook's 60
# points (and the tall expansion beyond $10^3$) gives nearly the same rule:

# %%
Rt = np.geomspace(1e3, 1e12, 25)[1:]  # beyond the continuation: the tall expansion (remainder ~c7 R^-7)
t0 = time.perf_counter()
S_fit, level = fr.fit_denominator(np.r_[R_chk, Rt], np.r_[F_num, tall.fr(Rt)])
P_fit = fr.numerator(S_fit, k.sigma1, k.sigma2, k.gamma0, k.gamma1, k.gamma3_2)
ug = np.linspace(0, 1, 2001)


def poly(c, x):
    return np.polyval(np.asarray(c)[::-1], x)


Q_pub = poly(k.numerator, ug) / poly(k.denominator, ug)
Q_new = poly(P_fit, ug) / poly(S_fit, ug)
print(f"refit on {R_chk.size} points: level {level:.2e} ({time.perf_counter() - t0:.1f} s); "
      f"max |Q_refit/Q_published - 1| = {np.max(np.abs(Q_new / Q_pub - 1)):.1e}")
assert level < fr.REL_ERROR_BOUND and np.max(np.abs(Q_new / Q_pub - 1)) < 3 * fr.REL_ERROR_BOUND
print("published S:", ", ".join(f"{s:.6g}" for s in k.denominator))
print("its P      :", ", ".join(f"{p:.6g}" for p in k.numerator))

# %% [markdown]
# ## 4. The rule in SymPy; its limits, symbolically
#
# Printed with 6 digits for reading (the module uses 17); lambdified, $10^6$ evaluations:

# %%
expr6 = fr.flow_rule_sympy(digits=6)
print(sp.latex(expr6))
expr = fr.flow_rule_sympy(beta=1.0)
Rs = next(s for s in expr.free_symbols if s.name == "R")
# R -> infinity: expand in u (R = u^-2); the first four terms are the tall-layer ones
ex_u = sp.series(expr.subs(Rs, u**-2), u, 0, 4).removeO()
coef = [float(sp.expand(ex_u).coeff(u, p)) for p in (-2, 0, 2, 3)]
print("large R:", coef, " vs (1, -gamma0, gamma1, gamma3/2) =", (1.0, -k.gamma0, k.gamma1, k.gamma3_2))
np.testing.assert_allclose(coef, [1.0, -k.gamma0, k.gamma1, k.gamma3_2], rtol=1e-12, atol=1e-12)
# R -> 1: Taylor coefficients (value, slope, half the curvature)
d1 = sp.diff(expr, Rs)
on = [float(expr.subs(Rs, 1)), float(d1.subs(Rs, 1)), float(sp.diff(d1, Rs).subs(Rs, 1)) / 2]
print("onset  :", on, " vs (0, sigma1, sigma2) =", (0.0, k.sigma1, k.sigma2))
np.testing.assert_allclose(on, [0.0, k.sigma1, k.sigma2], rtol=1e-11, atol=1e-14)
f = fr.flow_rule_function(BETA)
Rr = np.random.default_rng(0).uniform(1.0, 1e4, 10**6)
f(Rr[:4])
t0 = time.perf_counter()
y = f(Rr)
print(f"lambdified: 1e6 evaluations in {time.perf_counter() - t0:.3f} s")
np.testing.assert_allclose(y, fr.flow_rule(Rr, BETA), rtol=1e-12)

# %% [markdown]
# ## 5. Error against the continuation, inverse, dimensional rule
#
# The measured bound (module docstring): $\le 6.05\times10^{-7}$ on 3196 points of $[1+10^{-6}, 10^4]$,
# stated as $10^{-6}$; beyond $10^4$ the rule equals the nine-term tall expansion to $10^{-13}$; below
# $R - 1 = 10^{-6}$ the error is $O(\varepsilon^2)$ with a coefficient $\le 5\times10^{-5}$.  On this
# notebook's grid:

# %%
print(f"worst relative error {cmp.worst_error:.2e} at R = {cmp.worst_R:.4g} (bound {cmp.bound:g}); "
      f"continuation's own estimate <= {cmp.error_estimate:.1e}")
assert cmp.converged and cmp.worst_error <= fr.REL_ERROR_BOUND
fig = flow_rule_figure(cmp)
assert any("worst" in t.get_text() for t in fig.axes[1].texts)

# inverse: R from a measured Fr (F' > 0.45 everywhere, so unique), with the propagated bound
inv = fr.flow_rule_inverse([0.05, 0.5, 2.0], BETA)
for F_, R_, b_ in zip([0.05, 0.5, 2.0], inv.R, inv.error_bound, strict=True):
    print(f"Fr = {F_:4.2f}  ->  R = {R_:.10f} +- {b_:.1e}")
np.testing.assert_allclose(fr.flow_rule(inv.R, BETA), [0.05, 0.5, 2.0], rtol=1e-12)

# dimensional rule: Jop glass beads at 24 deg; z_top = 0 is exact, z_top = d/2 measured
rh = JopRheology(GLASS_BEADS)
d = fr.flow_rule_dimensional(rh, 24.0, 20.0)
ex0 = solve_incline(GLASS_BEADS, 24.0, 20.0, rheology=rh, z_top=0.0)
ex5 = solve_incline(GLASS_BEADS, 24.0, 20.0, rheology=rh, z_top=0.5)
print(f"24 deg, H = 20 d: rule {d.Fr:.8f}, solver z_top = 0: {ex0.Fr:.8f} "
      f"(rel. diff {abs(d.Fr / ex0.Fr - 1):.1e}), z_top = d/2: {ex5.Fr:.8f} (+{ex5.Fr / d.Fr - 1:.2%})")
assert abs(d.Fr / ex0.Fr - 1) < fr.REL_ERROR_BOUND
assert 0 < ex5.Fr / d.Fr - 1 < fr.Z_TOP_HALF_CORRECTION

# the experimentalist's inverse: from <v>, H, theta the implied H_stop and A
v = float(d.Fr) * math.sqrt(20.0)
imp = fr.flow_rule_implied(v, 20.0, 24.0, rh)
print(f"<v> = {v:.6f} sqrt(gd), H = 20 d, 24 deg  ->  H_stop = {imp.hstop_over_d:.8f} "
      f"+- {imp.hstop_error_bound:.1e} d, A = {imp.A:.8f} +- {imp.A_error_bound:.1e}")
assert abs(imp.A - GLASS_BEADS.A) < 1e-9 and imp.A_error_bound < 1e-4
