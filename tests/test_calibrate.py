"""Calibration of A (mu_s, mu2) from H_stop(theta) data, against independent references.

References:

* the model: Eq. 11 written out here, ``H_stop = (pi A/2) sqrt((mu2 - mu)/(Delta mu (mu - mu_s)))``
  (Jop) and ``(pi A/2)/sqrt(mu - mu_s)`` (linear), inverted by brentq; for Robin
  BCs the leading eigenvalue from the transcendental equation
  ``tan(kH)(1 - l_s l_b k^2) = -k (l_s + l_b)`` solved with mpmath;
* for Robin BCs in H-space the first root in ``kH`` of the same determinant (mpmath);
* the Jacobian: central differences of the model;
* the fit and its standard errors: scipy.optimize.curve_fit (Levenberg--Marquardt,
  finite-difference Jacobian, ``pcov = s^2 (J^T J)^{-1}``) on the residuals built
  from the references above;
* the standard errors' meaning: Monte Carlo coverage of the true A over 200
  noisy replicates (binomial tolerance).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
from scipy.optimize import brentq, curve_fit

from ngf_spectral import GLASS_BEADS, hstop_empirical, parse_bc
from ngf_spectral.analysis.calibrate import (
    FITTABLE,
    MAX_RESIDUAL_STD,
    CalibrationResult,
    DataError,
    _hstop_model,
    _theta_model,
    calibrate,
    hstop_data,
    read_hstop_csv,
    theta_stop,
)
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import to_csv, to_dict
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, RobinBC
from ngf_spectral.model.rheology import make_rheology

M = GLASS_BEADS
PAPER_ANGLES = np.array([22.5, 24.0, 25.5, 27.0, 28.5, 30.0])
H_SYNTH = np.linspace(1.5, 20.0, 12)


# -- independent references ------------------------------------------------------------
def hstop_eq11(theta: float, A: float, mu_s: float, mu2: float, rheology: str = "jop") -> float:
    mu = math.tan(math.radians(theta))
    if rheology == "linear":
        return 0.5 * math.pi * A / math.sqrt(mu - mu_s)
    return 0.5 * math.pi * A * math.sqrt((mu2 - mu) / ((mu2 - mu_s) * (mu - mu_s)))


def theta_stop_ref(H: float, A: float, mu_s: float, mu2: float, rheology: str = "jop") -> float:
    """Invert Eq. 11 by bracketing in theta (no closed-form inverse used)."""
    t1 = math.degrees(math.atan(mu_s))
    t2 = math.degrees(math.atan(mu2)) if rheology != "linear" else 89.9
    return brentq(lambda t: hstop_eq11(t, A, mu_s, mu2, rheology) - H, t1 + 1e-12, t2 - 1e-12,
                  xtol=1e-15, rtol=1e-15)


def lambda1_robin(H: float, ell_s: float, ell_b: float) -> float:
    """Leading eigenvalue of -d^2/dz^2 on [0, H], g - l_s g' = 0 at 0, g + l_b g' = 0 at H (mpmath)."""
    mp.mp.dps = 30
    f = lambda k: mp.sin(k * H) * (1 - ell_s * ell_b * k * k) + k * (ell_s + ell_b) * mp.cos(k * H)  # noqa: E731
    # the first root lies in (0, pi/H): bracket it on a fine grid
    ks = [mp.mpf(i) * mp.pi / H / 400 for i in range(1, 401)]
    for a, b in zip(ks, ks[1:], strict=False):
        if f(a) * f(b) <= 0:
            return float(mp.findroot(f, (a, b), solver="anderson") ** 2)
    raise AssertionError("no root")


def synthetic(sigma: float, seed: int, A: float = 0.48) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    th = np.array([theta_stop_ref(h, A, M.mu_s, M.mu2) for h in H_SYNTH])
    return th + rng.normal(0.0, sigma, th.size), H_SYNTH


# -- the model -------------------------------------------------------------------------
@pytest.mark.parametrize("rheology", ["jop", "consistent", "linear"])
def test_theta_stop_inverts_eq11(rheology: str) -> None:
    ref_rh = "linear" if rheology == "linear" else "jop"
    H = np.geomspace(0.3, 300.0, 9)
    got = theta_stop(H, M, rheology=rheology)
    ref = [theta_stop_ref(h, M.A, M.mu_s, M.mu2, ref_rh) for h in H]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11)  # degrees; brentq to ~1e-13


@pytest.mark.parametrize("ell_s, ell_b", [(0.5, 0.2), (3.0, 0.0), (0.0, 1.0)])
def test_theta_stop_robin_against_transcendental_root(ell_s: float, ell_b: float) -> None:
    for H in (0.7, 2.0, 9.0):
        lam = lambda1_robin(H, ell_s, ell_b)
        s = M.A**2 * lam  # k I_loc at onset = A^2 lambda_1
        # invert s = Delta mu (mu - mu_s)/(mu2 - mu) by brentq in mu
        mu = brentq(lambda m, s=s: M.delta_mu * (m - M.mu_s) / (M.mu2 - m) - s, M.mu_s, M.mu2 * (1 - 1e-15),
                    xtol=1e-16)
        got = theta_stop(H, M, surface=RobinBC(ell_s), base=RobinBC(ell_b))
        assert got == pytest.approx(math.degrees(math.atan(mu)), abs=1e-9)  # eigen-solve to ~1e-12


@pytest.mark.parametrize("rheology", ["jop", "linear"])
@pytest.mark.parametrize("space", ["theta", "H"])
def test_model_jacobian_matches_finite_differences(rheology: str, space: str) -> None:
    p0 = np.array([0.55, 0.39, 0.62])
    th = np.array([22.0, 25.0, 29.0])
    lam = (0.5 * math.pi / np.array([1.0, 4.0, 15.0])) ** 2

    def f(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rh = make_rheology(rheology, M.replace(A=p[0], mu_s=p[1], mu2=p[2]))
        if space == "theta":
            return _theta_model(lam, rh, FITTABLE)
        v, g, _ = _hstop_model(th, rh, FITTABLE, NEUMANN, DIRICHLET)
        return v, g

    _, J = f(p0)
    for j in range(3):
        h = 1e-6 * p0[j]
        e = np.zeros(3)
        e[j] = h
        fd = (f(p0 + e)[0] - f(p0 - e)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-9)


# -- recovering known parameters ---------------------------------------------------------
def test_recovers_A_from_noisy_data_within_its_standard_error() -> None:
    th, H = synthetic(sigma=0.2, seed=2015)
    res = calibrate(hstop_data(th, H), fit=["A"], material=M.replace(A=0.9))
    A, se = res.parameters["A"], res.standard_errors["A"]
    assert res.success and res.at_bound == ()
    # this draw lands within one standard error (0.42 se); a single draw can only be held to
    # 3 se in general -- what 1 se means is checked by the coverage test below
    assert abs(A - 0.48) < se
    assert abs(A - 0.48) < 3 * se
    assert 0.002 < se < 0.02  # 0.2 deg noise on 12 points: se ~ 0.008
    assert res.residual_std == pytest.approx(0.2, rel=0.5)


def test_standard_error_coverage_monte_carlo() -> None:
    """Over 200 replicates: |A_hat - A| <= se in ~68.3% of them, and se ~ the spread of A_hat."""
    hits, est, ses = 0, [], []
    for seed in range(200):
        th, H = synthetic(sigma=0.2, seed=seed)
        r = calibrate(hstop_data(th, H), fit=["A"])
        a, se = r.parameters["A"], r.standard_errors["A"]
        hits += abs(a - 0.48) <= se
        est.append(a)
        ses.append(se)
    frac = hits / 200
    # binomial sd of the fraction: sqrt(0.683 * 0.317 / 200) = 0.033; 3 sd either side
    assert 0.583 <= frac <= 0.782, frac
    assert np.mean(ses) == pytest.approx(np.std(est, ddof=1), rel=0.2)
    assert np.mean(est) == pytest.approx(0.48, abs=3 * np.std(est) / math.sqrt(200))


def test_recovers_all_three_parameters_from_noisy_data() -> None:
    th, H = synthetic(sigma=0.1, seed=7)
    res = calibrate(hstop_data(th, H), fit=["A", "mu_s", "mu2"], material=M.replace(A=0.8, mu_s=0.35, mu2=0.7))
    for k, true in (("A", 0.48), ("mu_s", 0.382), ("mu2", 0.643)):
        assert abs(res.parameters[k] - true) < 3 * res.standard_errors[k], k
    assert res.covariance.shape == (3, 3)
    assert np.allclose(np.diag(res.correlation), 1.0)


def hstop_true(theta: np.ndarray, m, surface: str, base: str) -> np.ndarray:
    """H_stop of material m: Eq. 11 (x2 for Dirichlet at both ends), hstop_general for Robin ends."""
    if (surface, base) == ("neumann", "dirichlet"):
        return np.array([hstop_eq11(t, m.A, m.mu_s, m.mu2) for t in theta])
    if (surface, base) == ("dirichlet", "dirichlet"):
        return np.array([2 * hstop_eq11(t, m.A, m.mu_s, m.mu2) for t in theta])
    out = []
    for t in theta:
        mu = math.tan(math.radians(t))
        a = m.delta_mu * (mu - m.mu_s) / (m.mu2 - mu) / m.A**2
        out.append(hstop_robin_mp(a, parse_bc(surface).ell, parse_bc(base).ell))
    return np.array(out)


def hstop_robin_mp(a: float, ell_s: float, ell_b: float) -> float:
    """Root in H of lambda_1(H) = a: the first root t = kH in (0, pi) of the determinant of
    tests/test_eigen.py, ``(1 - l_s l_b k^2) sin t + k (l_s + l_b) cos t`` divided by
    ``(1 + l_s)(1 + l_b)`` (so that l = inf, Neumann, is allowed; mpmath)."""

    def ab(ell: float) -> tuple[mp.mpf, mp.mpf]:
        return (mp.mpf(0), mp.mpf(1)) if math.isinf(ell) else (1 / (1 + mp.mpf(ell)), mp.mpf(ell) / (1 + mp.mpf(ell)))

    with mp.workdps(40):
        k = mp.sqrt(mp.mpf(a))
        (a_s, b_s), (a_b, b_b) = ab(ell_s), ab(ell_b)
        f = lambda t: (a_s * a_b - b_s * b_b * k * k) * mp.sin(t) + k * (a_s * b_b + b_s * a_b) * mp.cos(t)  # noqa: E731
        t = mp.findroot(f, (mp.mpf(10) ** -35, mp.pi), solver="anderson")
        assert 0 < t < mp.pi
        return float(t / k)


@pytest.mark.parametrize("space", ["theta", "H"])
@pytest.mark.parametrize("bcs", [("neumann", "dirichlet"), ("robin:0.5", "robin:0.2"), ("dirichlet", "dirichlet")])
def test_exact_data_recovered_exactly(space: str, bcs: tuple[str, str]) -> None:
    true = M.replace(A=0.6, mu_s=0.40, mu2=0.60)
    th = np.array([22.5, 23.5, 24.5, 26.0, 28.0, 30.0])
    H = hstop_true(th, true, *bcs)
    res = calibrate(hstop_data(th, H), fit=["A", "mu_s", "mu2"], space=space, surface=bcs[0], base=bcs[1])
    for k in ("A", "mu_s", "mu2"):
        assert res.parameters[k] == pytest.approx(getattr(true, k), rel=1e-7), k
    np.testing.assert_allclose(res.hstop(th), H, rtol=1e-9)
    assert res.residual_std < 1e-8


def test_fit_of_eq14_at_the_paper_angles_matches_curve_fit() -> None:
    """Eq. 14 sampled at 22.5..30 deg, fitted with A, mu_s, mu2 in theta: same optimum and
    standard errors as scipy's curve_fit (LM, differenced Jacobian) on the brentq inverse."""
    H = np.asarray(hstop_empirical(PAPER_ANGLES))
    res = calibrate(hstop_data(PAPER_ANGLES, H), fit=["A", "mu_s", "mu2"])

    def model(Hv: np.ndarray, A: float, mu_s: float, mu2: float) -> np.ndarray:
        return np.array([theta_stop_ref(h, A, mu_s, mu2) for h in Hv])

    popt, pcov = curve_fit(model, H, PAPER_ANGLES, p0=[0.48, 0.382, 0.643], epsfcn=1e-12, ftol=1e-15,
                           xtol=1e-15, gtol=1e-15)
    for j, k in enumerate(("A", "mu_s", "mu2")):
        assert res.parameters[k] == pytest.approx(popt[j], rel=1e-6), k
        assert res.standard_errors[k] == pytest.approx(math.sqrt(pcov[j, j]), rel=1e-3), k
    r = PAPER_ANGLES - model(H, *popt)
    assert res.residual_std == pytest.approx(math.sqrt(r @ r / 3), rel=1e-6)
    assert res.dof == 3


