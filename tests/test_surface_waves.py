"""Tests of the inertial free-surface stability (solvers/surface_waves.py, analysis/surface_waves.py).

References: Benjamin--Yih (Re_c = (5/6) cot theta, long-wave speed 3 U_mean) for a
Newtonian film; an independent Orr--Sommerfeld solver written here (stream function,
square Chebyshev collocation with row replacement, upward coordinate); the kinematic
speed d(U_mean H)/dH of the steady branch (a fourth-order difference of the steady
solver's flux, or the Bagnold closed form 5/2 U_mean at z_top = 0); the fluidity-only
spectrum of solvers/eigen.py in the quasi-static limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from ngf_spectral.analysis import surface_waves as aw
from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.model.rheology import GLASS_BEADS, make_rheology
from ngf_spectral.solvers import surface_waves as sw
from ngf_spectral.solvers.eigen import spectrum


# -- an independent Orr--Sommerfeld solver --------------------------------------------------
def cheb(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Trefethen's Chebyshev differentiation matrix on [-1, 1] (points descending)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.hstack([2.0, np.ones(n - 1), 2.0]) * (-1.0) ** np.arange(n + 1)
    X = np.tile(x, (n + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1.0 / c) / (dX + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    return D, x


def orr_sommerfeld(theta_deg: float, nu: float, k: float, n: int = 20) -> np.ndarray:
    """Eigenvalues lambda of a film of depth 1 (density 1, gravity 1) in the stream function.

    ``y`` upward from the base (y = 0) to the surface (y = 1); u = psi', v = -i k psi;
    ``(lambda + i k U)(psi'' - k^2 psi) - i k U'' psi = nu (psi'''' - 2 k^2 psi'' + k^4 psi)``;
    at the base psi = psi' = 0; at the displaced surface (height h) the kinematic,
    tangential (psi'' + k^2 psi + U'' h = 0) and normal stress conditions.
    Square collocation of a fourth-order operator loses digits like n^8 eps: n = 20 resolves the
    film (U is a quadratic) and keeps the round-off near 1e-9.
    """
    s, c = math.sin(math.radians(theta_deg)), math.cos(math.radians(theta_deg))
    D, x = cheb(n)
    y = (x + 1.0) / 2.0
    D1 = 2.0 * D
    D2, D3, D4 = D1 @ D1, D1 @ D1 @ D1, D1 @ D1 @ D1 @ D1
    U = s / (2 * nu) * (2 * y - y * y)
    Uy = s / nu * (1 - y)
    Uyy = np.full_like(y, -s / nu)
    I = np.eye(n + 1)
    m = n + 2  # psi values and h
    A = np.zeros((m, m), dtype=complex)
    B = np.zeros((m, m), dtype=complex)
    ik = 1j * k
    L = D2 - k * k * I
    A[: n + 1, : n + 1] = nu * (D4 - 2 * k * k * D2 + k**4 * I) - ik * U[:, None] * L + ik * Uyy[:, None] * I
    B[: n + 1, : n + 1] = L
    top, bot = 0, n  # x = 1 is the surface (y = 1), x = -1 the base
    rows = {}
    # base: psi = 0, psi' = 0 (replace the last two rows)
    rows[bot] = (I[bot], 0.0, 0.0)
    rows[bot - 1] = (D1[bot], 0.0, 0.0)
    # surface tangential stress: psi'' + k^2 psi + U'' h = 0
    rows[top] = (D2[top] + k * k * I[top], Uyy[top], 0.0)
    # surface normal stress: nu (psi''' - 3 k^2 psi') - (lambda + i k U) psi' + i k U' psi - i k cos h = 0
    rows[top + 1] = (nu * (D3[top] - 3 * k * k * D1[top]) - ik * U[top] * D1[top] + ik * Uy[top] * I[top],
                     -ik * c, D1[top])
    for r, (a_row, a_h, b_row) in rows.items():
        A[r, : n + 1], A[r, n + 1] = a_row, a_h
        B[r, :] = 0.0
        B[r, : n + 1] = b_row
    # kinematic: lambda h + i k U(1) h = -i k psi(1)
    A[n + 1, : n + 1] = -ik * I[top]
    A[n + 1, n + 1] = -ik * U[top]
    B[n + 1, n + 1] = 1.0
    vals = sla.eig(A, B, right=False)
    return vals[np.isfinite(vals)]


def _film(theta: float, Re: float) -> tuple[sw.WaveBase, float]:
    eta = math.sqrt(math.sin(math.radians(theta)) / (3.0 * Re))
    return sw.newtonian_base(theta, 1.0, eta), eta


@pytest.mark.parametrize("theta", [2.0, 10.0, 45.0, 80.0])
def test_benjamin_yih_threshold_and_speed(theta: float) -> None:
    r = aw.newtonian_threshold(theta)
    assert r.Re_c[0] == pytest.approx(5.0 / 6.0 / math.tan(math.radians(theta)), rel=1e-10)
    assert r.Fr_c_cos[0] == pytest.approx(math.sqrt(5.0 / 18.0), rel=1e-10)
    assert r.c1_over_mean_velocity[0] == pytest.approx(3.0, rel=1e-10)
    assert r.error_estimate[0] < 1e-10


@pytest.mark.parametrize(("theta", "re_factor", "k"), [(10.0, 2.0, 0.3), (5.0, 0.5, 1.0), (30.0, 3.0, 2.0)])
def test_finite_k_against_orr_sommerfeld(theta: float, re_factor: float, k: float) -> None:
    Re = re_factor * 5.0 / 6.0 / math.tan(math.radians(theta))
    wb, eta = _film(theta, Re)
    d = aw.dispersion(None, theta, 1.0, [k], wave_base_state=wb)  # type: ignore[arg-type]
    lam = d.growth_rate[0] - 1j * k * d.phase_speed[0]
    os_vals = orr_sommerfeld(theta, eta, k)
    nearest = os_vals[np.argmin(np.abs(os_vals - lam))]
    assert abs(nearest - lam) <= 1e-8 * abs(lam)
    # and it is the leading (surface) mode of the independent solver too
    assert nearest.real == pytest.approx(np.max(os_vals.real), abs=1e-10)


@pytest.mark.parametrize("theta", [21.5, 25.0, 28.0])
@pytest.mark.parametrize("R", [1.5, 4.0])
def test_c1_is_the_kinematic_speed_ngf(theta: float, R: float) -> None:
    hs = float(make_rheology("jop", GLASS_BEADS).hstop(theta))
    lw = aw.long_wave(GLASS_BEADS, theta, R * hs)
    assert lw.kinematic_error < 1e-8
    assert lw.error_estimate < 1e-8


@pytest.mark.parametrize("theta", [21.0, 26.0, 31.0])
@pytest.mark.parametrize("H", [5.0, 60.0])
def test_local_law_long_wave_speed_is_five_halves_at_exact_surface(theta: float, H: float) -> None:
    lw = aw.long_wave(GLASS_BEADS, theta, H, local=True, z_top=0.0)
    assert lw.c1 / lw.mean_velocity == pytest.approx(2.5, rel=1e-10)
    assert lw.kinematic_error < 1e-10


def test_leading_eigenvalue_converges_spectrally() -> None:
    wb = aw.wave_base(GLASS_BEADS, 25.0, 20.0)
    k = 0.05
    d = aw.dispersion(GLASS_BEADS, 25.0, 20.0, [k])
    lam_ref = sw.Pencil(wb, wb.grid.refined(2.0)).refine_mode(k, d.growth_rate[0] - 1j * k * d.phase_speed[0])[0]
    errs = []
    for f in (0.3, 0.4, 0.5, 0.6, 0.8):
        p = sw.Pencil(wb, wb.grid.refined(f))
        errs.append(abs(p.refine_mode(k, lam_ref)[0] - lam_ref))
    # geometric decrease (measured 5e-7, 2e-8, 7e-10, 6e-11, 2e-13 at N = 17 ... 44)
    assert np.all(np.diff(np.log10(errs)) < -0.7)
    assert errs[-1] < 1e-11
    # the estimate the dispersion reports covers the true error
    assert abs(d.growth_rate[0] - 1j * k * d.phase_speed[0] - lam_ref) <= max(d.error_estimate[0], 1e-13) * abs(lam_ref) * 10


def test_surface_following_unknowns_give_the_eulerian_spectrum() -> None:
    """q~ = q - h dQ0/dz (the default at z_top = 0) is the same problem: at z_top = 0.5 the
    eigenvalue, the long-wave coefficients and the Eulerian eigenfunctions of both agree."""
    wb = aw.wave_base(GLASS_BEADS, 25.0, 20.0)
    euler, follow = sw.Pencil(wb, wb.grid), sw.Pencil(wb, wb.grid, surface_following=True)
    assert not euler.surface_following and follow.surface_following
    (a1, a2, _), (b1, b2, _) = sw.long_wave_pencil(euler), sw.long_wave_pencil(follow)
    assert abs(b1 - a1) <= 1e-10 * abs(a1) and abs(b2 - a2) <= 1e-9 * abs(a2)
    k = 0.1
    d = aw.dispersion(GLASS_BEADS, 25.0, 20.0, [k])  # the surface mode, continued from k -> 0
    guess = d.growth_rate[0] - 1j * k * d.phase_speed[0]
    la, qa = euler.refine_mode(k, guess)
    lb, qb = follow.refine_mode(k, guess)
    assert abs(lb - la) <= 1e-10 * abs(la)
    qa, qb = qa / qa[-1], follow.eulerian(qb / qb[-1])
    S = wb.grid.S
    for f in (0, 1, 2, 3, 4):  # u, v, T, N, g (the Eulerian w is not rebuilt: infinite at an exact surface)
        block = slice(f * S, (f + 1) * S)
        assert np.max(np.abs(qb[block] - qa[block])) <= 1e-7 * np.max(np.abs(qa[block])), sw.FIELDS[f]


@pytest.mark.parametrize(("theta", "R", "bcs"), [(21.5, 1.5, {}), (28.0, 4.0, {}), (25.0, 3.0, {"surface": "robin:1"}),
                                               (25.0, 3.0, {"base": "robin:1"})])
def test_c1_is_the_kinematic_speed_ngf_exact_surface(theta: float, R: float, bcs: dict) -> None:
    hs = float(make_rheology("jop", GLASS_BEADS).hstop(theta))
    lw = aw.long_wave(GLASS_BEADS, theta, R * hs, z_top=0.0, **bcs)
    assert lw.kinematic_error < 1e-9  # measured 1e-13 ... 1.5e-12
    assert lw.error_estimate < 1e-6


def test_ngf_at_the_exact_surface_converges() -> None:
    """z_top = 0: the surface-following problem on the steady solver's sqrt map. c1 is the kinematic
    speed d(U_mean H)/dH of the steady branch, and the surface mode converges geometrically."""
    lw = aw.long_wave(GLASS_BEADS, 25.0, 20.0, z_top=0.0)
    assert lw.kinematic_error < 1e-9  # measured 1.5e-13
    assert lw.error_estimate < 1e-6 and lw.unstable
    wb = aw.wave_base(GLASS_BEADS, 25.0, 20.0, z_top=0.0)
    k = 0.1
    d = aw.dispersion(GLASS_BEADS, 25.0, 20.0, [k], z_top=0.0)
    assert d.report().converged and all(np.all(np.isfinite(v)) for v in d.eigenfunctions.values())
    lam_ref = sw.Pencil(wb, wb.grid.refined(1.5)).refine_mode(k, d.growth_rate[0] - 1j * k * d.phase_speed[0])[0]
    errs = [abs(sw.Pencil(wb, wb.grid.refined(f)).refine_mode(k, lam_ref)[0] - lam_ref) / abs(lam_ref)
            for f in (0.5, 2 / 3, 1.0)]
    # measured 1.6e-8, 8e-11, 7e-13 at N = 28, 38, 55 (ref N = 83)
    assert np.all(np.diff(np.log10(errs)) < -1.5) and errs[-1] < 1e-11
    assert abs(d.growth_rate[0] - 1j * k * d.phase_speed[0] - lam_ref) <= max(d.error_estimate[0], 1e-12) * abs(lam_ref) * 10


def test_general_source_reproduces_the_k_law() -> None:
    """The general source g sigma(mu, I) read from Jop's quadratic local term gives the closed-form
    linearisation of k(mu) g (I_loc(mu) - I) (a second route: differences of local terms over angles)."""
    import dataclasses

    jop = make_rheology("jop", GLASS_BEADS)
    wb = aw.wave_base(jop, 25.0, 20.0)
    general = dataclasses.replace(wb, source=sw.SourceRate.of(jop, 25.0))
    z = np.asarray(wb.grid.z_t)
    G, P = wb.fluidity(z)[0], wb.pressure(z)
    closed, other = sw.fluidity_source_coefficients(wb, G, P), sw.fluidity_source_coefficients(general, G, P)
    for name in ("E", "g", "p"):  # measured 4e-12
        assert np.max(np.abs(other[name] - closed[name])) <= 1e-10 * np.max(np.abs(closed[name])), name
    c2 = sw.long_wave_pencil(sw.Pencil(wb, wb.grid))[1]
    assert abs(sw.long_wave_pencil(sw.Pencil(general, wb.grid))[1] - c2) <= 1e-10 * abs(c2)


def test_velocity_weakening_base_state() -> None:
    """The velocity-weakening law (its stable flowing branch) as a base state: its source
    sigma = b (I0 + I)(mu - mu_loc(I))/(mu2 - mu) and d sigma/d mu against the closed forms, the
    quasi-static k = 0 spectrum against the fluidity-only spectrum, c1 against d(U_mean H)/dH, and
    delta_mu -> 0 against Jop's law."""
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

    vw = VelocityWeakeningRheology(GLASS_BEADS, 0.05)
    theta, H, t0 = 25.0, 12.0, 2.0
    wb = aw.wave_base(vw, theta, H)
    assert wb.source is not None
    m, mu = GLASS_BEADS, wb.mu
    I = np.array([0.0, 1e-3, 0.05, 0.3, 1.0])
    mul = np.asarray(vw.mu_loc(I))
    sigma = m.b * (m.I0 + I) * (mu - mul) / (m.mu2 - mu)
    d_sigma = m.b * (m.I0 + I) / (m.mu2 - mu) * ((mu - mul) / (m.mu2 - mu) + 1.0)
    assert np.max(np.abs(wb.source.value(mu, I) - sigma)) <= 1e-13 * np.max(np.abs(sigma))
    assert np.max(np.abs(wb.source.d_mu(mu, I) - d_sigma)) <= 1e-9 * np.max(np.abs(d_sigma))  # measured 4e-12
    flow = solve_incline(vw, theta, H)
    ref = spectrum(flow, modes=3).growth_rates
    assert np.all(ref < 0)  # the stable branch
    modes = aw.wave_modes(wb, 0.0, t0=t0, inertia=0.0)
    sig = np.sort((modes.eigenvalues * t0).real)[::-1]
    sig = sig[np.abs(sig) > 1e-8]  # the neutral h-mode of k = 0
    assert np.allclose(sig[:3], ref, rtol=1e-8)
    lw = aw.long_wave(vw, theta, 20.0)
    assert lw.kinematic_error < 1e-9 and lw.error_estimate < 1e-8  # measured 6e-13, 2e-10
    jop = aw.long_wave(GLASS_BEADS, theta, 20.0)
    near = aw.long_wave(VelocityWeakeningRheology(GLASS_BEADS, 1e-6), theta, 20.0)
    assert near.c2 == pytest.approx(jop.c2, rel=1e-6) and near.c1 == pytest.approx(jop.c1, rel=1e-6)


def test_spurious_modes_are_filtered() -> None:
    wb = aw.wave_base(GLASS_BEADS, 25.0, 12.0)
    modes = aw.wave_modes(wb, 0.1)
    assert modes.dropped > 0
    # every reported eigenvalue is also an eigenvalue at a third, finer resolution
    third = sw.Pencil(wb, wb.grid.refined(2.0))
    for lam in modes.eigenvalues[:6]:
        assert abs(third.refine_mode(0.1, lam)[0] - lam) <= 1e-5 * max(abs(lam), 1e-3)
    # and the leading reported mode at small k is the surface mode of the long-wave expansion
    lw = aw.long_wave(GLASS_BEADS, 25.0, 12.0)
    k = 1e-5  # c3 k^3 ~ (c2^2/c1) k^3 must be far below c1 k: k << c1/c2
    small = aw.wave_modes(wb, k)
    lead = small.eigenvalues[np.argmax(small.eigenvalues.real)]
    assert lead.imag == pytest.approx(-lw.c1 * k, rel=1e-4)


def test_quasi_static_k0_recovers_fluidity_spectrum() -> None:
    theta, H, t0 = 25.0, 12.0, 2.0
    flow = solve_incline(GLASS_BEADS, theta, H)
    ref = spectrum(flow.state.problem, flow.state, modes=3).growth_rates  # type: ignore[arg-type,union-attr]
    wb = aw.wave_base(GLASS_BEADS, theta, H)
    modes = aw.wave_modes(wb, 0.0, t0=t0, inertia=0.0)
    sig = np.sort((modes.eigenvalues * t0).real)[::-1]
    sig = sig[np.abs(sig) > 1e-8]  # the neutral h-mode of k = 0
    assert np.allclose(sig[:3], ref, rtol=1e-8)


@pytest.mark.parametrize(("kwargs", "flag"), [
    ({"theta_deg": 15.0, "H_over_d": 20.0}, "theta_deg"),
    ({"theta_deg": 40.0, "H_over_d": 20.0}, "theta_deg"),
    ({"theta_deg": 25.0, "H_over_d": 2.0}, "H_over_d"),
    ({"theta_deg": 25.0, "H_over_d": 20.0, "t0": -1.0}, "t0"),
    ({"theta_deg": 25.0, "H_over_d": 20.0, "z_top": -0.1}, "z_top"),
])
def test_bad_input_is_one_line(kwargs: dict, flag: str) -> None:
    with pytest.raises(ValueError) as e:
        aw.long_wave(GLASS_BEADS, **kwargs)
    assert flag in str(e.value) and "\n" not in str(e.value)


def test_negative_k_is_refused() -> None:
    with pytest.raises(ValueError, match="k = -0.1 is outside"):
        aw.dispersion(GLASS_BEADS, 25.0, 20.0, [0.1, -0.1])


def test_threshold_tall_layers_agree_with_the_local_law() -> None:
    # NGF tends to the local law in tall layers (the nonlocal boundary layers shrink relative
    # to H), so the upper neutral thickness of NGF approaches the local law's H_c
    ngf = aw.wave_threshold(GLASS_BEADS, 22.0, H_max=100.0, scan_points=8)
    loc = aw.wave_threshold(GLASS_BEADS, 22.0, H_max=100.0, scan_points=8, local=True)
    assert ngf.H_c_over_d[0] == pytest.approx(loc.H_c_over_d[0], rel=0.02)
    assert ngf.error_estimate[0] < 1e-8
    # every reported neutral thickness is a root of c2 (checked on a third grid)
    for H in ngf.neutral_H_over_d[0]:
        lw_lo = aw.long_wave(GLASS_BEADS, 22.0, H * (1 - 1e-6))
        lw_hi = aw.long_wave(GLASS_BEADS, 22.0, H * (1 + 1e-6))
        assert lw_lo.unstable != lw_hi.unstable


# -- the CLI ---------------------------------------------------------------------------------
def _cli_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    """``waves --json``: one record, the table as columns under ``profiles`` (every tabular command's shape)."""
    import json

    from ngf_spectral.cli.main import main

    assert main(["waves", *argv, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert set(rec) >= {"kind", "N", "error_estimate", "report", "version", "parameters", "units", "profiles"}
    return rec


def test_cli_dispersion_long_wave_newtonian(capsys: pytest.CaptureFixture[str]) -> None:
    from ngf_spectral.io.export import record_rows

    rec = _cli_json(capsys, "--theta", "25", "--H", "20", "--k", "0.01", "0.1")
    cols = rec["profiles"]
    assert cols["k"] == [0.01, 0.1] and len(cols["growth_rate"]) == 2 and len(cols["phase_speed"]) == 2
    assert rec["error_estimate"] == max(cols["error_estimate"]) < 1e-8 and rec["N"] > 0
    rows = record_rows(rec)
    assert [r["k"] for r in rows] == [0.01, 0.1] and rows[0]["theta_deg"] == 25.0 and rows[0]["N"] == rec["N"]
    lw = record_rows(_cli_json(capsys, "--theta", "25", "--H", "20", "--long-wave"))
    assert len(lw) == 1
    lw0 = lw[0]
    assert lw0["c1_over_mean_velocity"] == pytest.approx(lw0["kinematic_speed_over_mean_velocity"], rel=1e-8)
    assert lw0["unstable"] is (lw0["c2"] > 0)
    # the phase speed tends to c1 as k -> 0: c(0.01) lies between c1 and c(0.1)
    c1 = lw0["c1_over_mean_velocity"] * lw0["mean_velocity"]
    assert cols["phase_speed"][1] < cols["phase_speed"][0] < c1
    nw = _cli_json(capsys, "--newtonian", "--theta", "10", "30")["profiles"]
    assert nw["Re_c"] == pytest.approx([5 / 6 / math.tan(math.radians(t)) for t in (10, 30)], rel=1e-10)
    assert nw["c1_over_mean_velocity"] == pytest.approx([3.0, 3.0], rel=1e-10)


def test_cli_threshold_local(capsys: pytest.CaptureFixture[str], tmp_path: object) -> None:
    from pathlib import Path

    from ngf_spectral.cli.main import main

    rec = _cli_json(capsys, "--theta", "25", "--threshold", "--local", "--H-max", "60")
    cols = rec["profiles"]
    assert set(cols) >= {"theta_deg", "Fr_c", "Fr_c_cos", "H_c_over_d", "neutral_H_over_d", "error_estimate"}
    H_c = cols["H_c_over_d"][0]
    assert cols["neutral_H_over_d"][0][-1] == pytest.approx(H_c)  # a list per angle (a list-valued column)
    assert not aw.long_wave(GLASS_BEADS, 25.0, 0.99 * H_c, local=True).unstable
    assert aw.long_wave(GLASS_BEADS, 25.0, 1.01 * H_c, local=True).unstable
    # the CSV: the columns, with the inputs and the columns' units as # lines; the list as a JSON cell
    path = Path(str(tmp_path)) / "th.csv"
    assert main(["waves", "--theta", "25", "--threshold", "--local", "--H-max", "60", "--csv", str(path)]) == 0
    capsys.readouterr()
    lines = path.read_text().splitlines()
    assert lines[0] == "theta_deg,hstop_over_d,H_c_over_d,Fr_c,Fr_c_cos,neutral_H_over_d,error_estimate"
    assert "# unit.H_c_over_d: d" in lines and "# local: True" in lines
    import csv
    import json

    row = next(csv.DictReader(line for line in lines if not line.startswith("#")))
    assert json.loads(row["neutral_H_over_d"]) == cols["neutral_H_over_d"][0]
    assert float(row["H_c_over_d"]) == H_c


@pytest.mark.parametrize(("argv", "flag"), [
    (["--theta", "25", "--H", "20", "--k", "-1"], "--k"),
    (["--theta", "25", "--H", "20", "--k", "1", "--t0", "-1"], "--t0"),
    (["--theta", "15", "--H", "20", "--long-wave"], "--theta"),
    (["--theta", "25", "--H", "2", "--long-wave"], "--H"),
])
def test_cli_bad_input_exits_2(capsys: pytest.CaptureFixture[str], argv: list[str], flag: str) -> None:
    from ngf_spectral.cli.main import main

    assert main(["waves", *argv]) == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err and err.count("\n") == 1


def test_wave_figures_draw(tmp_path: object) -> None:
    from pathlib import Path

    from ngf_spectral.plotting.wave_figures import plot_wave_diagram, plot_wave_dispersion

    out = Path(str(tmp_path))
    dg = aw.wave_diagram(theta_deg=[26.0, 28.0], t0_values=(1.0,), H_max=40.0, scan_points=6)
    # the diagram's thresholds are the threshold function's, angle by angle
    assert dg.thresholds[0].H_c_over_d[0] == pytest.approx(
        aw.wave_threshold(GLASS_BEADS, 26.0, H_max=40.0, scan_points=6).H_c_over_d[0], rel=1e-12)
    plot_wave_diagram(dg).savefig(out / "d.png")
    ds = aw.wave_dispersion_set(R=(4.0, 12.0), points=6)
    assert ds.error_estimate < 1e-6
    plot_wave_dispersion(ds).savefig(out / "k.png")
    assert (out / "d.png").stat().st_size > 0 and (out / "k.png").stat().st_size > 0


def test_unstable_band_cutoff_and_fastest_wave() -> None:
    band = aw.unstable_band(GLASS_BEADS, 25.0, 20.0, points=24)
    assert band.unstable and 0 < band.most_unstable_k < band.cutoff_k
    d = aw.dispersion(GLASS_BEADS, 25.0, 20.0, [band.cutoff_k * 0.99, band.cutoff_k * 1.01,
                                                 band.most_unstable_k * 0.9, band.most_unstable_k * 1.1])
    assert d.growth_rate[0] > 0 > d.growth_rate[1]
    assert band.max_growth_rate > max(d.growth_rate[2], d.growth_rate[3])
    # f = k c / 2 pi in Hz for 0.5 mm beads
    assert band.frequency(5e-4, 9.81) == pytest.approx(
        band.most_unstable_k * band.phase_speed / (2 * math.pi) * math.sqrt(9.81 / 5e-4))
    stable = aw.unstable_band(GLASS_BEADS, 25.0, 10.0, points=16)
    assert not stable.unstable


@settings(max_examples=6, deadline=None)
@given(theta=st.floats(21.5, 31.0), R=st.floats(1.2, 12.0), name=st.sampled_from(["jop", "linear", "consistent"]))
def test_property_c1_is_the_kinematic_speed(theta: float, R: float, name: str) -> None:
    rh = make_rheology(name, GLASS_BEADS)
    lo, hi = rh.theta_range_deg
    theta = min(max(theta, lo + 0.5), hi - 0.5)
    lw = aw.long_wave(rh, theta, R * float(rh.hstop(theta)))
    assert lw.kinematic_error < 1e-8


@settings(max_examples=6, deadline=None)
@given(theta=st.floats(21.5, 31.0), H=st.floats(1.0, 200.0))
def test_property_local_five_halves(theta: float, H: float) -> None:
    lw = aw.long_wave(GLASS_BEADS, theta, H, local=True, z_top=0.0)
    assert abs(lw.c1 / lw.mean_velocity - 2.5) < 1e-10


def test_long_wave_is_converged_only_when_its_two_grids_agree_to_the_tolerance() -> None:
    import dataclasses

    from ngf_spectral.analysis import surface_waves as aw
    from ngf_spectral.model.rheology import GLASS_BEADS

    lw = aw.long_wave(GLASS_BEADS, 25.0, 20.0)
    assert lw.converged and lw.error_estimate <= aw.WAVE_TOL
    worse = dataclasses.replace(lw, error_estimate=2 * aw.WAVE_TOL)  # the report is derived again
    assert not worse.converged and "not converged" in worse.message


def test_threshold_evaluates_each_thickness_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """wave_threshold's c2(H) -- a steady solve and three pencil assemblies each -- is evaluated once
    per thickness and grid (issue 23: brentq re-evaluated its bracket's ends, and H_c's base state was
    solved again), and the threshold is that of the evaluations themselves (scan, then roots)."""
    calls: list[tuple[float, bool]] = []
    c2_at = aw._c2_at

    def counted(incline, theta, H, local, t0, fine):  # type: ignore[no-untyped-def]
        calls.append((H, fine))
        return c2_at(incline, theta, H, local, t0, fine)

    monkeypatch.setattr(aw, "_c2_at", counted)
    thr = aw.wave_threshold(GLASS_BEADS, 26.0, H_max=40.0, scan_points=6)
    assert len(calls) == len(set(calls)) and len(calls) > 6
    assert math.isfinite(thr.H_c_over_d[0])
    # the neutral thickness is a root of the fine grid's c2, evaluated there
    assert (float(thr.H_c_over_d[0]), True) in calls
