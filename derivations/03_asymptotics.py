# %% [markdown]
# # 03 — Asymptotics of the incline problem
#
# Kamrin & Henann (2015), Sections 4–5.  We derive, with SymPy and mpmath, the limits of
# the steady problem and check each against the Chebyshev continuation of
# `ngf_spectral`, with the error law the asymptotics predict:
#
# 1. **onset** $R = H/H_{\rm stop}\to1^+$ (transcritical bifurcation; Eq. 18, the
#    dimensional problem with Robin BCs and $z_{\rm top}$);
# 2. **tall layers** $R\to\infty$: outer (Bagnold, Eq. 12), base layer, free-surface layer,
#    $Fr = \beta R - c_0 + c_1/R + c_{3/2}/R^{3/2} + c_2/R^2 + \dots + c_6/R^6 + O(R^{-7})$;
# 3. **slow flows**: the cosine profile and how the true profile leaves it;
# 4. **profile shape**: where the curvature changes sign; the surface shear rate;
# 5. **one universal Froude function**: every rheology with $z_{\rm top}=0$ maps onto
#    Eq. 18 with an angle-dependent $\beta_{\rm eff}(\theta)$ — why Fig. 5a does not collapse
#    and 5c does.
#
# The results are implemented in `ngf_spectral.analysis.asymptotics`; this notebook shows where
# they come from and asserts that code, algebra and numerics agree.  Nothing is written
# to disk (the figure is built with the Agg backend and only inspected).

# %%
import math

import matplotlib

matplotlib.use("Agg")
import mpmath as mp
import numpy as np
import sympy as sp

from ngf_spectral import (
    GLASS_BEADS,
    ConsistentRheology,
    JopRheology,
    LinearRheology,
    hstop_empirical,
)
from ngf_spectral.analysis import asymptotics as asy
from ngf_spectral.analysis.asymptotics import tall_layer
from ngf_spectral.analysis.incline import incline_curve, incline_problem, scaled_branch
from ngf_spectral.plotting.asymptotics_figure import asymptotics_figure
from ngf_spectral.solvers.continuation import follow_branch
from ngf_spectral.solvers.eigen import hstop_general
from ngf_spectral.symbolic.notebook import show

mp.mp.dps = 40
BETA = 0.136
branch = asy.eq18_branch(1e4, BETA)   # one continuation R = 1 .. 1e4 (a few seconds)


def fr18(R, tol=1e-12):
    return R * branch.solve_at(float(R), tol).first_moment()


# %% [markdown]
# ## 0. Two exact facts
#
# Eq. 18 is $\tilde g'' + \omega^2R^2(\tilde g - k\tilde z^{-1/2}\tilde g^2) = 0$,
# $\omega = \pi/2$, $k = 2/(5\beta)$, $\tilde g'(0) = 0$, $\tilde g(1) = 0$,
# $Fr = R\int_0^1\tilde z\tilde g\,d\tilde z$.
#
# * $\tilde g = G/k$ removes $k$: $G$ is universal, so $Fr(R;\beta) = \beta\,F(R)$ — every
#   coefficient below is proportional to $\beta$ and normalised profiles do not depend on it.
# * $\zeta = \Lambda\tilde z$, $\Lambda = \omega R$, $h = k\Lambda^{1/2}\tilde g$ turns Eq. 18 into the
#   parameter-free $h'' + h - \zeta^{-1/2}h^2 = 0$ on $[0,\Lambda]$: the *free-surface inner
#   problem is the whole problem*; only the base condition $h(\Lambda)=0$ remembers $R$.

# %%
zt, R_, k_, Lam, zeta = sp.symbols("ztilde R k Lambda zeta", positive=True)
w = sp.pi / 2
gt, G, h = sp.Function("gtilde"), sp.Function("G"), sp.Function("h")
eq18 = sp.diff(gt(zt), zt, 2) + w**2 * R_**2 * (gt(zt) - k_ * gt(zt) ** 2 / sp.sqrt(zt))
universal = sp.simplify(eq18.subs(gt(zt), G(zt) / k_).doit() * k_)
show("Eq. 18 with g = G/k (times k)", universal)
assert k_ not in universal.free_symbols
inner = eq18.subs(gt(zt), h(Lam * zt) / (k_ * sp.sqrt(Lam))).doit()
inner = sp.simplify((inner * k_ * sp.sqrt(Lam) / Lam**2).subs(R_, Lam / w).subs(zt, zeta / Lam))
show("Eq. 18 in zeta = Lambda z, h = k sqrt(Lambda) g", inner)
assert sp.simplify(inner - (sp.Subs(sp.diff(h(zeta), zeta, 2), zeta, zeta).doit() + h(zeta)
                            - h(zeta) ** 2 / sp.sqrt(zeta))) == 0
F_half = fr18(7.0) / BETA
np.testing.assert_allclose(scaled_branch(7.0, 0.3).solve_at(7.0).first_moment() * 7.0 / 0.3, F_half,
                           rtol=1e-9)
print("Fr(7; beta)/beta is the same for beta = 0.136 and 0.3:", F_half)