# -- data files and their errors -------------------------------------------------------------
GOOD = """# H_stop of glass beads
# columns: angle (deg), thickness (d)

theta_deg, hstop_over_d, note
22.5, 11.7, first   # inline comment
24.0,5.16,x
 25.5 , 2.88 , y
27,1.73,z
"""


def test_read_csv_with_comments_blank_lines_extra_columns(tmp_path: Path) -> None:
    f = tmp_path / "d.csv"
    f.write_text("\ufeff" + GOOD, encoding="utf-8")  # with a BOM
    d = read_hstop_csv(f)
    np.testing.assert_array_equal(d.theta_deg, [22.5, 24.0, 25.5, 27.0])
    np.testing.assert_array_equal(d.hstop_over_d, [11.7, 5.16, 2.88, 1.73])
    np.testing.assert_array_equal(d.lines, [5, 6, 7, 8])
    assert len(read_hstop_csv(io.StringIO(GOOD))) == 4


BAD = [
    ("theta,hstop_over_d\n24,5\n", 1, "theta_deg"),
    ("theta_deg\n24\n", 1, "hstop_over_d"),
    ("# only a comment\n\n", None, "no header"),
    ("theta_deg,hstop_over_d\n", None, "no data rows"),
    ("theta_deg,hstop_over_d\n24,5\n25,abc\n", 3, "'abc' is not a number"),
    ("theta_deg,hstop_over_d\n24,5\n25,nan\n", 3, "not finite"),
    ("theta_deg,hstop_over_d\n24,5\n25,inf\n", 3, "not finite"),
    ("theta_deg,hstop_over_d\n24,5\n# c\n25,-2\n", 4, "hstop_over_d = -2.0"),
    ("theta_deg,hstop_over_d\n24,0\n", 2, "hstop_over_d = 0.0"),
    ("theta_deg,hstop_over_d\n95,3\n", 2, "theta_deg = 95.0"),
    ("theta_deg,hstop_over_d\n24,5,7\n", 2, "expected 2 fields"),
    ("theta_deg,hstop_over_d\n24\n", 2, "expected 2 fields"),
    ("theta_deg,hstop_over_d\n24,\n", 2, "'' is not a number"),
    ("theta_deg,theta_deg,hstop_over_d\n24,24,3\n", 1, "twice"),
]


