"""Figures and collapse metrics: small inputs, files written, numbers against closed forms.

References: Robin H_stop ``arctan(1/(ell k))/k`` (Neumann surface, Robin base;
derived by hand); the inversions of Eq. 11 and Eq. 14 for theta_stop(H) in
closed form; Eq. 18 solved by the scaled solver (``froude_curve``) for the
exact collapse of variant (c) with z_top = 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ngf_spectral import GLASS_BEADS, JopRheology, hstop_empirical  # noqa: E402
from ngf_spectral.analysis import collapse as co  # noqa: E402
from ngf_spectral.analysis.froude import froude_curve  # noqa: E402
from ngf_spectral.cli.main import main  # noqa: E402
from ngf_spectral.plotting import figures as fg  # noqa: E402

M = GLASS_BEADS


def save(fig: Figure, path: Path) -> None:
    """Save ``fig`` (a pyplot figure, so that plt.show() and notebooks display it) and release it."""
    assert isinstance(fig, Figure) and fig.number in plt.get_fignums()
    fig.savefig(path)
    assert path.stat().st_size > 5000
    plt.close(fig)


def test_hstop_curves_and_plot(tmp_path: Path) -> None:
    th = np.array([22.0, 24.0, 27.0, 30.0])
    c = fg.hstop_curves(theta_deg=th, robin_ells=(1.0,))
    mu = np.tan(np.radians(th))
    eq11 = math.pi * M.A / 2 * np.sqrt((M.mu2 - mu) / (M.delta_mu * (mu - M.mu_s)))
    assert c.eq11 == pytest.approx(eq11, rel=1e-14)
    k = math.pi / (2 * eq11)                                # sqrt(a): cos(k H_stop) = 0 for Dirichlet
    assert c.robin[1.0] == pytest.approx(np.arctan(1 / k) / k, rel=1e-11)
    assert c.theta1_deg == pytest.approx(math.degrees(math.atan(M.mu_s)), rel=1e-15)
    save(fg.plot_hstop(c), tmp_path / "h.png")
    # into the caller's axes: beside a panel of their own, nothing else created
    fig, (mine, ax) = plt.subplots(1, 2)
    before = plt.get_fignums()
    assert fg.plot_hstop(c, ax=ax) is fig and plt.get_fignums() == before
    assert len(ax.lines) >= 4 and not mine.lines  # Eq. 11, Eq. 14 (2), one Robin curve
    with pytest.raises(ValueError, match="needs 1 matplotlib Axes"):
        fg.plot_hstop(c, ax=[mine, ax])
    save(fig, tmp_path / "h2.png")


def test_profiles_normalised_and_plot(tmp_path: Path) -> None:
    sets = fg.profile_sets(R=(1.1, 4.1), z_tops=(0.5,), samples=21)
    ps = sets[0]
    assert ps.H == pytest.approx(np.array([1.1, 4.1]) * JopRheology(M).hstop(24.0), rel=1e-14)
    assert ps.v_over_vs[:, 0] == pytest.approx(1.0, rel=1e-12)          # v = v_surface at z = 0
    assert np.max(np.abs(ps.v_over_vs[:, -1])) < 1e-10                   # no slip at the base
    assert np.all(np.diff(ps.v_over_vs, axis=1) <= 1e-12)                # monotone in depth
    # near H_stop the profile approaches the slow-flow shape 1 - sin(pi z/2H) (paper, Section 4)
    slow = 1 - np.sin(0.5 * np.pi * ps.s)
    assert np.max(np.abs(ps.v_over_vs[0] - slow)) < 0.05
    save(fg.plot_profiles(sets), tmp_path / "p.png")
    fig, axes = plt.subplots(2, 2)
    assert fg.plot_profiles(sets, ax=axes[1, 1]) is fig and axes[1, 1].lines and not axes[0, 0].lines
    with pytest.raises(ValueError, match=r"needs 1 matplotlib Axes.*None for a new figure"):
        fg.plot_profiles(sets, ax=axes)
    with pytest.raises(ValueError, match="needs 1 matplotlib Axes"):
        fg.plot_profiles(sets, ax="left")
    assert fig._suptitle is None  # the caller's figure keeps its own title
    plt.close(fig)


@pytest.fixture(scope="module")
def variants() -> dict[str, co.FroudeVariant]:
    return co.froude_variants(angles=(22.5, 27.0, 30.0), H=(12.0, 40.0, 80.0), R_matched=(2.0, 5.0, 20.0))


def test_exact_collapse_of_variant_c_below_1e9(variants: dict[str, co.FroudeVariant]) -> None:
    m = co.collapse_metrics(variants["c0"])
    assert m.spread_max < 1e-9
    # and the collapsed curve is Eq. 18 (the scaled solver, an independent discretisation of Fr(R))
    fr18 = froude_curve(list(variants["c0"].R_matched), tol=1e-11).Fr
    for s in variants["c0"].matched:
        assert s.Fr == pytest.approx(fr18, rel=1e-8)


def test_collapse_ordering_matches_the_paper(variants: dict[str, co.FroudeVariant]) -> None:
    # "no collapse" (a), "a rather strong collapse" (b), exact for (c) at z_top = 0
    m = {k: co.collapse_metrics(v) for k, v in variants.items()}
    assert m["a"].spread[-1] > 0.5 > m["b"].spread[-1] > m["c"].spread[-1] > 1e3 * m["c0"].spread[-1]
    assert m["b"].beta_rms < m["a"].beta_rms
    R = np.array([[h / JopRheology(M).hstop(t) for h in (12.0, 40.0, 80.0)] for t in (22.5, 27.0, 30.0)])
    assert m["a"].points == np.count_nonzero(R > 2)
    assert m["b"].points == np.count_nonzero(
        np.array([[h / hstop_empirical(t) for h in (12.0, 40.0, 80.0)] for t in (22.5, 27.0, 30.0)]) > 2)


def test_variant_b_reuses_the_jop_solutions(variants: dict[str, co.FroudeVariant]) -> None:
    for sa, sb in zip(variants["a"].figure, variants["b"].figure, strict=True):
        assert sa.Fr == pytest.approx(sb.Fr, rel=0, abs=0)
        assert sb.hstop == pytest.approx(float(hstop_empirical(sb.theta_deg)), rel=1e-15)


def test_plot_froude(tmp_path: Path, variants: dict[str, co.FroudeVariant]) -> None:
    metrics = {k: co.collapse_metrics(v) for k, v in variants.items()}
    fig = fg.plot_froude(variants, exact=froude_curve(np.linspace(1, 30, 10)), metrics=metrics)
    assert len(fig.axes) == 3
    save(fig, tmp_path / "f.png")


def test_theta_stop_against_closed_form_inversions() -> None:
    H = np.array([2.0, 5.0, 40.0])
    gap = co.hstop_gap(angles=(24.0,), H=H)
    c = (2 * H / (math.pi * M.A)) ** 2 * M.delta_mu                    # Eq. 11 solved for tan theta
    mu11 = (M.mu2 + c * M.mu_s) / (1 + c)
    mu14 = M.mu_s + M.delta_mu / (1 + H / 1.65)                         # Eq. 14 solved for tan theta
    assert gap.theta_stop_eq11 == pytest.approx(np.degrees(np.arctan(mu11)), abs=1e-11)
    assert gap.theta_stop_eq14 == pytest.approx(np.degrees(np.arctan(mu14)), abs=1e-11)
    assert gap.hstop_ratio[0] == pytest.approx(JopRheology(M).hstop(24.0) / hstop_empirical(24.0), rel=1e-15)


def test_phase_convergence_and_stability_plots(tmp_path: Path) -> None:
    pm = fg.phase_map(theta_deg=(22.0, 26.0, 30.0), n_H=5)
    assert np.all(pm.Fr[0] == 0) and np.all(pm.Fr[1:] > 0)
    assert pm.H[0] == pytest.approx(np.asarray(JopRheology(M).hstop(pm.theta_deg)), rel=1e-15)
    save(fg.plot_phase(pm), tmp_path / "phase.png")
    cs = fg.convergence_study(n=(8, 16, 32, 40))
    for label, e in cs.errors.items():
        if "sqrt" in label:
            assert e[-1] < 1e-12 < e[0]                                  # spectral in the sqrt map
        else:
            assert e[-1] > 1e-6                                          # algebraic in plain z, z_top = 0
    save(fg.plot_convergence(cs), tmp_path / "conv.png")
    stability = pytest.importorskip("ngf_spectral.analysis.stability")
    hs = JopRheology(M).hstop(24.0)
    tab = stability.stability_exchange(M, 24.0, hs * np.array([0.6, 1.0, 1.5, 3.0]))
    save(fg.plot_branch_stability(tab), tmp_path / "stab.png")


def test_transients_plot(tmp_path: Path) -> None:
    tr = fg.transient_checks(H_relax=6.0, n=16)
    assert tr.stop.relative_error < 1e-6 and tr.tilt.relative_error < 1e-6
    assert tr.onset.growth.relative_error < 1e-6 and tr.relax.g_error < 1e-6
    save(fg.plot_transients(tr), tmp_path / "tr.png")


def test_main_job_smoke(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "figs"
    before = plt.get_fignums()
    assert main(["reproduce", "--small", "--out", str(out), "--formats", "png",
                 "--only", "fig2b_hstop", "fig4b_profiles"]) == 0
    assert plt.get_fignums() == before  # the main job releases every figure it saved
    cap = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["fig2b_hstop.png", "fig4b_profiles.png"]
    progress = [line for line in cap.err.splitlines() if line.startswith("[")]
    assert [line.split()[1] for line in progress] == ["fig2b_hstop:", "fig4b_profiles:"]   # one line per figure
    assert "done:" in cap.err and "skipped" not in cap.err
    for fragment in ("Eq.11", "theta_stop", "Fig. 4b heights"):
        assert fragment in cap.out
    # --only computes only what its figures need: no Fig. 5 data, so no collapse table
    assert "spread" not in cap.out and "(c0)" not in cap.out
    # the headline H_stop at 24 deg is Eq. 11
    assert f"{JopRheology(M).hstop(24.0):.10g}" in cap.out


def test_figures_alias_and_bad_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["figures", "--out", str(tmp_path), "--formats", "gif"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_reproduce_help_lists_every_figure() -> None:
    from ngf_spectral.cli.reproduce_command import FIGURE_NAMES_FOR_HELP
    from ngf_spectral.plotting.reproduce import FIGURE_NAMES

    assert FIGURE_NAMES_FOR_HELP == FIGURE_NAMES


def test_drawing_in_worker_processes_writes_the_same_files(tmp_path: Path) -> None:
    """make_all with a drawing process (fork) against drawing in line: the same PNG bytes, the
    files in the same order."""
    from ngf_spectral.plotting import reproduce as rp

    if rp.draw_workers(1) == 0:
        pytest.skip("no fork start method on this platform: drawing is always in line")
    names = ["fig2b_hstop", "fig4b_profiles"]
    serial = rp.make_all(tmp_path / "a", formats=("png",), small=True, only=names, workers=0)
    forked = rp.make_all(tmp_path / "b", formats=("png",), small=True, only=names, workers=1)
    assert [p.name for p in serial.files] == [p.name for p in forked.files] == [f"{n}.png" for n in names]
    for a, b in zip(serial.files, forked.files, strict=True):
        assert a.read_bytes() == b.read_bytes()
    assert list(forked.draw_seconds) == names and all(s > 0 for s in forked.draw_seconds.values())
    # (a failure inside a drawing process: tests/test_drawing.py)
