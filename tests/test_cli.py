"""CLI: JSON output against the closed forms, errors as one line + exit 2."""

from __future__ import annotations

import json
import math

import pytest

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.cli import main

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


def test_reproduce_runs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce"]) == 0
    assert "H_stop" in capsys.readouterr().out


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert "ngf-spectral" in capsys.readouterr().out
