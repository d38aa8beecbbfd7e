"""Well-posedness of local mu(I), regularised mu(I) and NGF in simple shear (issue 21).

References: an mpmath root of Barker & Gray's C (written here from Jop's law, 30 digits); scipy's
dense generalised eigen-solve of the 4 x 4 primitive pencil (u, v, P, G); the analytic short-wave
asymptote and the leading-order nonlocal bound (derived in derivations/06_wellposedness.py).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sl

from ngf_spectral.analysis.wellposedness import (
    dispersion_map,
    growth_rates,
    leading_growth_rate,
    nonlocal_bound,
    primitive_symbol,
    shear_state,
    short_wave_asymptote,
    well_posedness,
)
from ngf_spectral.io.export import record_rows
from ngf_spectral.model.barker_gray import RegularisedRheology
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology, Material
from ngf_spectral.model.wellposedness import local_criterion, well_posed_window

JOP = JopRheology(GLASS_BEADS)
MATERIALS = [GLASS_BEADS, Material.from_I0(0.2, 0.5, 0.1, 0.5), Material.from_I0(0.5, 0.9, 0.4, 1.0)]


def _mp_window(m: Material) -> tuple[mp.mpf, mp.mpf]:
    """The roots of C(I) for Jop's law, from scratch at 30 digits (brackets below/above I0)."""
    with mp.workdps(30):
        mu_s, mu2, I0 = mp.mpf(m.mu_s), mp.mpf(m.mu2), mp.mpf(m.mu2 - m.mu_s) / mp.mpf(m.b)

        def C(I: mp.mpf) -> mp.mpf:
            mu = mu_s + (mu2 - mu_s) * I / (I0 + I)
            nu = I * (mu2 - mu_s) * I0 / (I0 + I) ** 2 / mu
            return 4 * nu**2 - 4 * nu + mu**2 * (1 - nu / 2) ** 2

        lo = mp.findroot(C, (I0 * mp.mpf("1e-6"), I0), solver="anderson")
        hi = mp.findroot(C, (I0, I0 * mp.mpf("1e6")), solver="anderson")
        return lo, hi


@pytest.mark.parametrize("material", MATERIALS, ids=["glass_beads", "low_friction", "high_friction"])
def test_window_against_mpmath_root(material: Material) -> None:
    w = well_posed_window(JopRheology(material))
    lo, hi = _mp_window(material)
    assert w.converged and len(w.intervals) == 1
    assert abs(w.I_min - float(lo)) <= 1e-12 * float(lo)
    assert abs(w.I_max - float(hi)) <= 1e-12 * float(hi)
    assert w.error_estimate < 1e-12


def test_glass_bead_window_and_speed() -> None:
    well_posed_window(JOP)  # imports
    t = time.process_time()  # CPU, not wall: a guard against a slow path, not a benchmark
    w = well_posed_window(JOP)
    elapsed = time.process_time() - t
    assert 0.0193 < w.I_min < 0.0194 and 0.849 < w.I_max < 0.850  # the "roughly 0.019 < I < 0.85"
    assert elapsed < 0.05  # milliseconds (generous for a loaded machine)


def _hadamard(rheology: JopRheology, I: float, k: float) -> float:
    """max_phi Re lambda/k^2 of the local law at one k, on a fine phi grid."""
    st = shear_state(rheology, I, A=0.0)
    phi = np.linspace(0.0, math.pi, 20001)
    return float(np.max(leading_growth_rate(st, k, phi))) / k**2


