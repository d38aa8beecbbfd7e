# %% [markdown]
# # 05 — Hysteresis: H_start and H_stop from one nonlocal model
#
# The paper (Kamrin & Henann 2015, end of Sec. 3) notes that "without a bistable term in our
# dynamics, a distinct $H_{\rm start}$ curve does not arise theoretically".  Here we add the
# bistable term through the local law and get both curves from one model:
#
# 1. the velocity-weakening law $\mu_{\rm loc}(I)$ and its dynamics, derived in SymPy, and the
#    reduction to the paper's Eq. 7 at $\delta\mu = 0$;
# 2. $H_{\rm start}$: the loss of stability of rest is Jop's for every $\delta\mu$ (Eq. 11);
# 3. the normal form at $H_{\rm start}$ (solvability): its sign, in closed form, is the sign of
#    $\mu - \mu_2 + \alpha I_0/I_w$ -- subcritical for every $\delta\mu > 0$;
# 4. $H_{\rm stop}$ = the fold of the flowing branch, solved for directly, against an independent
#    shooting computation;
# 5. thick layers: a Maxwell condition on the base front sets $\theta_{\rm stop}(\infty)$, and
#    $H_{\rm stop} \sim C/(\tan\theta - \mu_M)$ near it;
# 6. how far apart the two curves come out for glass beads, and what can (and cannot) be
#    compared with the literature from here.
#
# Implemented in `ngf_spectral.model.velocity_weakening`, `ngf_spectral.symbolic.velocity_weakening`,
# `ngf_spectral.solvers.fold`, `ngf_spectral.analysis.hysteresis` and `...hysteresis_loop`
# (the method-of-lines loop, ~20 s, is in the main job's figure `hysteresis_loop`, not here).

# %%
import math
import time

import numpy as np
import sympy as sp

from ngf_spectral.analysis import hysteresis as hy
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
from ngf_spectral.symbolic import velocity_weakening as svw

T0 = time.perf_counter()
RH = VelocityWeakeningRheology(GLASS_BEADS, 0.02)
print(f"delta_mu = {RH.delta_mu}, width = {RH.width}: alpha = {RH.alpha:.6g}, I_w = {RH.I_w:.6g}, "
      f"I_m = {RH.I_m:.6g}, mu_m = {RH.mu_m:.6g}")

# %% [markdown]
# ## 1. The law and the dynamics
#
# $\mu_{\rm loc}(I) = \mu_s + \Delta\mu\,I/(I_0 + I) - \alpha\,x/(1+x)^2$, $x = I/I_w$,
# $I_w = w\,\delta\mu/b$; $\alpha$ is solved so that $\min\mu_{\rm loc} = \mu_s - \delta\mu$.
# The form is our choice (the paper cites data with a negative initial slope, Dijksman et al.
# 2011, Kuwano et al. 2013); tying $I_w$ to $\delta\mu$ keeps the family continuous at
# $\delta\mu = 0$.  The dynamics
# $t_0\dot g = A^2 d^2 g_{zz} + P_f(\mu, I_g)\,g\,(\mu - \mu_{\rm loc}(I_g))$ with
# $P_f = b(I_0 + I_g)/(\mu_2 - \mu)$: SymPy shows it is Eq. 7 term for term at $\alpha = 0$.

# %%
D = svw.derivation()
checks = svw.check_all()
for name, ok in checks.items():
    print(f"{name:24s} {ok}")
assert all(checks.values())
print("f2 = (1/2) d2/dg2 at g = 0:", sp.factor(D["f2"]))

# %% [markdown]
# ## 2-3. H_start and the normal form
#
# About rest the linearisation is $P_f(\mu,0)(\mu-\mu_s) = b I_{\rm loc}$, Jop's: $H_{\rm start}$
# is Eq. 11.  Projecting the steady equation on the critical mode $\phi$ gives
# $\dot\varepsilon = \kappa(\lambda_1'(H - H_{\rm start})\varepsilon + c_2\varepsilon^2)$ with
# $c_2 = \int f_2\phi^3/\int\phi^2$, $f_2 = K c_I h'(0)/s$, $h'(0) = \mu - \mu_2 + \alpha I_0/I_w$.
# Because the law dips only if $\alpha \ge b I_w$, $\alpha I_0/I_w \ge \Delta\mu > \mu_2 - \mu$: the
# onset is **subcritical at every angle for every $\delta\mu > 0$**, supercritical at $\delta\mu = 0$.
# The sign change therefore happens exactly at $\delta\mu = 0$, where the fold merges with
# $H_{\rm start}$ (the gap closes, section 4).

# %%
for dm in (0.0, 0.005, 0.02):
    r = VelocityWeakeningRheology(GLASS_BEADS, dm)
    for th in (22.0, 26.0):
        nf = hy.normal_form(r, th)
        print(f"delta_mu = {dm:5.3f}  theta = {th:4.1f}  H_start = {nf.hstart:.6f}  c2 = {nf.c2:+.5e} "
              f"(+-{nf.error_estimate:.1e})  closed-form sign {nf.c2_sign_closed_form:+.0f}  {nf.message}")
        assert np.sign(nf.c2) == nf.c2_sign_closed_form

# %% [markdown]
# ## 4. H_stop: the fold, solved for directly
#
# The fold is a regular point of $[F(u,H) = 0,\ J v = 0,\ \langle v,v\rangle = 1]$; Newton from the
# turning point of a pseudo-arclength trace.  An independent check: shoot from the surface with
# $g(0) = g_0$, $g'(0) = 0$ (scipy DOP853) to the first zero of $g$ and minimise that depth over $g_0$.

# %%
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.optimize import minimize_scalar  # noqa: E402

lt = RH.local_term(24.0)