# %% [markdown]
# ## 1. Onset, $R\to1^+$
#
# Put $\varepsilon = R - 1$, $\tilde g = \varepsilon g_1 + \varepsilon^2 g_2 + \varepsilon^3 g_3 + \dots$,
# $L = d^2/dz^2 + \omega^2$ (self-adjoint with the BCs, kernel $\phi = \cos\omega z$).
#
# * $O(\varepsilon)$: $g_1 = A_1\phi$.
# * $O(\varepsilon^2)$: $Lg_2 = -2\omega^2A_1\phi + \omega^2kA_1^2z^{-1/2}\phi^2$; solvable iff the right side is
#   orthogonal to $\phi$: $A_1 = 2\int\phi^2 / (kJ_3) = 1/(kJ_3)$, $J_3 = \int_0^1 z^{-1/2}\cos^3(\omega z)dz$.
#   The amplitude is linear in $R-1$ because the nonlinearity is quadratic (transcritical).
# * $O(\varepsilon^3)$: the solvability of $g_3$ fixes the multiple $A_2$ of $\phi$ in $g_2$.
#
# $Fr = R\int z\tilde g = s_1\varepsilon + s_2\varepsilon^2 + \dots$ with $s_1 = A_1M_1$,
# $M_1 = \int_0^1 z\cos\omega z\,dz = 2/\pi - 4/\pi^2$.

# %%
z, eps, A1s, kk = sp.symbols("z epsilon A_1 k", positive=True)
phi = sp.cos(w * z)
J3s = sp.Symbol("J_3", positive=True)
# order eps^2 forcing and its projection on phi (the z^-1/2 phi^3 moment kept as J3)
proj = sp.integrate(-2 * w**2 * A1s * phi * phi, (z, 0, 1)) + w**2 * kk * A1s**2 * J3s
A1_sol = sp.solve(sp.Eq(proj, 0), A1s)
show("solvability at O(eps^2): A1", A1_sol)
assert sp.simplify(A1_sol[-1] - 1 / (kk * J3s)) == 0
# J3 in Fresnel integrals: cos^3 = (3 cos + cos 3)/4 and int_0^1 z^-1/2 cos(n w z) dz = (2/sqrt n) C(sqrt n)
J3_closed = sp.Rational(3, 4) * 2 * sp.fresnelc(1) + sp.Rational(1, 4) * 2 / sp.sqrt(3) * sp.fresnelc(sp.sqrt(3))
show("J3", J3_closed)
J3_quad = mp.quad(lambda t: 2 * mp.cos(mp.pi / 2 * t * t) ** 3, [0, 1])
J3_val = sp.N(J3_closed, 40)
print("J3 closed form =", J3_val, "  quadrature (z = t^2) =", J3_quad)
assert abs(mp.mpf(str(J3_val)) - J3_quad) < mp.mpf(10) ** -35
M1_s = sp.integrate(z * phi, (z, 0, 1))
assert sp.simplify(M1_s - (2 / sp.pi - 4 / sp.pi**2)) == 0
slope_closed = sp.Rational(5, 2) * sp.Symbol("beta") * M1_s / J3_closed
show("dFr/dR at R = 1", slope_closed)

on = asy.onset_expansion(BETA)
print(f"s1 = {on.slope:.15f}  (mpmath, {on.digits} digits, rel. error {on.error_estimate:.1e})")
print(f"s2 = {on.second:.15f}  A1 = {on.amplitude:.15f}  A2 = {on.amplitude_second:.15f}")
assert abs(on.slope - float(slope_closed.subs("beta", BETA).evalf(30))) < 1e-15

# %% [markdown]
# **Check.** $Fr/(R-1) = s_1 + s_2(R-1) + O((R-1)^2)$ and $\tilde g(0)/(R-1) = A_1 + A_2(R-1) + \dots$:
# the continuation near $R = 1$ (branch started at the bifurcation) against the two-term theory.
# The residual divided by $(R-1)^2$ stays bounded — the predicted $O((R-1)^2)$.

# %%
print("     R-1        Fr/(R-1)        s1+s2 eps       resid/eps^2     g(0)/eps - A1 - A2 eps")
resid = []
for e in [1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2]:
    st = branch.solve_at(1 + e, 1e-13)
    fr = (1 + e) * st.first_moment()
    r = fr / e - (on.slope + on.second * e)
    resid.append(r / e**2)
    print(f"  {e:8.1e}  {fr / e:.12f}  {on.slope + on.second * e:.12f}  {r / e**2:+.5f}  "
          f"{(st.g_surface / e - on.amplitude - on.amplitude_second * e) / e:+.4f}")
resid = np.array(resid)
assert np.all(np.abs(resid[2:]) < 0.1) and np.ptp(resid[2:]) < 0.02   # an O(eps^2) remainder, s3 ~ const
print(f"third coefficient (fitted, not derived): s3 ~ {resid[2]:.4f}")

# %% [markdown]
# ### The dimensional problem, any $\theta$, Robin BCs and $z_{\rm top}$
#
# $g'' + ag - bg^2/\sqrt{z+z_{\rm top}} = 0$ on $[0,H]$, $g - \ell_s g' = 0$ at $z=0$,
# $g + \ell_b g' = 0$ at $z = H$, lengths fixed in $d$ while $H$ varies.  On $x = z/H$ the
# critical mode is $\phi = \cos(\omega x - \delta)$ with
# $\omega = \sqrt a H_{\rm stop} = \pi - \arctan(\ell_s\sqrt a) - \arctan(\ell_b\sqrt a)$
# and $\delta = \pi/2 - \arctan(\ell_s\sqrt a)$.  The Robin conditions themselves depend on $H$
# ($\ell/H$), so the solvability condition (Lagrange identity) picks up boundary terms:
#
# $$A = \frac{2\omega^2\int_0^1\phi^2 + \phi(1)\phi'(1) - \phi(0)\phi'(0)}{bH_{\rm stop}^2\int_0^1\phi^3(H_{\rm stop}x+z_{\rm top})^{-1/2}dx},\qquad
# \frac{dFr}{dR}\Big|_{1} = \mu\sqrt{H_{\rm stop}}\,A\int_0^1x\phi\,dx .$$
#
# Check the boundary terms symbolically (Robin at both ends), then against continuation.