@pytest.mark.parametrize("material", MATERIALS, ids=["glass_beads", "low_friction", "high_friction"])
def test_eigenvalue_sign_changes_at_the_roots(material: Material) -> None:
    rheology = JopRheology(material)
    w = well_posed_window(rheology)
    for root, inside in ((w.I_min, 1.0 + 1e-2), (w.I_max, 1.0 - 1e-2)):
        for factor, positive in ((inside, False), (1.0 / inside, True)):
            h3, h4 = (_hadamard(rheology, root * factor, k) for k in (1e3, 1e4))
            assert (h3 > 0) == positive and (h4 > 0) == positive
            # Hadamard: Re lambda = h k^2 + O(1), so Re lambda/k^2 agrees to O(1)/(1e3)^2
            assert abs(h3 - h4) <= 1e-6 and abs(h3 - h4) <= 0.2 * abs(h4)
            assert (local_criterion(rheology, root * factor).C[0] > 0) == positive


def test_eigenvalues_match_the_primitive_pencil() -> None:
    """Closed-form eigenvalues of the reduced symbol against scipy.linalg.eig of the 4 x 4 pencil."""
    cases = [(JOP, 0.005, 0.0, 0.0), (JOP, 0.1, 0.48, 0.0), (JOP, 2.0, 0.48, 0.7), (JOP, 0.05, 0.0, 1.3),
             (RegularisedRheology(GLASS_BEADS), 0.002, 0.3, 0.2),
             (JopRheology(MATERIALS[2]), 0.3, 1.0, 0.0)]
    rng = np.random.default_rng(21)
    for rheology, I, A, t0 in cases:
        st = shear_state(rheology, I, A=A, t0=t0)
        for _ in range(8):
            k, phi = 10.0 ** rng.uniform(-2, 2), rng.uniform(0, math.pi)
            ours = growth_rates(st, k, phi)
            L, B = primitive_symbol(st, k, phi)
            ref = sl.eig(L, B, right=False)
            # the singular B gives infinite eigenvalues, which round-off may leave finite but huge
            ref = ref[np.isfinite(ref) & (np.abs(ref) < 1e4 * np.abs(L).max() / min(st.epsilon, st.T or 1.0))]
            ref = ref[np.argsort(-ref.real)]
            assert ref.size == ours.size == (1 if t0 == 0 else 2)
            scale = st.mu * k * k / st.epsilon + st.A**2 * k * k / max(st.T, 1e-300) * (st.T > 0) + 1.0
            assert np.allclose(ours, ref, rtol=1e-9, atol=1e-11 * scale)


def test_local_law_is_exactly_quadratic_in_k() -> None:
    st = shear_state(JOP, 0.005, A=0.0)
    phi = np.linspace(0.0, math.pi, 37)
    a2, a0 = short_wave_asymptote(st, phi)
    for k in (0.01, 1.0, 100.0):
        rate = leading_growth_rate(st, k, phi)
        assert np.allclose(rate, a2 * k * k + a0, rtol=1e-10, atol=1e-10 * (1 + np.abs(a2).max() * k * k))


@pytest.mark.parametrize("I, A, t0", [(0.005, 0.48, 0.0), (0.005, 0.48, 1.0), (2.0, 0.2, 0.5), (0.1, 0.0, 1.0)])
def test_short_wave_asymptote_against_the_branch(I: float, A: float, t0: float) -> None:
    """Re lambda - (a2 k^2 + a0) = O(k^-2): the remainder falls 100x per decade of k."""
    st = shear_state(JOP, I, A=A, t0=t0)
    phi = np.linspace(0.05, math.pi - 0.05, 23)
    a2, a0 = short_wave_asymptote(st, phi)
    remainders = [np.max(np.abs(leading_growth_rate(st, k, phi) - (a2 * k * k + a0))) for k in (1e2, 1e3)]
    assert remainders[1] <= 0.02 * remainders[0] + 1e-9 * np.max(np.abs(a2)) * 1e6
    assert np.all(a2 <= 0)  # NGF, or a relaxing fluidity: short waves do not grow like k^2