def depth(g0: float) -> float:
    def hit(z: float, y: np.ndarray) -> float:
        return y[0]
    hit.terminal = True
    sol = solve_ivp(lambda z, y: [y[1], -float(lt.value(np.array(y[0]), np.array(math.sqrt(z + 0.5))))],
                    (0, 100), [g0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15, events=hit)
    return float(sol.t_events[0][0])


shoot = minimize_scalar(depth, bounds=(1e-3, 0.3), method="bounded", options={"xatol": 1e-9})
pt = hy.hstop_fold(RH, 24.0)
print(f"fold (extended system): H_stop = {pt.hstop_over_d:.12f} +- {pt.hstop_error:.1e} (N = {pt.N})")
print(f"shooting + Brent:       H_stop = {shoot.fun:.12f}   relative difference "
      f"{abs(pt.hstop_over_d - shoot.fun) / shoot.fun:.1e}")
assert abs(pt.hstop_over_d - shoot.fun) <= 1e-8 * shoot.fun
gaps = {dm: hy.hstart(RH, 24.0)[0] - hy.hstop_fold(VelocityWeakeningRheology(GLASS_BEADS, dm), 24.0).hstop_over_d
        for dm in (0.02, 0.01, 0.005, 0.0025)}
print("H_start - H_stop at 24 deg:", {k: round(v, 6) for k, v in gaps.items()})

# %% [markdown]
# ## 5. Thick layers
#
# Below $\theta_1 = \arctan\mu_s$ rest never starts.  A thick flowing layer needs its base front --
# $g'' + f(g) = 0$ at the (locally constant) base pressure, from the upper state to $g = 0$ -- to
# exist: $g'(H)^2/2 = \int_0^{g_u} f\,dg \ge 0$, i.e. $A(\mu) = \int_0^{I_u} I\,h(I)\,dI \ge 0$.
# Its root $\mu_M$ (a Maxwell condition) lies **above** $\mu_m = \mu_s - \delta\mu$: so
# $\theta_{\rm stop}(\infty) = \arctan\mu_M$, not $\arctan\mu_m$ as the issue anticipated.  With
# the damping $I'/s^2$ of the front (from $g = sI/c_I$), an energy balance gives
# $H_{\rm stop} \approx C/(\tan\theta - \mu_M)$, $C = \int I'^2 dz / (K A'(\mu_M))$.

# %%
tM, tM_err = hy.maxwell_angle(RH)
mu_M, C = hy.thick_layer_constant(RH)
print(f"theta_1 = {RH.theta_start_inf_deg:.4f} deg, theta_M = {tM:.6f} deg (+-{tM_err:.0e}), "
      f"arctan mu_m = {RH.theta_stop_inf_deg:.4f} deg;  C = {C:.6g}")
near = hy.hysteresis_curves(RH, [tM + d for d in (0.3, 0.1, 0.03)])  # the fold continued from angle to angle
for d, p in zip((0.3, 0.1, 0.03), near.points, strict=True):
    x = math.tan(math.radians(tM + d)) - mu_M
    print(f"theta_M + {d:5.3f}: H_stop = {p.hstop_over_d:9.4f} d, H_stop (mu - mu_M)/C = "
          f"{p.hstop_over_d * x / C:.4f}, H_start = {p.hstart_over_d}")
print("between arctan mu_m and theta_M:", hy.hstop_fold(RH, 0.5 * (tM + RH.theta_stop_inf_deg)).method)

# %% [markdown]
# ## 6. How far apart, for glass beads, and the literature
#
# (Jop et al. 2005 parameters, $A = 0.48$, $\phi = 0.6$ assumed, $z_{\rm top} = d/2$.)

# %%
print(" delta_mu  theta  H_start/d  H_stop/d  H_stop/H_start")
for dm in (0.01, 0.02):
    r = VelocityWeakeningRheology(GLASS_BEADS, dm)
    for p in hy.hysteresis_curves(r, [22.0, 24.0, 26.0, 28.0]).points:
        th = p.theta_deg
        print(f"  {dm:5.3f}  {th:5.1f}  {p.hstart_over_d:9.5f}  {p.hstop_over_d:8.5f}  "
              f"{p.hstop_over_d / p.hstart_over_d:8.4f}")
    print(f"  {dm:5.3f}  thick layers: theta_start(inf) - theta_stop(inf) = "
          f"{r.theta_start_inf_deg - hy.maxwell_angle(r)[0]:.3f} deg")
assert JopRheology(GLASS_BEADS).hstop(24.0) == hy.hstart(RH, 24.0)[0]
print(f"notebook ran in {time.perf_counter() - T0:.1f} s")

# %% [markdown]
# **Comparison.**  The model gives $H_{\rm stop} < H_{\rm start}$ at every angle, the gap growing
# towards low angles, and for thick layers a start angle $\arctan\mu_s$ above a stop angle
# $\theta_M$ -- the phenomenology of Pouliquen (1999) and Edwards et al. (2019, *J. Fluid Mech.*,
# "Frictional hysteresis and particle deposition in granular free-surface flows", whose
# introduction defines $h_{\rm stop}(\zeta)$, $\zeta_{\rm start}(h)$ and $h_{\rm start} > h_{\rm stop}$
# exactly in these terms).  A quantitative comparison needs measured $h_{\rm start}(\theta)$ for the
# same glass beads: we could not source those numbers here (nor $\delta\mu$ for glass beads, which
# sets the gap), so we do not quote any.  What can be said: with $\delta\mu = 0.02$ the thick-layer
# angles differ by 0.93° and $H_{\rm stop}/H_{\rm start}$ is 0.72-0.92 over 22-28°, and both
# scale with $\delta\mu$; fitting $\delta\mu$ (and `width`) to measured $h_{\rm start}$ is the natural
# next step with `ngf_spectral.analysis.calibrate`.