# %%
x, lam_s, lam_b, Aa = sp.symbols("x lambda_s lambda_b A")
om, dl = sp.symbols("omega delta", positive=True)
g2 = sp.Function("g2")
ph = sp.cos(om * x - dl)
# Lagrange identity boundary term [phi g2' - g2 phi']_0^1 with the O(eps^2) Robin data:
# g2(0) = lam_s g2'(0) - lam_s A phi'(0),  g2(1) = -lam_b g2'(1) + lam_b A phi'(1)  (lam = ell/H_stop)
p0, dp0, p1, dp1, q0, q1 = sp.symbols("p0 dp0 p1 dp1 q0 q1")  # phi, phi' and g2' at the ends
bt = (p1 * q1 - (-lam_b * q1 + lam_b * Aa * dp1) * dp1) - (p0 * q0 - (lam_s * q0 - lam_s * Aa * dp0) * dp0)
bt = bt.subs({p0: lam_s * dp0, p1: -lam_b * dp1})        # phi satisfies the Robin conditions
target = Aa * (p1 * dp1 - p0 * dp0)
assert sp.simplify(bt - target.subs({p0: lam_s * dp0, p1: -lam_b * dp1})) == 0
print("boundary terms = A (phi(1) phi'(1) - phi(0) phi'(0))  [checked]")

rh_jop = JopRheology(GLASS_BEADS)
print("  theta  z_top  surface    base        H_stop/d    slope (theory)  Fr/(R-1) at R-1 = 1e-3, 2e-3 -> extrapolated")
for th, ztop, sbc, bbc in [(25.0, 0.0, "neumann", "dirichlet"), (25.0, 0.5, "neumann", "dirichlet"),
                           (27.0, 0.5, "robin:2", "robin:0.7"), (23.0, 0.0, "dirichlet", "robin:1.5")]:
    o = asy.onset_slope_jop(GLASS_BEADS, th, ztop, surface=sbc, base=bbc)
    pr = incline_problem(rh_jop, th, 10.0, z_top=ztop, surface=sbc, base=bbc)
    hs = hstop_general(pr)
    assert abs(hs / o.hstop_over_d - 1) < 1e-12
    br = follow_branch(pr.with_H, hs, 1.003 * hs, tol=1e-12)
    mu = math.tan(math.radians(th))
    q = [mu * br.solve_at(hs * (1 + e), 1e-12).first_moment() / (hs * (1 + e)) ** 1.5 / e for e in (1e-3, 2e-3)]
    extrap = 2 * q[0] - q[1]
    print(f"  {th:5.1f}  {ztop:4.1f}  {sbc:9s}  {bbc:10s}  {o.hstop_over_d:.10f}  {o.slope_R:.10f}  "
          f"{q[0]:.10f} {q[1]:.10f} -> {extrap:.10f}")
    assert abs(extrap / o.slope_R - 1) < 1e-5
o_jop = asy.onset_slope_jop(GLASS_BEADS, 25.0)
print(f"Jop, 25 deg, z_top = 0: slope {o_jop.slope_R:.12f} = (beta_eff/beta) s1 = "
      f"{o_jop.beta_eff / BETA * on.slope:.12f}")
assert abs(o_jop.slope_R - o_jop.beta_eff / BETA * on.slope) < 1e-14

# %% [markdown]
# ## 2. Tall layers, $R\to\infty$
#
# ### Outer solution
# Away from both boundaries the $g''$ term is $O(\Lambda^{-2})$: the outer expansion
# $h\sim\sqrt\zeta\sum_m a_m\zeta^{-2m}$ has $a_0 = 1$ (the local, Bagnold fluidity
# $\tilde g = \sqrt{\tilde z}/k$, $Fr = \beta R$) and the recursion below.  It diverges
# ($a_{m+1}/a_m\approx4m^2$): optimally truncated its error is $\sim e^{-\zeta}$ — which is
# also the decay rate of every inner correction, so there are **no logarithms**.

# %%
n_outer = 6
a_sym = sp.symbols(f"a1:{n_outer + 1}")
q_ser = sum(a_sym[i] * zeta ** (-2 * (i + 1)) for i in range(n_outer))
h_ser = sp.sqrt(zeta) * (1 + q_ser)
res = sp.expand((sp.diff(h_ser, zeta, 2) + h_ser - h_ser**2 / sp.sqrt(zeta)) / sp.sqrt(zeta))
sol = {}
for i in range(n_outer):
    sol[a_sym[i]] = sp.solve(res.subs(sol).coeff(zeta, -2 * (i + 1)), a_sym[i])[0]
print("outer coefficients a_1..a_6 (SymPy):", [sol[a] for a in a_sym])
assert [float(sol[a]) for a in a_sym] == tall_layer.outer_coefficients(n_outer)[1:]

