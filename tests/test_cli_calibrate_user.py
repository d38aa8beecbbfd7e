"""`ngf-spectral calibrate --rheology package.module:Class`: a user's rheology is fitted on the
command line too, its own parameters by name, and recovers the values synthetic data were made
with (closed form: H_stop = (pi A/2)/sqrt(c I_loc), Eq. 11, for the power law of the tests)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from user_rheology import PowerLawRheology

from ngf_spectral import GLASS_BEADS
from ngf_spectral.cli.main import main

CLASS = "user_rheology:PowerLawRheology"


def _data(tmp_path: Path, c: float) -> Path:
    th = np.array([22.0, 23.0, 24.5, 26.0, 28.0, 30.0])
    mu = np.tan(np.radians(th))
    k_I = c * ((mu - GLASS_BEADS.mu_s) / c) ** (1 / 0.5)  # k I_loc of the power law, n = 1/2
    hs = 0.5 * math.pi * GLASS_BEADS.A / np.sqrt(k_I)
    rng = np.random.default_rng(3)
    hs = hs * np.exp(0.01 * rng.standard_normal(th.size))
    path = tmp_path / "hstop.csv"
    path.write_text("theta_deg,hstop_over_d\n" + "".join(f"{float(t)!r},{float(h)!r}\n" for t, h in zip(th, hs, strict=True)))
    return path


def test_fits_its_own_parameter(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    path = _data(tmp_path, c=1.3)
    assert main(["calibrate", str(path), "--rheology", CLASS, "--fit", "c", "--space", "H", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["report"]["converged"]
    assert abs(rec["c"] - 1.3) <= 3 * rec["c_se"] and rec["c_se"] < 0.1
    assert isinstance(PowerLawRheology(GLASS_BEADS), PowerLawRheology)


def test_refuses_a_parameter_it_does_not_have(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    path = _data(tmp_path, c=1.3)
    assert main(["calibrate", str(path), "--rheology", CLASS, "--fit", "q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fit 'q' is not one of A, mu_s, mu2, c, n" in err[0]
    assert main(["calibrate", str(path), "--fit", "c"]) == 2  # the Jop law has no c
    assert "--fit 'c' is not one of A, mu_s, mu2" in capsys.readouterr().err