@pytest.mark.parametrize("text, line, fragment", BAD)
def test_malformed_csv_names_the_line(tmp_path: Path, text: str, line: int | None, fragment: str) -> None:
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(DataError) as info:
        read_hstop_csv(f)
    msg = str(info.value)
    assert fragment in msg and str(f) in msg
    assert info.value.line == line
    if line is not None:
        assert f"line {line}:" in msg
    assert isinstance(info.value, ValueError) and "\n" not in msg


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="cannot read"):
        read_hstop_csv(tmp_path / "missing.csv")
    f = tmp_path / "bin.csv"
    f.write_bytes(b"\xff\xfe\x00theta")
    with pytest.raises(DataError, match="UTF-8"):
        read_hstop_csv(f)


def test_fewer_points_than_parameters(tmp_path: Path) -> None:
    f = tmp_path / "few.csv"
    f.write_text("theta_deg,hstop_over_d\n23,6\n25,3\n28,1\n")
    with pytest.raises(DataError, match=r"line 4: 3 data point\(s\) \(lines 2-4\), need at least 4 to fit 3"):
        calibrate(f, fit=["A", "mu_s", "mu2"])
    assert calibrate(f, fit=["A"]).dof == 2
    assert calibrate(f, fit=["A", "mu_s", "mu2"], sigma=0.1).dof == 0  # known sigma: n = p is enough


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(fit=["A", "mu2"], rheology="linear"), "mu2 does not enter"),
    (dict(fit=["B"]), "fit = 'B'"),
    (dict(fit=[]), "fit is empty"),
    (dict(fit=["A", "A"]), "twice"),
    (dict(surface="neumann", base="neumann"), "neutral"),
    (dict(space="logH"), "space"),
    (dict(sigma=-1.0), "sigma"),
    (dict(rheology="local"), "rheology"),
    (dict(material="glass"), "material"),
])
def test_bad_arguments(kwargs: dict, fragment: str) -> None:
    th, H = synthetic(0.1, 1)
    with pytest.raises(ValueError, match=fragment):
        calibrate(hstop_data(th, H), **kwargs)