# %% [markdown]
# ### Base layer
# With $X = \Lambda(1-\tilde z)$ and $Y = k\tilde g$: $Y'' = Y^2 - Y$ at leading order,
# $Y(0) = 0$, $Y\to1$.  Multiplying by $Y'$ gives the first integral
# $Y'^2 = \tfrac23Y^3 - Y^2 + \tfrac13 = \tfrac13(1-Y)^2(2Y+1)$, and then
# $1 - Y_0 = \tfrac32\,\mathrm{sech}^2(X/2 + c)$, $\tanh c = 1/\sqrt3$.
# The fluidity deficit gives the first correction: $Fr\supset(R/k)\Lambda^{-1}\int_0^\infty(Y_0-1)\,dX$,
#
# $$c_0 = \frac{5\beta}{\pi}\int_0^\infty(1-Y_0)\,dX = \frac{5\beta(3-\sqrt3)}{\pi}.$$

# %%
Xs, Ys, Yp = sp.symbols("X Y Yprime", positive=True)
C1 = sp.Symbol("C1")
first_integral = sp.integrate(Ys**2 - Ys, Ys) * 2 + C1        # (Y')^2 = 2 int (Y^2 - Y) dY + C1
C1v = sp.solve(first_integral.subs(Ys, 1), C1)[0]               # Y' = 0 at Y = 1
fi = sp.factor(first_integral.subs(C1, C1v))
show("(Y')^2", fi)
assert sp.simplify(fi - (1 - Ys) ** 2 * (2 * Ys + 1) / 3) == 0
cb = sp.atanh(1 / sp.sqrt(3))
Y0 = 1 - sp.Rational(3, 2) * sp.sech(Xs / 2 + cb) ** 2
ode_res = (sp.diff(Y0, Xs, 2) - (Y0**2 - Y0)).rewrite(sp.exp)
assert sp.simplify(ode_res) == 0 and sp.simplify(Y0.subs(Xs, 0).rewrite(sp.exp)) == 0
tt = sp.Symbol("t", positive=True)                              # t = tanh(X/2 + c)
t0 = 1 / sp.sqrt(3)
jac = 2 / (1 - tt**2)                                           # dX = 2 dt/(1 - t^2)
deficit = sp.integrate(sp.Rational(3, 2) * (1 - tt**2) * jac, (tt, t0, 1))
show("int_0^inf (1 - Y0) dX", sp.nsimplify(deficit))
assert sp.simplify(deficit - (3 - sp.sqrt(3))) == 0
tall = asy.tall_layer_expansion(BETA)
c0_exact = 5 * BETA * (3 - math.sqrt(3)) / math.pi
print(f"c0 = 5 beta (3 - sqrt 3)/pi = {c0_exact:.15f};  beta R - Fr at R = 1e4: {BETA * 1e4 - fr18(1e4):.11f}")
assert abs(tall.c0 - c0_exact) < 1e-15

# %% [markdown]
# ### Next orders of the base layer
# $Y = Y_0 + Y_1/\Lambda + Y_2/\Lambda^2 + \dots$ in $Y'' + Y - (1 - X/\Lambda)^{-1/2}Y^2 = 0$; each
# $W_n = Y_n - P_n(X)$ ($P_n$ the outer series re-expanded at the base: $P_1 = -X/2$,
# $P_2 = -X^2/8 - 1/4$, …) decays and solves $\mathcal L W_n = f_n$,
# $\mathcal L = d^2/dX^2 + 1 - 2Y_0$ — a Pöschl–Teller operator whose decaying kernel is the
# translation mode $Y_0'$.  The base layer adds $(5\beta/\pi)B_n\Lambda^{-n}$ to Fr with
# $B_n = \int_0^\infty(W_n - XW_{n-1})\,dX$ (the weight $\tilde z = 1 - X/\Lambda$).
#
# $B_1$ in closed form without solving for $W_1$: $\mathcal L W_1 = \tfrac X2(1-Y_0)^2$, and the
# symmetries of the $Y_0$ family give $\mathcal L[1 - XY_0' - 2Y_0] = 1$, so with
# $\psi = 1 - XY_0' - 2Y_0 - Y_0'/Y_0'(0)$ ($\psi(0) = 0$),
# $\int W_1 = \int\psi\,\tfrac X2(1-Y_0)^2\,dX$.  Then $B_1 = \int W_1 + \int X(1-Y_0)$.

# %%
Lop = lambda f: sp.diff(f, Xs, 2) + (1 - 2 * Y0) * f      # noqa: E731
psi = 1 - Xs * sp.diff(Y0, Xs) - 2 * Y0 - sp.diff(Y0, Xs) / sp.diff(Y0, Xs).subs(Xs, 0)
assert sp.simplify((Lop(psi) - 1).rewrite(sp.exp)) == 0 and sp.simplify(psi.subs(Xs, 0)) == 0
print("L[psi] = 1, psi(0) = 0  [SymPy]")
I_x = sp.integrate(sp.expand(2 * (sp.atanh(tt) - cb) * sp.Rational(3, 2) * (1 - tt**2) * jac), (tt, t0, 1))
print("int_0^inf X (1 - Y0) dX =", sp.simplify(I_x), "=", sp.N(I_x, 20))
assert abs(float(I_x) - 6 * math.log(3 - math.sqrt(3))) < 1e-14
cm = mp.atanh(1 / mp.sqrt(3))
Y0m = lambda X: 1 - mp.mpf(3) / 2 * mp.sech(X / 2 + cm) ** 2                         # noqa: E731
Y0pm = lambda X: mp.mpf(3) / 2 * mp.sech(X / 2 + cm) ** 2 * mp.tanh(X / 2 + cm)        # noqa: E731
psim = lambda X: 1 - X * Y0pm(X) - 2 * Y0m(X) - Y0pm(X) / Y0pm(0)                      # noqa: E731
I_W1 = mp.quad(lambda X: psim(X) * X / 2 * (1 - Y0m(X)) ** 2, [0, 2, 5, 10, 20, 40, 120])
ident = mp.pslq([I_W1, 1, mp.log(3 - mp.sqrt(3)), mp.sqrt(3), mp.log(2), mp.pi**2], maxcoeff=10**4,
                maxsteps=10**5)
