"""CLI: JSON output against the closed forms, errors as one line + exit 2."""

from __future__ import annotations

import json
import math

import pytest

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.cli.main import main

PAPER_ANGLES = ["22.5", "24", "25.5", "27", "28.5", "30"]


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_hstop_json_paper_angles(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_json(capsys, ["hstop", "--theta", *PAPER_ANGLES, "--json"])
    assert [r["theta_deg"] for r in rows] == [float(t) for t in PAPER_ANGLES]
    m = GLASS_BEADS
    for r in rows:
        t = math.tan(math.radians(r["theta_deg"]))
        eq11 = math.pi * m.A / 2 * math.sqrt((m.mu2 - t) / (m.delta_mu * (t - m.mu_s)))
        assert r["hstop_over_d"] == pytest.approx(eq11, rel=1e-14)
        assert r["rheology"] == "jop"


def test_hstop_material_override(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_json(capsys, ["hstop", "--theta", "25", "--A", "1.0", "--rheology", "linear", "--json"])
    expected = JopRheology(GLASS_BEADS).hstop(25.0)  # different rheology and A: must differ
    assert rows[0]["hstop_over_d"] != pytest.approx(expected)
    t = math.tan(math.radians(25.0))
    assert rows[0]["hstop_over_d"] == pytest.approx(math.pi / 2 / math.sqrt(t - GLASS_BEADS.mu_s))


def test_hstop_static_angle_json_inf(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_json(capsys, ["hstop", "--theta", "15", "40", "--json"])
    assert rows[0]["hstop_over_d"] == "inf" and rows[1]["hstop_over_d"] == 0.0


def test_hstop_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hstop", "--theta", "24"]) == 0
    out = capsys.readouterr().out
    assert "hstop_over_d" in out and "2.61" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["hstop", "--theta", "95"], "theta_deg"),
        (["hstop", "--theta", "x"], "invalid float"),
        (["hstop", "--theta", "24", "--mu2", "0.1"], "mu2"),
        (["hstop", "--theta", "24", "--phi", "nan"], "phi"),
        (["hstop", "--theta", "24", "--rheology", "nope"], "rheology"),
        (["nosuchcommand"], "invalid choice"),
        ([], ""),
    ],
)
def test_cli_errors_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert "Traceback" not in err


def test_reproduce_runs(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    # the smoke version of the main job (the full job is what CI's first command runs)
    argv = ["reproduce", "--small", "--only", "fig2b_hstop", "--formats", "png", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert "H_stop" in capsys.readouterr().out
    assert (tmp_path / "fig2b_hstop.png").stat().st_size > 0


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert "ngf-spectral" in capsys.readouterr().out


def test_hstop_default_bcs_carry_eigen_value(capsys: pytest.CaptureFixture[str]) -> None:
    rows = run_json(capsys, ["hstop", "--theta", "24", "27", "--json"])
    for r in rows:
        assert r["hstop_eigen_over_d"] == pytest.approx(r["hstop_over_d"], rel=1e-12)


def test_hstop_robin_base_from_eigenproblem(capsys: pytest.CaptureFixture[str]) -> None:
    # Neumann surface, Robin base g + ell g_z = 0: cos(kH) - ell k sin(kH) = 0 with
    # k = sqrt(source)/A, so H_stop = arctan(1/(ell k))/k (derived by hand).
    rows = run_json(capsys, ["hstop", "--theta", "24", "--base", "robin:1", "--json"])
    jop = JopRheology(GLASS_BEADS)
    k = math.sqrt(jop.source(math.tan(math.radians(24.0)))) / GLASS_BEADS.A
    assert rows[0]["hstop_over_d"] == pytest.approx(math.atan(1 / k) / k, rel=1e-12)
    assert rows[0]["method"].startswith("eigen")


def test_growth_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "5", "--modes", "2", "--json"])
    jop = JopRheology(GLASS_BEADS)
    src = jop.source(math.tan(math.radians(24.0)))
    A2 = GLASS_BEADS.A ** 2
    expected = [src - A2 * ((2 * j + 1) * math.pi / 10) ** 2 for j in range(2)]
    assert out["growth_rates"] == pytest.approx(expected, rel=1e-12)
    assert out["N"] > 0 and out["error_estimate"] < 1e-10


def test_growth_flowing_state_is_stable(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["growth", "--theta", "24", "--H", "5", "--state", "flowing", "--json"])
    assert out["growth_rates"][0] < 0


@pytest.mark.parametrize("argv, fragment", [
    (["growth", "--theta", "24", "--H", "-1"], "H_over_d"),
    (["growth", "--theta", "24", "--H", "5", "--kx", "-1"], "kx"),
    (["growth", "--theta", "24", "--H", "5", "--modes", "0"], "modes"),
    (["hstop", "--theta", "24", "--base", "robin:-1"], "ell"),
    (["hstop", "--theta", "24", "--surface", "sticky"], "sticky"),
    (["froude", "--R", "0.5"], "R"),
    (["incline", "--theta", "40", "--H", "10"], "theta_2"),
])
def test_more_cli_errors(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_incline_and_froude_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["incline", "--theta", "24", "--H", "2", "--json"])
    assert out["flowing"] is False and out["Fr"] == 0.0
    out = run_json(capsys, ["incline", "--theta", "24", "--H", "10", "--json"])
    assert out["flowing"] is True and out["Fr"] > 0 and out["surface_velocity"] > 0
    rows = run_json(capsys, ["froude", "--R", "1", "3", "--json"])
    assert rows[0]["Fr"] == 0.0 and rows[1]["Fr"] > 0 and set(rows[1]) >= {"R", "Fr", "g_surface", "N", "error_estimate"}
