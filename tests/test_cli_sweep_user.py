"""`ngf-spectral sweep --rheology package.module:Class --rheology-param NAME=V1,V2`: a user's
rheology swept on the command line, its own parameters spanning grid axes.  Reference: Eq. 11
in closed form for the power law of the tests, H_stop = (pi A/2)/sqrt(c I_loc) with
I_loc = ((mu - mu_s)/c)^(1/n); and the same flow solved in Python from the class itself."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from user_rheology import PowerLawRheology

from ngf_spectral import GLASS_BEADS, solve_incline
from ngf_spectral.cli.main import main

CLASS = "user_rheology:PowerLawRheology"


def _hstop(theta: float, c: float, n: float) -> float:
    mu = math.tan(math.radians(theta))
    return 0.5 * math.pi * GLASS_BEADS.A / math.sqrt(c * ((mu - GLASS_BEADS.mu_s) / c) ** (1 / n))


def test_sweeps_its_own_parameters(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    assert main(["sweep", "--theta", "26", "--H", "10", "--rheology", CLASS, "--rheology-param", "n=0.5,0.7",
                 "--rheology-param", "c=1.1", "--executor", "process", "--workers", "1", "--json"]) == 0
    cols = json.loads(capsys.readouterr().out)["profiles"]  # the class was imported in the worker too
    assert cols["n"] == [0.5, 0.7] and cols["c"] == [1.1, 1.1] and cols["status"] == ["ok", "ok"]
    for n, hs, Fr in zip(cols["n"], cols["hstop_over_d"], cols["Fr"], strict=True):
        assert hs == pytest.approx(_hstop(26.0, 1.1, n), rel=1e-13)
        flow = solve_incline(PowerLawRheology(GLASS_BEADS, c=1.1, n=n), 26.0, 10.0)
        assert Fr == pytest.approx(flow.Fr, rel=1e-9)
    # the table shows the parameter that varies
    assert main(["sweep", "--theta", "26", "--H", "10", "--rheology", CLASS, "--rheology-param", "n=0.5,0.7",
                 "--executor", "serial", "--quiet"]) == 0
    header = capsys.readouterr().out.splitlines()[0].split()
    assert header[:3] == ["theta_deg", "H_over_d", "n"]


@pytest.mark.parametrize(("args", "message"), [
    (["--rheology", "jop", "--rheology-param", "n=0.5"], "--rheology-param applies to your own rheology class"),
    (["--rheology", CLASS, "--rheology-param", "q=0.5"], "--rheology: rheology = 'user_rheology:PowerLawRheology'"),
    (["--rheology", CLASS, "--rheology-param", "n=0.5", "--rheology-param", "n=2"], "n is given twice"),
    (["--rheology", CLASS, "--rheology-param", "A=1"], "--rheology-param A: the sweep has an input of that name"),
    (["--rheology", CLASS, "--rheology-param", "n=0.5,x"], "'x' is not a number"),
    (["--rheology", "user_rheology:Nope"], "has no 'Nope'"),
    (["--rheology", "foo"], "--rheology 'foo' is not one of jop, linear, consistent or package.module:ClassName"),
])
def test_bad_rheology_input_is_a_one_line_error(args: list[str], message: str, capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    assert main(["sweep", "--theta", "26", "--H", "10", *args, "--executor", "serial"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