print("int W1 (40 digits) =", I_W1, "\nPSLQ relation [int W1, 1, ln(3-sqrt3), sqrt3, ln2, pi^2]:", ident)
closed_W1 = mp.mpf(2) / 5 + mp.mpf(9) / 5 * mp.log(3 - mp.sqrt(3)) - mp.mpf(3) / 5 * mp.sqrt(3)
assert abs(I_W1 - closed_W1) < mp.mpf(10) ** -35
B1 = closed_W1 + 6 * mp.log(3 - mp.sqrt(3))
print("B1 = 2/5 + (39/5) ln(3 - sqrt3) - (3/5) sqrt3 =", B1, "; spectral:", tall.base.B[1])
assert abs(float(B1) - tall.base.B[1]) < 1e-13
c1_exact = BETA * (78 * math.log(3 - math.sqrt(3)) - 6 * math.sqrt(3) - 1) / math.pi**2
print(f"c1 = (10 beta/pi^2)(B1 - 1/2) = beta (78 ln(3 - sqrt3) - 6 sqrt3 - 1)/pi^2 = {c1_exact:.15f}")
assert abs(tall.c1 - c1_exact) < 1e-15
print("B_n (spectral, n = 0..6):", np.array(tall.base.B), "\n  errors:", np.array(tall.base.error_estimate))

# %% [markdown]
# ### Free-surface layer
# Near $\tilde z = 0$ the outer series fails at $\tilde z\sim1/\Lambda$ ($a_1\zeta^{-2}\sim1$).  The inner
# variables $\zeta = \Lambda\tilde z$, $\tilde g = \Lambda^{-1/2}h/k$ give — exactly, see §0 —
# $h'' + h - \zeta^{-1/2}h^2 = 0$, $h'(0) = 0$, $h\sim\sqrt\zeta$.  It has **no first integral**
# (not autonomous), so we solve it spectrally in $s = \sqrt\zeta$ (first-order system, smooth
# coefficients), with the optimally truncated outer series as the far condition.  Its trace in Fr:
#
# $$R\!\int_0^1\!\tilde z\,\tilde g\,d\tilde z \supset \frac{R}{k\Lambda^{5/2}}\!\int_0^\Lambda\!\zeta h\,d\zeta
# = \frac{R}{k\Lambda^{5/2}}\Big[\tfrac25\Lambda^{5/2} - \tfrac12\Lambda^{1/2} + D - \sum_{j\ge2}\frac{a_j\Lambda^{5/2-2j}}{2j-5/2}\Big],$$
#
# $D = \int_0^\infty\zeta(h - \sqrt\zeta + \tfrac14\zeta^{-3/2})\,d\zeta$.  So the surface layer first
# enters at $R^{-3/2}$ — and **only there**: all other powers are integers.  The surface
# fluidity $\tilde g(0) = h(0)/(k\sqrt\Lambda)$ is exact up to exponentially small terms.

# %%
sl = asy.surface_layer()
print(f"h(0) = {sl.h0:.14f},  D = {sl.D:.14f}  (N = {sl.N}, L = {sl.L}, error {sl.error_estimate:.1e})")
for R in (20.0, 200.0, 2000.0):
    gs = branch.solve_at(R, 1e-12).g_surface
    print(f"  R = {R:6g}: g(0) sqrt(R) = {gs * math.sqrt(R):.14f}  vs (5 beta/2) sqrt(2/pi) h(0) = "
          f"{tall.g_surface_coefficient:.14f}")
    assert abs(gs * math.sqrt(R) / tall.g_surface_coefficient - 1) < 1e-11

# %% [markdown]
# ### The expansion and its check against the continuation up to $R = 10^4$
#
# Collecting outer, base and surface contributions in $\Lambda = \pi R/2$:
#
# $$Fr = \frac{5\beta}{\pi}\Big[\tfrac25\Lambda + B_0 + \frac{B_1 - \frac12}{\Lambda} + \frac{D}{\Lambda^{3/2}}
# + \frac{B_2}{\Lambda^2} + \frac{B_3 + \frac23}{\Lambda^3} + \frac{B_4}{\Lambda^4} + \frac{B_5 + \frac{65}{14}}{\Lambda^5}
# + \frac{B_6}{\Lambda^6} + O(\Lambda^{-7})\Big].$$
#
# Each coefficient is checked two ways: (i) the remainder after the previous terms,
# multiplied by $R^{-e}$, approaches the coefficient; (ii) a least-squares fit of the
# remainder (the coefficient and two further free terms) over the $R$ where it exceeds the
# numerical noise.