def test_unidentifiable_parameters() -> None:
    th = np.array([24.0, 24.3, 23.8, 24.1])
    with pytest.raises(ValueError, match="cannot constrain"):
        calibrate(hstop_data(th, np.full(4, 3.0)), fit=["A", "mu_s", "mu2"])


def test_h_space_fixed_mu_s_above_a_data_angle(tmp_path: Path) -> None:
    f = tmp_path / "d.csv"
    f.write_text("theta_deg,hstop_over_d\n24,5\n20,30\n27,2\n")
    with pytest.raises(DataError, match="line 3: theta_deg = 20.0 is at or below theta_1"):
        calibrate(f, fit=["A"], space="H")
    assert calibrate(f, fit=["A"], space="theta").success  # theta-space needs no such constraint


def test_model_curve_limits_and_plot() -> None:
    res = calibrate(hstop_data(*synthetic(0.1, 3)[::-1][::-1]), fit=["A"])
    assert res.hstop(M.theta1_deg - 1.0) == math.inf and res.hstop(M.theta2_deg + 1.0) == 0.0
    assert res.hstop(24.0) == pytest.approx(hstop_eq11(24.0, res.parameters["A"], M.mu_s, M.mu2), rel=1e-13)
    from ngf_spectral.plotting.calibration_figure import plot_calibration

    fig = plot_calibration(res)
    assert len(fig.axes) == 2 and fig.axes[0].get_yscale() == "log"
    with pytest.raises(ValueError):
        plot_calibration("not a result")  # type: ignore[arg-type]