def test_ngf_bound_scales_as_A_to_the_minus_two() -> None:
    sups, bounds = [], []
    for A in (0.1, 0.05, 0.025):
        w = well_posedness(JOP, 0.005, A=A)
        assert w.bounded and w.converged and not w.well_posed_local
        assert 0.0 < w.k_at_sup < math.inf and w.k_at_sup == w.k_at_peak
        sups.append(w.sup_growth_rate)
        bounds.append(w.nonlocal_bound)
    for s, b in zip(sups, bounds, strict=True):  # the leading-order bound, off by O(1) only
        assert abs(s - b) < 1.0
    assert sups[1] / sups[0] == pytest.approx(4.0, rel=1e-2) and sups[2] / sups[1] == pytest.approx(4.0, rel=3e-3)


def test_nonlocal_bound_k_star() -> None:
    st = shear_state(JOP, 0.005, A=0.05)
    sup, k_star, phi_star = nonlocal_bound(st)
    w = well_posedness(JOP, 0.005, A=0.05)
    assert w.k_at_sup == pytest.approx(k_star, rel=2e-2)
    assert math.radians(w.phi_at_sup_deg) == pytest.approx(phi_star, abs=1e-2)


def test_well_posed_and_unbounded_flags() -> None:
    ill = well_posedness(JOP, 0.005, A=0.0)
    assert not ill.bounded and ill.sup_growth_rate == math.inf and ill.hadamard_rate > 0
    good = well_posedness(JOP, 0.1, A=0.0)
    assert good.bounded and good.well_posed_local and good.k_at_sup == 0.0
    assert good.sup_growth_rate == pytest.approx(good.long_wave_rate, rel=1e-12) and good.sup_growth_rate >= 0.5
    relax = well_posedness(JOP, 2.0, A=0.0, t0=1.0)  # bounded, no short-wave cut-off
    assert relax.bounded and relax.k_at_sup == math.inf and math.isfinite(relax.short_wave_limit)
    assert relax.sup_growth_rate == pytest.approx(relax.short_wave_limit, rel=1e-12)


def test_regularised_law() -> None:
    reg = RegularisedRheology(GLASS_BEADS)
    w = well_posed_window(JOP)
    assert reg.I1 == w.I_min and reg.A_r == pytest.approx(w.I_min * math.exp(1.9 / reg.mu1**2), rel=1e-14)
    assert float(reg.mu_loc(reg.I1 * (1 - 1e-12))) == pytest.approx(reg.mu1, rel=1e-10)  # continuous
    I = np.geomspace(1e-12, reg.I1 * 0.999, 50)
    mu = np.asarray(reg.mu_loc(I))
    assert np.allclose(mu, np.sqrt(1.9 / np.log(reg.A_r / I)), rtol=1e-13)  # Eq. 6.3
    assert np.allclose(local_criterion(reg, I).nu, mu**2 / (2 * 1.9), rtol=1e-12)  # nu = mu^2/(2 alpha)
    assert np.all(local_criterion(reg, I).C < 0)
    rw = well_posed_window(reg)
    assert rw.I_min == 0.0 and rw.I_max == pytest.approx(w.I_max, rel=1e-13)
    assert reg.mu_min == 0.0 and math.isfinite(float(reg.hstop(20.0)))  # no yield stress: creeps below theta_1
    assert float(reg.hstop(24.0)) == pytest.approx(float(JOP.hstop(24.0)), rel=1e-12)  # Jop above mu_1
    assert np.allclose(reg.I_loc(mu), I, rtol=1e-12)
    with pytest.raises(ValueError, match="alpha = 2.0 is outside"):
        RegularisedRheology(GLASS_BEADS, alpha=2.0)


def test_dispersion_map_speed_and_shape() -> None:
    k, phi = np.geomspace(1e-3, 1e3, 200), np.linspace(0, math.pi, 90, endpoint=False)
    dispersion_map(JOP, 0.005, k, phi)
    t = time.process_time()
    m = dispersion_map(JOP, 0.005, k, phi, t0=1.0)
    assert time.process_time() - t < 1.0
    assert m.growth_rate.shape == (200, 90) and np.all(np.isfinite(m.growth_rate))