# %%
coef_names = ["beta", "-c0", "c1", "c3_2", "c2", "c3", "c4", "c5", "c6"]
exps = np.array(tall.exponents)
cvals = np.array(tall.coefficients)
Rg = np.geomspace(12.0, 1e4, 48)
Frg, Eg = [], []
for r in Rg:
    st = branch.solve_at(float(r), 1e-13)
    Frg.append(r * st.first_moment())
    Eg.append(max(st.error_estimate, 2e-16) * Frg[-1])
Frg, Eg = np.array(Frg), np.array(Eg)
print(" term    closed form / derived     fitted from numerics   rel. diff   R window")
fit_err = {}
for kx in range(1, len(exps)):
    y = Frg - sum(cvals[j] * Rg ** exps[j] for j in range(kx))
    sel = np.abs(y) > 3e3 * np.maximum(Eg, 1e-14)
    cols = [exps[j] for j in range(kx, min(kx + 3, len(exps)))]
    cols += [tall.remainder_order] * (3 - len(cols))
    M = np.array([Rg[sel] ** e for e in cols[:3]]).T
    sol_fit = np.linalg.lstsq(M / np.abs(y[sel])[:, None], y[sel] / np.abs(y[sel]), rcond=None)[0]
    fit_err[coef_names[kx]] = abs(sol_fit[0] / cvals[kx] - 1)
    print(f" {coef_names[kx]:5s}  {cvals[kx]:+.14f}     {sol_fit[0]:+.10f}       {fit_err[coef_names[kx]]:.1e}   "
          f"[{Rg[sel].min():.0f}, {Rg[sel].max():.0f}]")
assert fit_err["-c0"] < 1e-5 and fit_err["c1"] < 1e-3 and fit_err["c3_2"] < 1e-3
assert fit_err["c2"] < 1e-2 and fit_err["c3"] < 1e-2 and fit_err["c4"] < 3e-2 and fit_err["c5"] < 5e-2
print("\n R        Fr (continuation)      |Fr - all 9 terms|   R^7 x that   numerical error")
for r in (10.0, 20.0, 50.0, 100.0, 300.0):
    st = branch.solve_at(r, 1e-13)
    fr = r * st.first_moment()
    rem = fr - tall.fr(r)
    print(f" {r:6g}  {fr:.14f}  {abs(rem):.2e}            {rem * r**7:+8.2f}     {fr * st.error_estimate:.1e}")
    assert abs(rem) < 20 * r**-7 + 1e-12

# %% [markdown]
# ## 3. Slow flows: the cosine profile
#
# Neglecting $g^2$: $\tilde g\propto\cos(\pi\tilde z/2)$ and $v/v_s = 1 - \sin(\pi\tilde z/2)$ (the paper's remark).
# The $O(\varepsilon^2)$ onset solution gives the first departure,
# $v/v_s = 1 - \sin(\pi\tilde z/2) + (R-1)\,\delta_1(\tilde z) + O((R-1)^2)$;
# $\sup|\delta_1|$ is the *onset rate*.  For $R\to\infty$ the departure tends to
# $\sup|\sin(\pi x/2) - x^{3/2}|$ (the Bagnold shape), and the departure from Bagnold decays as
# $3(3-\sqrt3)/(\pi R)$ — the base-layer deficit — with a composite prediction accurate to
# $O(\log R/R^2)$.

# %%
Rd = np.array([1.001, 1.01, 1.1, 1.5, 2, 3, 5, 10, 20, 50, 100, 1000, 1e4])
dev = asy.cosine_profile_deviation(Rd, branch=branch)
print(f"onset rate sup|delta1| = {dev.cosine_onset_rate:.10f};  tall limit sup|sin - x^1.5| = "
      f"{dev.cosine_tall_limit:.10f}")
print("      R     from cosine   /(R-1)      from Bagnold   x R     composite prediction")
for r, dc, db, p in zip(dev.R, dev.cosine, dev.bagnold, dev.bagnold_prediction, strict=True):
    print(f" {r:8.4g}   {dc:.6f}   {dc / (r - 1):.6f}   {db:.3e}   {db * r:.5f}   {p:.6e}")
assert abs(dev.cosine[0] / (Rd[0] - 1) / dev.cosine_onset_rate - 1) < 2e-3
assert abs(dev.cosine[-1] - dev.cosine_tall_limit) < 1e-3
big = Rd >= 10
assert np.all(np.abs(dev.bagnold[big] / dev.bagnold_prediction[big] - 1) < 1.0 / Rd[big])
print(f"leading Bagnold rate 3 (3 - sqrt 3)/pi = {3 * (3 - math.sqrt(3)) / math.pi:.6f}")

# %% [markdown]
# ## 4. Profile shape: concave up, linear, concave down
#
# The mean of $v''$ cannot serve as the measure: $\int_0^H v''dz = v'(H) - v'(0) = \mu g(0) > 0$ for
# every profile (the base layer always brings $g$ to 0).  We use the signed area between the
# normalised profile and its chord, $\int_0^1(v/v_s - (1-x))dx = \langle v\rangle/v_s - 1/2
# = \int z\tilde g/\int\tilde g - 1/2$ ($1/2 - 2/\pi$ for the cosine, $+1/10$ for Bagnold), and, as a
# second measure, the least-squares coefficient $c$ of $v/v_s - (1 - x)\approx c\,x(1-x)$.