def test_report_export() -> None:
    th, H = synthetic(0.1, 4)
    res = calibrate(hstop_data(th, H), fit=["A", "mu_s"])
    d = to_dict(res)
    json.dumps(d, allow_nan=False)
    assert d["kind"] == "CalibrationResult" and d["version"] and d["A"] == res.parameters["A"]
    assert d["A_se"] == res.standard_errors["A"] and d["parameters"]["fitted"] == ["A", "mu_s"]
    buf = io.StringIO()
    to_csv(res, buf)
    arr = np.genfromtxt(io.StringIO(buf.getvalue()), delimiter=",", names=True)
    np.testing.assert_array_equal(arr["theta_deg"], th)
    np.testing.assert_allclose(arr["residual"], res.residuals, rtol=1e-15)
    np.testing.assert_allclose(arr["theta_fit_deg"], th + res.residuals, atol=1e-12)
    assert isinstance(res, CalibrationResult) and res.N == 0


# -- the command line ---------------------------------------------------------------------
def test_cli_calibrate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    th, H = synthetic(0.2, 2015)
    f = tmp_path / "data.csv"
    f.write_text("theta_deg,hstop_over_d\n" + "".join(f"{float(t)!r},{float(h)!r}\n" for t, h in zip(th, H, strict=True)))
    out_csv, rep, png = tmp_path / "fit.csv", tmp_path / "fit.json", tmp_path / "fit.png"
    assert main(["calibrate", str(f), "--fit", "A", "--json", "--csv", str(out_csv), "--report", str(rep),
                 "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    ref = calibrate(f, fit=["A"])
    assert d["A"] == pytest.approx(ref.parameters["A"], rel=1e-12)
    assert json.loads(rep.read_text())["A_se"] == pytest.approx(ref.standard_errors["A"], rel=1e-12)
    assert out_csv.read_text().count("\n") > len(th) and png.stat().st_size > 1000
    assert main(["calibrate", str(f)]) == 0
    assert "A     = 0.4" in capsys.readouterr().out


def test_cli_calibrate_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.csv"
    f.write_text("theta_deg,hstop_over_d\n24,5\n25,x\n")
    assert main(["calibrate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and err.count("\n") == 1
    assert main(["calibrate", str(tmp_path / "nope.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err


# -- Robin BCs: no eigen-solves, honest success -------------------------------------------------
@pytest.mark.parametrize("bcs", [(NEUMANN, RobinBC(0.7)), (RobinBC(0.5), RobinBC(0.2)), (NEUMANN, RobinBC(1e6))])
def test_robin_h_model_jacobian_matches_finite_differences(bcs) -> None:
    p0 = np.array([0.55, 0.39, 0.62])
    th = np.array([22.0, 25.0, 29.0])
    def model(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        return _hstop_model(th, make_rheology("jop", M.replace(A=p[0], mu_s=p[1], mu2=p[2])), FITTABLE, *bcs)

    _, J, N = model(p0)
    assert N == 0
    for j in range(3):
        h = 1e-6 * p0[j]
        e = np.zeros(3)
        e[j] = h
        fd = (model(p0 + e)[0] - model(p0 - e)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-9)


def _robin_data(A: float, ell: float, noise: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    th = np.array([22.5, 23.5, 24.5, 26.0, 28.0, 30.0, 31.0])
    true = M.replace(A=A)
    H = np.array([hstop_robin_mp(true.delta_mu * (math.tan(math.radians(t)) - M.mu_s)
                                 / (M.mu2 - math.tan(math.radians(t))) / A**2, math.inf, ell) for t in th])
    return th, H * np.exp(np.random.default_rng(seed).normal(0.0, noise, th.size))


def test_issue_large_robin_length_h_space_fit_moves() -> None:
    """robin:1e6 base, H-space, good synthetic data (5% noise): the fit leaves its start (it stayed
    there with residual std 13 while reporting success) and recovers A within 3 standard errors."""
    th, H = _robin_data(0.6, 1e6, 0.05, seed=11)
    assert np.all(H < 1e-5)  # H_stop ~ 1/(ell a): far below ell, where the eigen route failed
    res = calibrate(hstop_data(th, H), base="robin:1e6", space="H")
    assert res.success, res.message
    assert res.parameters["A"] != M.A
    assert abs(res.parameters["A"] - 0.6) < 3 * res.standard_errors["A"]
    assert res.residual_std == pytest.approx(0.05, rel=0.6)
    assert res.N == 0 and res.error_estimate < 1e-15


def test_wrong_model_is_not_success() -> None:
    """Eq. 11-shaped data fitted with a robin:1e6 base: the optimiser converges, but with the known
    5% error the misfit is chi^2-implausible, so success is False and message says why."""
    th = np.array([22.5, 23.5, 24.5, 26.0, 28.0, 30.0])
    H = hstop_true(th, M.replace(A=0.6), "neumann", "dirichlet")
    res = calibrate(hstop_data(th, H), base="robin:1e6", space="H", sigma=0.05)
    assert not res.success
    assert "not sensible" in res.message and "chi^2" in res.message


def test_success_is_not_taken_from_a_stuck_optimiser(monkeypatch: pytest.MonkeyPatch) -> None:
    """A wrong analytic Jacobian (sign flipped) stalls the optimiser at its start with an xtol
    'success'; the optimality check by differences catches it."""
    import ngf_spectral.analysis.calibrate as cal

    true_model = cal._hstop_model

    def flipped(*args, **kwargs):
        v, g, n = true_model(*args, **kwargs)
        return v, -g, n

    monkeypatch.setattr(cal, "_hstop_model", flipped)
    th, H = _robin_data(0.6, 1.0, 0.02, seed=3)
    res = calibrate(hstop_data(th, H), base="robin:1", space="H")
    assert not res.success
    assert "orthogonal" in res.message


def test_equal_thicknesses_are_solved_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """1e4 rows at 5 distinct H (theta-space, Robin ends): lambda_1 is computed for 5 values."""
    import ngf_spectral.solvers.static_layer as cal  # the one lambda_1 (calibration and Incline.theta_stop)

    sizes: list[int] = []
    real = cal.static_eigenvalues

    def counting(H, *args, **kwargs):
        sizes.append(int(np.size(H)))
        return real(H, *args, **kwargs)

    monkeypatch.setattr(cal, "static_eigenvalues", counting)
    Hs = np.array([2.0, 4.0, 6.0, 8.0, 12.0])
    H = np.tile(Hs, 2000)
    th = np.asarray(theta_stop(H, M, base="robin:1")) + np.random.default_rng(5).normal(0, 0.1, H.size)
    sizes.clear()
    res = calibrate(hstop_data(th, H), base="robin:1")
    assert sizes == [5]
    assert res.success and abs(res.parameters["A"] - M.A) < 3 * res.standard_errors["A"]


def test_scattered_data_is_not_success() -> None:
    """Without a known sigma, a residual std above MAX_RESIDUAL_STD (ln 2 in ln H) is not a success."""
    th = np.array([22.5, 23.5, 24.5, 26.0, 28.0, 30.0, 31.0])
    H = hstop_true(th, M, "neumann", "dirichlet") * np.exp(np.array([1.5, -1.5, 1.5, -1.5, 1.5, -1.5, 1.5]))
    res = calibrate(hstop_data(th, H), space="H")
    assert res.residual_std > MAX_RESIDUAL_STD["H"]
    assert not res.success and "residual std" in res.message
    good = calibrate(hstop_data(th, hstop_true(th, M, "neumann", "dirichlet") * 1.01), space="H")
    assert good.success and "not sensible" not in good.message


def test_unidentifiable_pair_is_a_failure_with_the_identified_combination() -> None:
    """calibrate --rheology PowerLaw --fit A c returned A = 0.341 +- 2.4e9, success true: only
    A c^((1/n - 1)/2) enters H_stop (H_stop ~ A/sqrt(c (mu - mu_s)^(1/n)) ... with k = c)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from user_rheology import PowerLawRheology

    from ngf_spectral.analysis.calibrate import theta_stop

    H = np.array([3.0, 4.0, 6.0, 8.0, 12.0, 20.0])
    res = calibrate({"theta_deg": theta_stop(H, M), "hstop_over_d": H}, rheology=PowerLawRheology(M, n=0.5),
                    fit=["A", "c"])
    assert not res.success and "not identifiable" in res.message
    n = 0.5
    assert f"A * c^({(1 / n - 1) / 2:g})" in res.message


def test_table_and_pair_inputs_fit_the_same() -> None:
    class Frame:  # duck-typed DataFrame: columns and [name] with to_numpy()
        def __init__(self, cols):
            self._c = cols
            self.columns = list(cols)

        def __getitem__(self, k):
            class Col:
                def __init__(self, v):
                    self.v = v

                def to_numpy(self):
                    return np.asarray(self.v)
            return Col(self._c[k])

    th, H = synthetic(sigma=0.0, seed=1)
    a = calibrate(hstop_data(th, H), fit=["A"])
    b = calibrate(Frame({"theta": th, "H": H}), fit=["A"])
    c = calibrate((th, H), fit=["A"])
    assert a.parameters == b.parameters == c.parameters


def test_implausible_amplitude_is_flagged() -> None:
    th, H = synthetic(sigma=0.0, seed=1)
    res = calibrate(hstop_data(th, H * 20.0), fit=["A"])  # 20x thicker deposits: A ~ 10
    assert not res.success and "plausible range" in res.message


def test_theta_stop_of_a_non_monotone_source_is_the_lowest_flowing_angle() -> None:
    """The default source_inverse bisected the whole range and picked an arbitrary crossing of a
    non-monotone source; the physical root is the lowest angle at which the layer flows.
    Reference: the first crossing on a dense grid (2e5 points) of the source itself."""
    import warnings

    from ngf_spectral.analysis.calibrate import theta_stop_of
    from ngf_spectral.model.rheology import JopRheology, Rheology

    class Bumpy(JopRheology):
        name = "bumpy"

        def source(self, mu):
            m = np.asarray(mu, dtype=float)
            base = np.asarray(super().source(m))
            return base - 0.6 * np.exp(-(((m - 0.45) / 0.02) ** 2)) * np.maximum(base, 0)

        def source_inverse(self, s):
            return Rheology.source_inverse(self, s)

    r = Bumpy(M)
    H = np.array([3.0, 5.0, 10.0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        th = theta_stop_of(r, H)
    assert any("not increasing" in str(w.message) for w in caught)
    mus = np.linspace(r.mu_min + 1e-12, r.mu_max - 1e-12, 200001)
    S = np.asarray(r.source(mus))
    for h, t in zip(H, th, strict=True):
        s = M.A**2 * (math.pi / (2 * h)) ** 2
        first = mus[np.argmax(S >= s)]
        assert abs(math.tan(math.radians(t)) - first) <= 2 * (mus[1] - mus[0])


def test_per_point_sigma_is_curve_fits_weighting() -> None:
    """Per-point sigma weights each residual by 1/sigma_i (absolute, like curve_fit's
    absolute_sigma=True): against scipy's curve_fit on the same model (theta_stop in closed form)."""
    from scipy.optimize import curve_fit

    from ngf_spectral.analysis.calibrate import theta_stop

    th, H = synthetic(sigma=0.3, seed=7)
    sig = np.linspace(0.1, 0.6, th.size)
    res = calibrate(hstop_data(th, H), fit=["A"], sigma=sig)

    def model(h, A):
        return theta_stop(h, M.replace(A=float(A)))

    p, cov = curve_fit(model, H, th, p0=[0.5], sigma=sig, absolute_sigma=True, epsfcn=1e-12)
    assert abs(res.parameters["A"] - p[0]) <= 1e-7 * p[0]
    assert abs(res.standard_errors["A"] - math.sqrt(cov[0, 0])) <= 1e-4 * math.sqrt(cov[0, 0])
    assert res.sigma == 1.0 and np.allclose(res.point_sigma, sig, rtol=1e-15, atol=0)
    with pytest.raises(ValueError, match="sigma has 2 values"):
        calibrate(hstop_data(th, H), fit=["A"], sigma=[0.1, 0.2])
