"""``ngf-spectral calibrate --sigma COLUMN``: per-point measurement errors from a column of the data
file, against scipy's ``curve_fit(sigma=..., absolute_sigma=True)`` on Eq. 11 inverted here by
brentq (nothing of the package's model), and the errors a bad column gives (one line, exit 2).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, curve_fit

from ngf_spectral.analysis.calibrate import calibrate, hstop_data, read_hstop_csv
from ngf_spectral.cli.main import main
from ngf_spectral.model.rheology import GLASS_BEADS as M

H_DATA = np.linspace(1.5, 20.0, 12)
SIGMA = np.linspace(0.1, 0.6, H_DATA.size)  # degrees: the thin layers measured best


def hstop_eq11(theta: float, A: float, mu_s: float) -> float:
    mu = math.tan(math.radians(theta))
    return 0.5 * math.pi * A * math.sqrt((M.mu2 - mu) / ((M.mu2 - mu_s) * (mu - mu_s)))


def theta_stop_ref(H: float, A: float, mu_s: float) -> float:
    t1, t2 = math.degrees(math.atan(mu_s)), math.degrees(math.atan(M.mu2))
    return brentq(lambda t: hstop_eq11(t, A, mu_s) - H, t1 + 1e-12, t2 - 1e-12, xtol=1e-15, rtol=1e-15)


@pytest.fixture()
def data_file(tmp_path: Path) -> tuple[Path, np.ndarray]:
    rng = np.random.default_rng(11)
    theta = np.array([theta_stop_ref(h, 0.5, 0.385) for h in H_DATA]) + rng.normal(0.0, 1.0, H_DATA.size) * SIGMA
    rows = "".join(f"{float(t)!r},{float(h)!r},{float(s)!r}\n" for t, h, s in zip(theta, H_DATA, SIGMA, strict=True))
    path = tmp_path / "hstop.csv"
    path.write_text("# a column of errors besides the data\ntheta_deg,hstop_over_d,sigma_deg\n" + rows)
    return path, theta


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_sigma_column_is_curve_fits_absolute_sigma(data_file, capsys) -> None:
    """A and mu_s with their standard errors as curve_fit's (LM, differenced Jacobian: 1e-4 on the
    errors), and the same fit as the Python API given the column as an array (bit for bit)."""
    path, theta = data_file
    rec = run_json(capsys, ["calibrate", str(path), "--sigma", "sigma_deg", "--fit", "A", "mu_s", "--json"])
    p, cov = curve_fit(lambda h, A, mu_s: np.array([theta_stop_ref(x, A, mu_s) for x in h]), H_DATA, theta,
                       p0=[0.48, 0.382], sigma=SIGMA, absolute_sigma=True, epsfcn=1e-12)
    for k, (name, value) in enumerate(zip(("A", "mu_s"), p, strict=True)):
        assert abs(rec[name] - value) <= 1e-7 * abs(value)
        se = math.sqrt(cov[k, k])
        assert abs(rec[f"{name}_se"] - se) <= 1e-4 * se
    assert rec["success"] and rec["parameters"]["sigma"] == 1.0
    assert rec["profiles"]["point_sigma"] == pytest.approx(list(SIGMA), rel=1e-15, abs=0)
    assert rec["units"]["point_sigma"] == "degrees"
    api = calibrate(hstop_data(theta, H_DATA), fit=["A", "mu_s"], sigma=SIGMA)
    assert rec["A"] == api.parameters["A"] and rec["mu_s_se"] == api.standard_errors["mu_s"]
    # the column read by the Python API is the same data
    assert calibrate(read_hstop_csv(path, sigma_column="sigma_deg"), fit=["A", "mu_s"]).parameters == api.parameters


def test_sigma_column_in_ln_H_space(tmp_path: Path, capsys) -> None:
    """--space H: sigma_i relative in H, residuals ln H_stop(theta_i) - ln H_i (curve_fit on ln H)."""
    theta = np.linspace(23.0, 29.0, 10)
    rel = np.linspace(0.05, 0.2, theta.size)
    rng = np.random.default_rng(5)
    H = np.array([hstop_eq11(t, 0.5, M.mu_s) for t in theta]) * np.exp(rel * rng.normal(0.0, 1.0, theta.size))
    path = tmp_path / "h.csv"
    path.write_text("theta_deg,hstop_over_d,Sigma_Rel\n" + "".join(
        f"{float(t)!r},{float(h)!r},{float(s)!r}\n" for t, h, s in zip(theta, H, rel, strict=True)))
    rec = run_json(capsys, ["calibrate", str(path), "--sigma", "sigma_rel", "--space", "H", "--json"])
    p, cov = curve_fit(lambda t, A: np.log([hstop_eq11(x, A, M.mu_s) for x in t]), theta, np.log(H),
                       p0=[0.48], sigma=rel, absolute_sigma=True, epsfcn=1e-12)
    assert abs(rec["A"] - p[0]) <= 1e-7 * p[0]
    assert abs(rec["A_se"] - math.sqrt(cov[0, 0])) <= 1e-4 * math.sqrt(cov[0, 0])
    assert rec["units"]["point_sigma"] == "1 (relative, ln H)"


def test_one_sigma_for_all_points_and_the_unused_column(tmp_path: Path, capsys) -> None:
    """--sigma 0.3 is still one error for every point (curve_fit with that sigma); a file with a
    column named sigma that is not asked for is fitted unweighted, with a warning saying so."""
    path = tmp_path / "d.csv"
    theta = [theta_stop_ref(h, 0.5, M.mu_s) + 0.1 * (-1) ** i for i, h in enumerate(H_DATA)]
    path.write_text("theta_deg,hstop_over_d,sigma\n" + "".join(
        f"{float(t)!r},{float(h)!r},{float(s)!r}\n" for t, h, s in zip(theta, H_DATA, SIGMA, strict=True)))
    rec = run_json(capsys, ["calibrate", str(path), "--sigma", "0.3", "--json"])
    _, cov = curve_fit(lambda h, A: np.array([theta_stop_ref(x, A, M.mu_s) for x in h]), H_DATA, theta,
                       p0=[0.48], sigma=np.full(H_DATA.size, 0.3), absolute_sigma=True, epsfcn=1e-12)
    assert abs(rec["A_se"] - math.sqrt(cov[0, 0])) <= 1e-4 * math.sqrt(cov[0, 0])
    assert "point_sigma" not in rec["profiles"] and rec["units"]["sigma"] == "degrees"
    assert main(["calibrate", str(path)]) == 0
    err = capsys.readouterr().err
    assert "column 'sigma' that is not used" in err and "--sigma sigma" in err


@pytest.mark.parametrize(("row", "argv", "says"), [
    ("21.5,3.0,-0.2", ["--sigma", "sigma_deg"], "line 4: sigma_deg = '-0.2' is outside the valid range"),
    ("21.5,3.0,0", ["--sigma", "sigma_deg"], "line 4: sigma_deg = '0' is outside the valid range"),
    ("21.5,3.0,nan", ["--sigma", "sigma_deg"], "line 4: sigma_deg = 'nan' is not finite"),
    ("21.5,3.0,inf", ["--sigma", "sigma_deg"], "line 4: sigma_deg = 'inf' is not finite"),
    ("21.5,3.0", ["--sigma", "sigma_deg"], "line 4: expected 3 fields (theta_deg, hstop_over_d, sigma_deg), found 2"),
    ("21.5,3.0,0.1,9", ["--sigma", "sigma_deg"], "line 4: expected 3 fields"),
    ("21.5,3.0,wide", ["--sigma", "sigma_deg"], "line 4: sigma_deg = 'wide' is not a number"),
    ("21.5,3.0,0.1", ["--sigma", "sigma"], "--sigma 'sigma' is neither a number nor a column of the data"),
    ("21.5,3.0,0.1", ["--sigma", "theta_deg"], "--sigma 'theta_deg' is a data column"),
    ("21.5,3.0,0.1", ["--sigma", "-1"], "--sigma = -1.0 is outside the valid range"),
])
def test_a_bad_sigma_is_one_line_and_exit_2(tmp_path: Path, capsys, row: str, argv: list[str], says: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("theta_deg,hstop_over_d,sigma_deg\n22.0,8.0,0.1\n23.0,5.0,0.2\n" + row + "\n24.0,3.5,0.3\n")
    assert main(["calibrate", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and says in err, err


def test_the_api_refuses_two_sigmas(data_file) -> None:
    path, _ = data_file
    with pytest.raises(ValueError, match="give one of them"):
        calibrate(read_hstop_csv(path, sigma_column="sigma_deg"), sigma=0.2)