# %%
cc = asy.curvature_sign_change_R(branch=branch)
print(f"curvature sign change: chord measure R* = {cc.R_chord:.8f}, quadratic measure R* = "
      f"{cc.R_quadratic:.8f}  (error {cc.error_estimate:.1e})")
m_on = asy.shape_measures(branch.solve_at(1.0001))
m_tall = asy.shape_measures(branch.solve_at(1e4))
print(f"chord measure: {m_on[0]:+.6f} at R = 1.0001 (1/2 - 2/pi = {0.5 - 2 / math.pi:+.6f}), "
      f"{m_tall[0]:+.6f} at R = 1e4 (Bagnold 0.1)")
assert 4.0 < cc.R_quadratic < cc.R_chord < 5.0
assert abs(m_on[0] - (0.5 - 2 / math.pi)) < 1e-4 and abs(m_tall[0] - 0.1) < 1e-3
# the paper's heights at 24 deg (Fig. 4b): 1.1, 1.9, 2.7 concave up; 6.4, 20 concave down
print("paper's H/H_stop:", [(r, "up" if asy.shape_measures(branch.solve_at(r))[0] < 0 else "down")
                            for r in (1.1, 1.9, 2.7, 4.1, 6.4, 20.0)])
for th in (22.5, 25.0, 30.0):
    print(f"surface shear rate of a tall Jop layer at {th} deg: mu g(0) -> {asy.surface_shear_rate_limit(rh_jop, th):.6f}"
          " sqrt(G/d)  (Bagnold: 0)")

# %% [markdown]
# ## 5. One universal Froude function
#
# With $z_{\rm top} = 0$ every rheology of the unified form gives $g'' + ag - bg^2/\sqrt z = 0$
# with $a = kI_{\rm loc}/A^2$, $b = k\mu/(A^2\sqrt{\phi\cos\theta})$.  Put $z = Hx$, $H = RH_{\rm stop}$,
# $H_{\rm stop} = \pi/(2\sqrt a)$ and $g = (a/b)\sqrt H\,G(x)$: the equation becomes the universal
# $G'' + \omega^2R^2(G - x^{-1/2}G^2) = 0$ of §0, and $Fr = \mu H^{-3/2}\int_0^Hzg\,dz$ becomes
# $(\beta_{\rm eff}/\beta)\,Fr_{18}(R)$ with
#
# $$\beta_{\rm eff} = \frac{\pi}{5}\frac{\mu\sqrt a}{b} = \frac25 I_{\rm loc}(\mu)\sqrt{\phi\cos\theta}\,\frac{H_{\rm stop}}{d}.$$

# %%
aS, bS, HS, muS, Rr, Gf = sp.symbols("a b H mu R", positive=True) + (sp.Function("G"),)
xS = sp.Symbol("x", positive=True)
gS = (aS / bS) * sp.sqrt(HS) * Gf(xS)
# steady equation in x = z/H: g_xx/H^2 + a g - b g^2/sqrt(H x)
steady = sp.diff(gS, xS, 2) / HS**2 + aS * gS - bS * gS**2 / sp.sqrt(HS * xS)
mapped = sp.simplify(steady * HS**2 / ((aS / bS) * sp.sqrt(HS)))
mapped = sp.simplify(mapped.subs(HS, Rr * sp.pi / (2 * sp.sqrt(aS))))
show("mapped steady equation", mapped)
assert sp.simplify(mapped - (sp.diff(Gf(xS), xS, 2) + sp.pi**2 * Rr**2 / 4 * (Gf(xS) - Gf(xS) ** 2 / sp.sqrt(xS)))) == 0
M_G = sp.Symbol("M_G", positive=True)   # int_0^1 x G dx
Fr_map = muS * HS ** sp.Rational(-3, 2) * HS**2 * (aS / bS) * sp.sqrt(HS) * M_G
Fr_18 = sp.Rational(5, 2) * sp.Symbol("beta") * Rr * M_G
beff_sym = sp.simplify((Fr_map / Fr_18 * sp.Symbol("beta")).subs(HS, Rr * sp.pi / (2 * sp.sqrt(aS))))
show("beta_eff", beff_sym)
assert sp.simplify(beff_sym - sp.pi / 5 * muS * sp.sqrt(aS) / bS) == 0

# %% [markdown]
# Numerically: random materials and angles, Jop and linear rheologies (and the consistent one
# with constant B), dimensional continuation at $z_{\rm top} = 0$ against the scaled Eq. 18 curve.

# %%
rng = np.random.default_rng(3)
worst = 0.0
for _ in range(4):
    mat = GLASS_BEADS.replace(mu_s=rng.uniform(0.3, 0.45), A=rng.uniform(0.3, 0.8), b=rng.uniform(0.6, 1.4),
                              phi=rng.uniform(0.55, 0.64))
    mat = mat.replace(mu2=mat.mu_s + rng.uniform(0.15, 0.35))
    for rh in (JopRheology(mat), LinearRheology(mat), ConsistentRheology(mat, B=2.17)):
        lo, hi = rh.theta_range_deg
        th = float(rng.uniform(lo + 0.1 * (min(hi, 40) - lo), lo + 0.9 * (min(hi, 40) - lo)))
        hs = float(rh.hstop(th))
        Hs = hs * np.array([1.3, 4.0, 25.0])
        fl = incline_curve(mat, th, Hs, rheology=rh, z_top=0.0, tol=1e-11)
        pred = asy.universal_froude(rh, th, Hs, branch=branch)
        worst = max(worst, float(np.max(np.abs(np.array([f.Fr for f in fl]) / pred - 1))))