def test_bad_input() -> None:
    with pytest.raises(ValueError, match=r"^I = 0.0 is outside the valid range \(0, inf\)"):
        well_posedness(JOP, 0.0)
    with pytest.raises(ValueError, match=r"^I = -1.0 is outside"):
        local_criterion(JOP, [0.1, -1.0])
    sys.path.insert(0, "tests")
    from user_rheology import PowerLawRheology

    with pytest.raises(ValueError, match="defines no derivative I_loc_derivative"):
        well_posed_window(PowerLawRheology(GLASS_BEADS))
    with pytest.raises(ValueError, match="mu2 = 0.3 must exceed mu_s = 0.382"):
        Material.from_I0(0.382, 0.3, 0.3, 0.48)
    with pytest.raises(ValueError, match="I0 = -1.0"):
        Material.from_I0(0.382, 0.643, -1.0, 0.48)
    assert Material.from_I0(0.382, 0.643, 0.3, 0.48).b == pytest.approx((0.643 - 0.382) / 0.3, rel=1e-15)
    with pytest.raises(ValueError, match="t0 = -1.0 is outside"):
        well_posedness(JOP, 0.1, t0=-1.0)


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    from ngf_spectral.cli.main import main

    rc = main(["wellposed", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_cli_keys_and_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, out, err = _cli(capsys, "--I", "0.005", "0.1", "--A", "0", "--json", "--csv", str(tmp_path / "w.csv"))
    assert rc == 0, err
    rec = json.loads(out)  # one record, the tabular commands' shape: one row per I under profiles
    assert rec["kind"] == "WellPosedness" and rec["profiles"]["I"] == [0.005, 0.1]
    for key in ("I", "C", "well_posed_local", "sup_growth_rate", "k_at_sup", "bounded"):
        assert key in rec["profiles"]
    rows = record_rows(rec)
    assert rows[0]["sup_growth_rate"] == "inf" and rows[0]["bounded"] is False and rows[1]["bounded"] is True
    assert rec["I_min"] == pytest.approx(well_posed_window(JOP).I_min, rel=1e-15)
    assert rec["I_max"] == pytest.approx(well_posed_window(JOP).I_max, rel=1e-15)
    # each row is the Python result at that I; the record's report is the worst of the rows'
    direct = well_posedness(JOP, 0.1, A=0.0)
    assert rows[1]["sup_growth_rate"] == direct.sup_growth_rate and rows[1]["C"] == direct.C
    assert rec["report"]["error_estimate"] == max(rec["profiles"]["error_estimate"])
    assert rec["report"]["N"] == max(rec["profiles"]["N"]) and rec["report"]["converged"] is True
    assert rec["units"]["sup_growth_rate"] == "gamma0" and rec["parameters"]["A"] == 0.0
    # the CSV: the same columns, the scalars and the columns' units as # lines
    lines = (tmp_path / "w.csv").read_text().splitlines()
    assert lines[0].split(",") == list(rec["profiles"])
    assert "# unit.sup_growth_rate: gamma0" in lines and f"# I_min: {rec['I_min']!r}" in lines
    data = [ln for ln in lines[1:] if not ln.startswith("#")]
    assert len(data) == 2 and data[0].startswith("0.005,") and ",inf," in data[0]
    sys.path.insert(0, "tests")
    for bad, flag in ((["--I", "0"], "--I 0.0"), (["--I", "0.1", "--b", "1", "--I0", "0.3"], "--b or --I0"),
                      (["--I", "0.1", "--mu2", "0.3"], "mu2"), (["--I", "0.1", "--A", "-1"], "--A -1.0"),
                      (["--I", "0.1", "--rheology", "user_rheology:PowerLawRheology"], "I_loc_derivative")):
        rc, out, err = _cli(capsys, *bad)
        assert rc == 2 and flag in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1


def test_I0_flag_builds_the_material(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _cli(capsys, "--I", "0.1", "--mu-s", "0.3", "--mu2", "0.6", "--I0", "0.2", "--json")
    assert rc == 0, err
    rec = json.loads(out)
    assert rec["parameters"]["b"] == pytest.approx(0.3 / 0.2, rel=1e-15)
    w = well_posed_window(JopRheology(Material.from_I0(0.3, 0.6, 0.2, 0.48)))
    assert rec["I_min"] == w.I_min and rec["I_max"] == w.I_max


def test_figure_data_and_drawing() -> None:
    import matplotlib

    matplotlib.use("Agg")
    from ngf_spectral.analysis.wellposedness import wellposedness_figure_data
    from ngf_spectral.plotting.wellposedness_figure import plot_wellposedness

    data = wellposedness_figure_data(small=True)
    w = well_posed_window(JOP)
    assert (data.I_min, data.I_max, data.I_min_regularised) == (w.I_min, w.I_max, 0.0)
    k = np.asarray(data.k)
    # local mu(I) at the ill-posed I = 0.005 grows like k^2 at the top of the grid, NGF and the
    # regularised law decay there, and at the well-posed I = 0.1 the local and regularised laws coincide
    local, ngf, reg = (np.asarray(data.envelopes[f"{m}@0.005"]) for m in ("local", "ngf", "regularised"))
    assert local[-1] / local[-2] == pytest.approx((k[-1] / k[-2]) ** 2, rel=1e-3)
    assert ngf[-1] < 0 and reg[-1] < 0 and ngf.max() > 1.0
    assert np.array_equal(data.envelopes["local@0.1"], data.envelopes["regularised@0.1"])
    fig = plot_wellposedness(data)
    assert len(fig.axes) == 4


def test_regularised_law_works_in_the_incline_solvers() -> None:
    """A proper Rheology: the steady solver takes it; above mu_1 it is Jop's law, below theta_1 it creeps."""
    from ngf_spectral.analysis.incline import solve_incline

    reg = RegularisedRheology(GLASS_BEADS)
    same = solve_incline(GLASS_BEADS, 24.0, 10.0, rheology=reg)
    assert same.Fr == pytest.approx(solve_incline(GLASS_BEADS, 24.0, 10.0).Fr, rel=1e-10)
    creep = solve_incline(GLASS_BEADS, 20.0, 30.0, rheology=reg)  # Jop: theta < theta_1, no flow at any H
    assert creep.flowing and creep.converged and 0.0 < creep.Fr < 0.01
    assert not solve_incline(GLASS_BEADS, 20.0, 30.0).flowing


@pytest.mark.parametrize("I, A, t0", [(0.005, 0.48, 0.0), (0.005, 0.48, 1.0), (2.0, 0.1, 0.0)])
def test_supremum_against_a_dense_grid(I: float, A: float, t0: float) -> None:
    """No point of a dense (k, phi) grid exceeds the refined supremum (a coarse one over all
    directions, a fine one around the peak), and the fine grid's best comes within its resolution."""
    w = well_posedness(JOP, I, A=A, t0=t0)
    st = shear_state(JOP, I, A=A, t0=t0)
    coarse = leading_growth_rate(st, np.geomspace(1e-2, 1e2, 300)[:, None], np.linspace(0, math.pi, 360)[None, :])
    assert float(np.max(coarse)) <= w.sup_growth_rate * (1 + 1e-10)
    k = w.k_at_sup * np.geomspace(0.8, 1.25, 300)
    phi = math.radians(w.phi_at_sup_deg) + np.linspace(-0.05, 0.05, 300)
    best = float(np.max(leading_growth_rate(st, k[:, None], phi[None, :])))
    assert w.sup_growth_rate * (1 - 1e-4) <= best <= w.sup_growth_rate * (1 + 1e-10)
