# %% [markdown]
# # 07 — Long surface waves: the inertial, free-surface stability of steady NGF flows
#
# Issue 22.  Every growth rate elsewhere in the toolkit is the fluidity field's alone (stress frozen
# at mu = tan theta, pressure hydrostatic).  Roll waves come from inertia coupling velocity, pressure,
# the free surface and the rheology.  Here:
#
# 1. the linearised 2D problem, derived in SymPy from the full equations
#    (`ngf_spectral.symbolic.surface_waves`), and the first-order system the solver collocates;
# 2. the Newtonian film through the same eigen-solver: Benjamin--Yih;
# 3. the long-wave expansion lambda = -i c1 k + c2 k^2 by regular perturbation of the eigenproblem,
#    c1 = d(U_mean H)/dH, and 5/2 U_mean for the local law at the exact surface;
# 4. the threshold: every neutral thickness between H_stop and H_max, H_c(theta), Fr_c, and how t0
#    moves it; the local mu(I) law beside;
# 5. the unstable band just above H_stop: it survives without inertia.
#
# Units: lengths in d, velocities in sqrt(G d), time in sqrt(d/G); waves ~ exp(i k x + lambda t),
# phase speed c = -Im(lambda)/k (> 0 downslope).

# %%
import math
import time

import numpy as np
import sympy as sp

from ngf_spectral.analysis import surface_waves as aw
from ngf_spectral.model.rheology import GLASS_BEADS, make_rheology
from ngf_spectral.solvers import surface_waves as sw
from ngf_spectral.symbolic import surface_waves as ss

T_START = time.perf_counter()
RH = make_rheology("jop", GLASS_BEADS)

# %% [markdown]
# ## 1. The linearised problem
#
# Perturbations of u, v (along +z, into the layer), p, g and the surface height h (surface at z = -h).
# T and N are the perturbations of sigma'_xz and of -p + sigma'_zz.  The constitutive law
# sigma' = 2 (p/g) D, gammadot = sqrt(2 D:D), mu = gammadot/g, I = gammadot/sqrt(p) and the unified
# fluidity equation are differentiated in the amplitude; the result, solved for the z-derivatives:

# %%
system = ss.first_order_system()
for name in ("v", "u", "T", "N"):
    print(f"d{name}/dz =", sp.simplify(system[name]))
print("momentum in stress form minus the full linearised momentum:", ss.check_momentum())
rows = ss.surface_rows()
for name, ex in rows.items():
    print(f"surface {name}: {ex} = 0")

# %% [markdown]
# The fluidity row (long) is checked coefficient by coefficient against the assembled matrices in
# `tests/test_surface_waves_symbolic.py`.  Note the surface rows: the ambient traction of the z_top
# overburden is a fixed vector (its weight), so the tilt of the surface adds i k P_top terms.

# %% [markdown]
# ## 2. Benjamin--Yih through the same solver
#
# A Newtonian film (constant viscosity): c2(Re) = 0 is solved by Brent's method with no closed form
# assumed; the answer must be Re_c = (5/6) cot theta, i.e. Fr_c = sqrt(5/18) with
# Fr = U_mean/sqrt(G h cos theta), and the long-wave speed 3 U_mean.

# %%
by = aw.newtonian_threshold([2.0, 10.0, 30.0, 60.0])
for th, re, fr, c1 in zip(by.theta_deg, by.Re_c, by.Fr_c_cos, by.c1_over_mean_velocity, strict=True):
    exact = 5.0 / 6.0 / math.tan(math.radians(th))
    print(f"theta = {th:4g}: Re_c = {re:.12g} (5/6 cot = {exact:.12g}, rel. diff {abs(re / exact - 1):.1e}), "
          f"Fr_c = {fr:.12g} (sqrt(5/18) = {math.sqrt(5 / 18):.12g}), c1/U = {c1:.12g}")
assert np.allclose(by.Re_c, 5 / 6 / np.tan(np.radians(by.theta_deg)), rtol=1e-10)

# %% [markdown]
# ## 3. The long-wave expansion
#
# A(k) = A0 + k A1 + k^2 A2 exactly (the rows are quadratic in k).  At k = 0 the velocity normal to
# the bed vanishes and the kinematic row is void: A0 has one null vector q0 with h = 1 -- the change
# of the base state with H.  Order 1 gives lambda_1 = psi^H A1 q0 / psi^H B q0 (psi the left null
# vector), order 2 gives lambda_2 = c2 by the solvability condition.  c1 = i lambda_1 must be the
# kinematic speed d(U_mean H)/dH of the toolkit's own steady branch, computed here independently by a
# fourth-order difference of the steady solver's flux.