print(f"largest relative deviation from (beta_eff/beta) Fr_18(H/H_stop): {worst:.1e}")
assert worst < 1e-8

# %% [markdown]
# ### $\beta_{\rm eff}(\theta)$ for glass beads, and the paper's Fig. 5
#
# * **5a** (Jop, theoretical $H_{\rm stop}$): $Fr(\theta,H) = (\beta_{\rm eff}(\theta)/\beta)Fr_{18}(H/H_{\rm stop})$, so the
#   six curves are the *same* curve scaled by $\beta_{\rm eff}/\beta$, which runs from about 0.34 to 1.50 —
#   a factor 4.5 between 22.5° and 30°: no collapse.
# * **5c** (consistent rheology, exact $B$): $\beta_{\rm eff}\equiv\beta$: exact collapse.  With the constant
#   $B = 2.17$, $\beta_{\rm eff} = \tfrac25\sqrt{\phi\cos\theta}/B$ varies by ±1.6%.
# * **5b** (Jop against the empirical $H_{\rm stop}$): the tall-layer slope is
#   $\beta_{\rm eff}H^{\rm emp}_{\rm stop}/H^{\rm th}_{\rm stop} = \tfrac25 I_0L_0\sqrt{\phi\cos\theta}$ — constant up to
#   $\sqrt{\cos\theta}$ because Jop's rheology was *fitted* with Eq. 14: the tall layers collapse.

# %%
angles = np.array([22.5, 24.0, 25.5, 27.0, 28.5, 30.0])
rows = {
    "jop": asy.beta_eff(JopRheology(GLASS_BEADS), angles),
    "linear": asy.beta_eff(LinearRheology(GLASS_BEADS), angles),
    "consistent (exact B)": asy.beta_eff(ConsistentRheology(GLASS_BEADS, beta=BETA), angles),
    "consistent (B = 2.17)": asy.beta_eff(ConsistentRheology(GLASS_BEADS, B=2.17), angles),
}
slope_5b = rows["jop"] * hstop_empirical(angles) / JopRheology(GLASS_BEADS).hstop(angles)
print("theta:                 " + "  ".join(f"{t:7.1f}" for t in angles))
for name, vals in rows.items():
    print(f"{name:22s} " + "  ".join(f"{v:7.4f}" for v in vals))
print(f"{'5b tall slope':22s} " + "  ".join(f"{v:7.4f}" for v in slope_5b))
print(f"Jop beta_eff/beta from {rows['jop'].min() / BETA:.3f} to {rows['jop'].max() / BETA:.3f} "
      f"(ratio {rows['jop'].max() / rows['jop'].min():.2f})")
assert np.allclose(rows["consistent (exact B)"], BETA, rtol=1e-13)
m = GLASS_BEADS
np.testing.assert_allclose(slope_5b, 0.4 * m.I0 * 1.65 * np.sqrt(m.phi * np.cos(np.radians(angles))),
                           rtol=1e-12)

# %% [markdown]
# ### How much $z_{\rm top} = d/2$ breaks the identity
# For tall layers the surface pressure offset changes the local flux:
# $\int_0^Hz\sqrt{z+z_{\rm top}}\,dz = \tfrac25H^{5/2}(1 + \tfrac56z_{\rm top}/H + \dots)$, so
# $Fr(z_{\rm top})/Fr(0) - 1\approx\tfrac56 z_{\rm top}/H$; near onset the effect is much larger
# (the onset slope at 25° doubles, since $H_{\rm stop}\approx2d$ there).

# %%
H_paper = np.array([12.0, 20.0, 40.0, 80.0])
print("theta   H/d:      " + "  ".join(f"{h:8.0f}" for h in H_paper) + "    onset slope z_top=0.5 / z_top=0")
for th in angles:
    fl = incline_curve(GLASS_BEADS, th, H_paper, rheology="jop", z_top=0.5)
    defect = np.array([f.Fr for f in fl]) / asy.universal_froude(rh_jop, th, H_paper, branch=branch) - 1
    ratio = asy.onset_slope_jop(GLASS_BEADS, th, 0.5).slope_R / asy.onset_slope_jop(GLASS_BEADS, th, 0.0).slope_R
    print(f"{th:5.1f}   defect:   " + "  ".join(f"{d:+8.4f}" for d in defect) + f"    {ratio:.3f}")
    np.testing.assert_allclose(defect[-1], 5 / 6 * 0.5 / H_paper[-1], rtol=0.1)
print("(5/6) z_top/H:    " + "  ".join(f"{5 / 6 * 0.5 / h:+8.4f}" for h in H_paper))

# %% [markdown]
# ## 6. The figure
# `asy.asymptotics_figure` draws: the onset ($Fr/(R-1)$ against $s_1 + s_2(R-1)$), the remainders
# of the tall-layer expansion after each term (each falling with the next power), the profile
# deviations from the cosine and Bagnold shapes, and the two curvature measures with $R^*$.

# %%
cmp = asy.compare_with_numerics(BETA, R_max=1e4, branch=branch)
fig = asymptotics_figure(cmp)
assert len(fig.axes) == 4
print("figure built:", [ax.get_title() for ax in fig.axes])
print("\nall asymptotic results verified against the numerics")
