"""The assembled wave operator against its SymPy derivation from the full equations.

Row sums over a field's block of a collocation row give that row's coefficient of the field
at the collocation point (resampling reproduces constants, differentiation annihilates
them), so every coefficient of :func:`ngf_spectral.solvers.surface_waves.assemble` is
compared with :func:`ngf_spectral.symbolic.surface_waves.first_order_system`, and the
boundary rows with :func:`~ngf_spectral.symbolic.surface_waves.surface_rows`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from ngf_spectral.analysis import surface_waves as aw
from ngf_spectral.model.rheology import GLASS_BEADS
from ngf_spectral.solvers import surface_waves as sw
from ngf_spectral.symbolic import surface_waves as ss

FIELD_SYMBOLS = {"u": ss.u1, "v": ss.v1, "T": ss.T1, "N": ss.N1, "g": ss.g1, "w": ss.w1}


def test_momentum_in_stress_form_is_the_full_linearised_momentum() -> None:
    assert ss.check_momentum() == {"x": 0, "z": 0}


@pytest.mark.parametrize(("k", "t0", "inertia"), [(0.3, 1.7, None), (1.1, 0.0, 0.2)])
def test_interior_rows_match_the_symbolic_system(k: float, t0: float, inertia: float | None) -> None:
    wb = aw.wave_base(GLASS_BEADS, 25.0, 8.0, z_top=0.5)
    grid = wb.grid
    A, B = sw.assemble(wb, grid, k, t0=t0, inertia=inertia)
    S, R = grid.S, grid.P.shape[0]
    system = ss.first_order_system()
    th = math.radians(25.0)
    phi = wb.phi
    for i in (0, R // 3, R - 1):
        z = float(grid.z_t[i])
        zy = float(grid.zy_t[i])
        G, Gz, Gzz = (float(a[0]) for a in wb.fluidity(np.array([z])))
        values = {ss.U0: float(wb.velocity(np.array([z]))[0]), ss.Uz: float(wb.shear(np.array([z]))[0]),
                  ss.G0: G, ss.Gz: Gz, ss.Gzz: Gzz, ss.P0: float(wb.pressure(np.array([z]))[0]),
                  ss.kk: wb.params["k"], ss.dk: wb.params["dk"], ss.Iloc: wb.params["I_loc"],
                  ss.dIloc: wb.params["dI_loc"], ss.k: k, ss.theta: th, ss.phi: phi,
                  ss.phi_i: phi if inertia is None else inertia, ss.A: wb.params["A"], ss.T0: t0}
        for r, name in enumerate(("v", "u", "T", "N", "g", "w")):
            expr = system[name]
            scale = wb.params["A"] ** 2 if name == "w" else 1.0  # row 5 is A^2 w_y = ...
            for j, f in enumerate(sw.FIELDS):
                num_A = -A[r * R + i, j * S:(j + 1) * S].sum() / zy / scale
                num_B = B[r * R + i, j * S:(j + 1) * S].sum() / zy / scale
                d = sp.diff(expr, FIELD_SYMBOLS[f])
                sym_A = complex(d.subs(ss.lam, 0).subs(values))
                sym_B = complex(sp.diff(d, ss.lam).subs(values))
                # the row's own field carries d/dy as well (its block sums to the coefficient too)
                tol = 1e-9 * max(1.0, abs(sym_A))
                assert abs(num_A - sym_A) <= tol, (name, f, i, num_A, sym_A)
                assert abs(num_B - sym_B) <= 1e-12 * max(1.0, abs(sym_B)), (name, f, i, num_B, sym_B)


def test_surface_rows_match_the_symbolic_conditions() -> None:
    wb = aw.wave_base(GLASS_BEADS, 25.0, 8.0, z_top=0.5, surface="robin:0.7")
    k = 0.4
    A, B = sw.assemble(wb, wb.grid, k)
    S = wb.grid.S
    rows = ss.surface_rows()
    th = math.radians(25.0)
    _, Gz0, Gzz0 = (float(a[0]) for a in wb.fluidity(np.array([0.0])))
    cg, cn = wb.surface.coefficients
    values = {ss.k: k, ss.theta: th, ss.phi: wb.phi, ss.P_top: wb.P_top, ss.U0: float(wb.velocity(np.array([0.0]))[0]),
              ss.Gz: Gz0, ss.Gzz: Gzz0, ss.c_g: cg, ss.c_n: cn}
    n = A.shape[0]
    # the last four rows: fluidity at the surface, the two tractions, the kinematic condition
    order = [("fluidity", n - 4), ("x", n - 3), ("z", n - 2), ("kinematic", n - 1)]
    cols = {ss.u1: 0, ss.v1: 1, ss.T1: 2, ss.N1: 3, ss.g1: 4, ss.w1: 5}
    for name, row in order:
        expr = rows[name]
        for sym, j in cols.items():
            assert complex(A[row, j * S]) == pytest.approx(complex(sp.diff(expr, sym).subs(values)), abs=1e-12)
        h_coef = sp.diff(expr, ss.h)
        assert complex(A[row, -1]) == pytest.approx(complex(h_coef.subs(ss.lam, 0).subs(values)), abs=1e-12)
        assert complex(-B[row, -1]) == pytest.approx(complex(sp.diff(h_coef, ss.lam).subs(values)), abs=1e-12)