# %%
for th, H in ((22.0, 8.0), (25.0, 20.0), (28.0, 5.0)):
    lw = aw.long_wave(GLASS_BEADS, th, H)
    print(f"theta = {th:g}, H = {H:g} d: c1/U = {lw.c1 / lw.mean_velocity:.12f}, "
          f"d(UH)/dH / U = {lw.kinematic_speed / lw.mean_velocity:.12f} (rel. diff {lw.kinematic_error:.1e}), "
          f"c2 = {lw.c2:.6g} -> {'unstable' if lw.unstable else 'stable'}")
    assert lw.kinematic_error < 1e-8
for th in (22.0, 28.0):
    lw = aw.long_wave(GLASS_BEADS, th, 30.0, local=True, z_top=0.0)
    print(f"local mu(I), z_top = 0, theta = {th:g}: c1/U = {lw.c1 / lw.mean_velocity:.14f} (exactly 5/2: U ~ H^(3/2))")
    assert abs(lw.c1 / lw.mean_velocity - 2.5) < 1e-10
# NGF at the exact surface (z_top = 0): the perturbation is measured from the displaced surface,
# q - h dQ0/dz (docs/design.md, section 7), and the identity holds there too
lw = aw.long_wave(GLASS_BEADS, 25.0, 20.0, z_top=0.0)
print(f"NGF, z_top = 0, theta = 25, H = 20 d: c1/U = {lw.c1 / lw.mean_velocity:.12f}, "
      f"d(UH)/dH / U = {lw.kinematic_speed / lw.mean_velocity:.12f} (rel. diff {lw.kinematic_error:.1e})")
assert lw.kinematic_error < 1e-8

# %% [markdown]
# ## 4. The threshold
#
# At each angle c2(H) is scanned from H_stop to H_max = 100 d and every sign change is refined.  Two
# neutral thicknesses appear for NGF: a narrow unstable band just above H_stop, then stable layers,
# then instability above H_c.  The local law has only H_c, and its H_c is close to NGF's (the nonlocal
# layers are thin compared with tall layers).  The default t0 = 1 sqrt(d/G) (the time a grain takes to
# fall its own size; see docs/design.md, section 7); the slaved limit t0 = 0 and a slow fluidity
# (t0 = 5) bracket it: a slower fluidity lowers H_c.

# %%
thetas = [23.0, 25.0, 28.0]
table = {}
for label, kw in (("NGF t0=1", {}), ("NGF t0=0", {"t0": 0.0}), ("NGF t0=5", {"t0": 5.0}),
                  ("local mu(I)", {"local": True})):
    thr = aw.wave_threshold(GLASS_BEADS, thetas, H_max=100.0, scan_points=8, **kw)
    table[label] = thr
    for th, hs, Hc, Fr, Frc, nb in zip(thr.theta_deg, thr.hstop_over_d, thr.H_c_over_d, thr.Fr_c, thr.Fr_c_cos,
                                      thr.neutral_H_over_d, strict=True):
        print(f"{label:12s} theta = {th:g}: H_stop = {hs:.4g} d, neutral H = {np.round(nb, 4).tolist()}, "
              f"H_c = {Hc:.5g} d, Fr_c = {Fr:.4f}, Fr_c (cos) = {Frc:.4f}")

# %% [markdown]
# **Comparison with the literature.** The depth-averaged (Saint-Venant) analysis of Forterre &
# Pouliquen (2003, JFM 486) with Pouliquen's flow rule predicts Fr_c = 2/3 (Fr = U/sqrt(g h cos theta))
# and, per their abstract, predicts the measured threshold quantitatively.  The full 2D local mu(I)
# computation here gives Fr_c (cos) between about 0.70 and 0.73 for glass beads over 23-28 deg, i.e.
# within ~10 % of 2/3, and NGF gives 0.52-0.60 at t0 = 1 (0.55-0.64 slaved; it falls with theta: the
# nonlocal flow rule is not Pouliquen's).  We did not have Forterre (2006)'s published local mu(I) numbers at hand to compare
# digit by digit; that comparison is open.

# %% [markdown]
# ## 5. The band just above H_stop is not inertial
#
# Setting the inertia to zero (phi_i = 0 in the acceleration terms, gravity kept) leaves c2 > 0 there:
# the band comes from the pressure perturbation of the longitudinal normal stresses 2 (p/g) D_xx, large
# where g is small (slow flow near onset), acting on the pressure-dependent fluidity source -- not from
# the kinematic/dynamic wave balance of roll waves.

# %%
th = 25.0
hs = float(RH.hstop(th))
for R in (1.05, 1.15, 3.0):
    wb = aw.wave_base(GLASS_BEADS, th, R * hs)
    full = sw.long_wave_pencil(sw.Pencil(wb, wb.grid))[1].real
    static = sw.long_wave_pencil(sw.Pencil(wb, wb.grid, inertia=0.0))[1].real
    print(f"H/H_stop = {R:g}: c2 = {full:.5g} with inertia, {static:.5g} without")

# %%
print(f"notebook ran in {time.perf_counter() - T_START:.1f} s")
