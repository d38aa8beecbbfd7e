"""``ngf-spectral hysteresis`` (issue 13): JSON/CSV convention, delta_mu = 0 is Eq. 11, errors exit 2."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from ngf_spectral.cli.main import main
from ngf_spectral.io.export import record_rows
from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology

ROOT = Path(__file__).resolve().parents[1]


def _record(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> list[dict]:
    """The rows of the command's one record (the table under profiles, the tabular commands' one shape)."""
    return record_rows(_record(capsys, argv))


def test_json_one_record_per_angle(capsys: pytest.CaptureFixture[str]) -> None:
    rec = _record(capsys, ["hysteresis", "--theta", "20.5", "24", "--delta-mu", "0.02", "--json"])
    rows = record_rows(rec)
    assert [r["theta_deg"] for r in rows] == [20.5, 24.0]
    assert rec["kind"] == "HysteresisCurves" and rec["units"]["hstop_over_d"] == "d"
    assert rec["parameters"]["rheology_parameters"]["delta_mu"] == 0.02
    for r in rows:
        assert r["mu_s"] == GLASS_BEADS.mu_s
    assert rows[0]["hstart_over_d"] == "inf" and math.isfinite(rows[0]["hstop_over_d"])
    assert rows[1]["hstop_over_d"] < rows[1]["hstart_over_d"] == JopRheology(GLASS_BEADS).hstop(24.0)
    assert rows[1]["theta_stop_inf_deg"] < rows[1]["theta_maxwell_deg"] < rows[1]["theta_start_inf_deg"]


def test_delta_mu_zero_gives_eq11(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "h.csv"
    rows = _json(capsys, ["hysteresis", "--theta", "22", "24", "26", "--delta-mu", "0", "--json",
                          "--csv", str(out)])
    for r in rows:
        eq11 = 0.5 * math.pi * GLASS_BEADS.A / math.sqrt(
            GLASS_BEADS.delta_mu * (math.tan(math.radians(r["theta_deg"])) - GLASS_BEADS.mu_s)
            / (GLASS_BEADS.mu2 - math.tan(math.radians(r["theta_deg"]))))
        assert r["hstart_over_d"] == r["hstop_over_d"] == JopRheology(GLASS_BEADS).hstop(r["theta_deg"])
        assert r["hstop_over_d"] == pytest.approx(eq11, rel=1e-14)
    with out.open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    table = list(csv.DictReader(lines))
    assert [float(t["hstop_over_d"]) for t in table] == [r["hstop_over_d"] for r in rows]


@pytest.mark.parametrize("argv, fragment", [
    (["hysteresis", "--theta", "24", "--delta-mu", "-0.1"], "--delta-mu = -0.1"),
    (["hysteresis", "--theta", "24", "--width", "0"], "--width = 0.0"),
    (["hysteresis", "--theta", "95"], "--theta = 95.0"),
    (["hysteresis", "--theta", "24", "--mu2", "0.1"], "mu2"),
])
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], argv: list[str], fragment: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_help_loads_no_scipy() -> None:
    code = ("import sys, contextlib, io\n"
            "from ngf_spectral.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['hysteresis', '--help'])\n"
            "print(sorted(m for m in ('scipy', 'sympy', 'matplotlib') if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
