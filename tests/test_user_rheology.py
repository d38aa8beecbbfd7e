"""A user's own Rheology subclass (tests/user_rheology.py, outside the package) goes
through every public entry point that accepts a rheology, and agrees with
independent references: Eq. 11 and Eq. 10 in closed form for the power law, the
linear rheology (the power law with n = 1, c = b), and the universal Froude
function (Eq. 18 solved by the scaled solver, a different discretisation).
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from user_rheology import PowerLawRheology, hstop_closed_form

from ngf_spectral import (
    GLASS_BEADS,
    LinearRheology,
    froude_curve,
    hstop_general,
    incline_curve,
    incline_problem,
    solve_incline,
    spectrum,
)
from ngf_spectral.analysis.asymptotics import beta_eff, onset_slope_jop
from ngf_spectral.analysis.stability import stability_exchange
from ngf_spectral.model.rheology import BETA_GLASS_BEADS, resolve_rheology

M = GLASS_BEADS
PL = PowerLawRheology(M, c=0.9, n=0.5)


@pytest.mark.parametrize("theta", [22.0, 26.0, 35.0, 50.0])
def test_hstop_is_eq11_in_closed_form(theta: float) -> None:
    ref = hstop_closed_form(M, 0.9, 0.5, theta)
    assert PL.hstop(theta) == pytest.approx(ref, rel=1e-14)
    assert hstop_general(incline_problem(PL, theta, 1.0)) == pytest.approx(ref, rel=1e-12)
    assert solve_incline(PL, theta, 0.5 * ref).flowing is False


def test_static_growth_rate_is_eq10() -> None:
    theta, H = 26.0, 3.0
    mu = math.tan(math.radians(theta))
    sigma = float(PL.source(mu)) - (0.5 * math.pi * M.A / H) ** 2        # k I_loc - A^2 pi^2 / (4 H^2), 1/t0
    assert spectrum(incline_problem(PL, theta, H), modes=1).leading == pytest.approx(sigma, rel=1e-12)
    # below theta_1 the user's continuation of the source makes rest stable
    assert spectrum(incline_problem(PL, 19.0, H), modes=1).leading < 0


@pytest.mark.parametrize("z_top", [0.5, 0.0])
def test_n1_is_the_linear_rheology(z_top: float) -> None:
    linear_like = PowerLawRheology(M, c=M.b, n=1.0)
    a = solve_incline(linear_like, 26.0, 12.0, z_top=z_top)
    b = solve_incline(M, 26.0, 12.0, rheology="linear", z_top=z_top)
    assert a.Fr == pytest.approx(b.Fr, rel=1e-11)
    assert a.rheology == "power_law" and b.rheology == "linear"


def test_flow_is_the_universal_froude_function() -> None:
    # z_top = 0, paper BCs: Fr(theta, H) = (beta_eff/beta) Fr_Eq18(H/H_stop) for any rheology
    theta = 27.0
    hs = float(PL.hstop(theta))
    R = np.array([1.5, 4.0, 12.0])
    flows = incline_curve(PL, theta, R * hs, z_top=0.0, tol=1e-12)
    scale = beta_eff(PL, theta) / BETA_GLASS_BEADS
    ref = scale * froude_curve(R, tol=1e-12).Fr
    assert np.array([f.Fr for f in flows]) == pytest.approx(ref, rel=1e-9)


def test_stability_exchange_and_onset_slope() -> None:
    theta = 27.0
    hs = float(PL.hstop(theta))
    table = stability_exchange(PL, theta, np.array([0.8, 1.2]) * hs)
    assert table.static_growth_rate[0] < 0 < table.static_growth_rate[1]
    assert table.flowing_growth_rate[1] < 0
    slope = onset_slope_jop(PL, theta)            # any rheology, despite the historical name
    assert slope.hstop_over_d == pytest.approx(hs, rel=1e-12)
    # the onset slope against the continuation's finite difference just above H_stop
    eps = 1e-4
    f = solve_incline(PL, theta, (1 + eps) * hs, z_top=0.0, tol=1e-12)
    assert f.Fr / eps == pytest.approx(slope.slope_R, rel=1e-3)


def test_parameters_rebuild_and_pickle() -> None:
    assert PL.parameters() == {"c": 0.9, "n": 0.5}
    other = PL.with_parameters(n=0.7, A=0.6)
    assert isinstance(other, PowerLawRheology) and other.n == 0.7 and other.material.A == 0.6
    assert other.c == 0.9 and PL.n == 0.5
    with pytest.raises(ValueError, match="foo is not a parameter of the power_law rheology"):
        PL.with_parameters(foo=1.0)
    assert pickle.loads(pickle.dumps(PL)) == PL
    assert "c=0.9" in repr(PL)


def test_conflicting_material_and_rheology_is_an_error() -> None:
    with pytest.raises(ValueError, match="conflicts with rheology.material"):
        solve_incline(M.replace(A=0.9), 24.0, 20.0, rheology=PL)
    with pytest.raises(ValueError, match="carries its own parameters"):
        solve_incline(PL, 24.0, 20.0, beta=0.2)
    with pytest.raises(ValueError, match="applies only to the consistent rheology"):
        solve_incline(M, 24.0, 10.0, beta=-5.0)
    with pytest.raises(ValueError, match="applies only to the consistent rheology"):
        solve_incline(M, 24.0, 10.0, rheology="jop", B="x")  # type: ignore[arg-type]
    assert resolve_rheology(M, PL) is PL and resolve_rheology(PL) is PL
    assert resolve_rheology(M) == resolve_rheology(M, "jop")


def test_default_source_below_theta1_is_a_clear_error() -> None:
    class NoContinuation(PowerLawRheology):
        source = LinearRheology.__mro__[1].source  # the base default: k I_loc inside the flowing range

    rh = NoContinuation(M)
    assert rh.name == "nocontinuation"
    assert float(rh.source(0.5)) == pytest.approx(float(PL.source(0.5)), rel=1e-15)
    with pytest.raises(ValueError, match="override Rheology.source to analyse layers below theta_1"):
        rh.source(0.3)


def test_sweep_point_export_record_recomputes_the_result() -> None:
    from ngf_spectral.io.export import rheology_from_record, to_dict
    from ngf_spectral.io.sweep import SerialExecutor, incline_point, sweep

    rec = incline_point(26.0, 12.0, rheology=PL)
    again = rheology_from_record(rec)
    assert again == PL and type(again) is PowerLawRheology
    assert rec["Fr"] == solve_incline(again, 26.0, 12.0).Fr
    with pytest.raises(ValueError, match="carries its material"):
        incline_point(26.0, 12.0, rheology=PL, A=0.6)
    res = sweep(incline_point, [dict(theta_deg=26.0, H_over_d=h, rheology=PL) for h in (8.0, 12.0)],
                SerialExecutor())
    assert [o.result["Fr"] for o in res.outcomes] == [solve_incline(PL, 26.0, h).Fr for h in (8.0, 12.0)]
    flow_rec = to_dict(solve_incline(PL, 26.0, 12.0), parameters=PL)
    assert flow_rec["parameters"]["rheology_parameters"] == {"c": 0.9, "n": 0.5}


def test_cli_takes_a_user_rheology(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import json
    from pathlib import Path

    from ngf_spectral.cli import main

    monkeypatch.chdir(Path(__file__).parent)     # the module is found in the working directory
    argv = ["hstop", "--theta", "26", "--rheology", "user_rheology:PowerLawRheology",
            "--rheology-param", "n=0.5", "--rheology-param", "c=0.9", "--json"]
    assert main(argv) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["profiles"]["hstop_over_d"][0] == pytest.approx(hstop_closed_form(M, 0.9, 0.5, 26.0), rel=1e-14)
    assert rec["parameters"]["rheology_class"] == "user_rheology:PowerLawRheology"
    assert main(["hstop", "--theta", "26", "--rheology", "no_such_module:X"]) == 2
    assert "cannot import module 'no_such_module'" in capsys.readouterr().err
    assert main(["hstop", "--theta", "26", "--rheology", "user_rheology:PowerLawRheology",
                 "--rheology-param", "k=1"]) == 2
    assert "cannot build it with parameters" in capsys.readouterr().err


@pytest.mark.parametrize("space", ["theta", "H"])
def test_calibrate_fits_the_rheologys_own_parameters(space: str) -> None:
    """Synthetic H_stop data from the closed form (c = 0.7, n = 0.6) plus 0.1 deg noise:
    the fit of (c, n) recovers them within three standard errors, from a start elsewhere."""
    from ngf_spectral.analysis.calibrate import calibrate, hstop_data, theta_stop_of

    rng = np.random.default_rng(7)
    truth = PowerLawRheology(M, c=0.7, n=0.6)
    H = np.geomspace(1.5, 40.0, 14)
    theta = theta_stop_of(truth, H) + rng.normal(0.0, 0.1, H.size)
    # the inversion is Eq. 11 in closed form, solved for theta
    for t_i, h_i in zip(theta_stop_of(truth, H[:3]), H[:3], strict=True):
        assert hstop_closed_form(M, 0.7, 0.6, t_i) == pytest.approx(h_i, rel=1e-10)
    res = calibrate(hstop_data(theta, H), rheology=PowerLawRheology(M, c=0.9, n=0.5), fit=("c", "n"), space=space)
    assert res.success, res.message
    for k, true in (("c", 0.7), ("n", 0.6)):
        assert abs(res.parameters[k] - true) < 3 * res.standard_errors[k] + 1e-9
        assert 0 < res.standard_errors[k] < 0.5 * true
    assert isinstance(res.fitted_rheology, PowerLawRheology) and res.fitted_rheology.n == res.parameters["n"]
    assert res.hstop(30.0) == pytest.approx(
        hstop_closed_form(M, res.parameters["c"], res.parameters["n"], 30.0), rel=1e-12)
    with pytest.raises(ValueError, match="k is not a parameter of the power_law rheology"):
        calibrate(hstop_data(theta, H), rheology=PL, fit=("k",))


def test_figure_data_take_a_user_rheology() -> None:
    from ngf_spectral.analysis.hstop_curves import hstop_curves
    from ngf_spectral.analysis.phase_map import phase_map
    from ngf_spectral.analysis.profiles import profile_sets

    th = np.array([24.0, 27.0])
    hc = hstop_curves(theta_deg=th, robin_ells=(1.0,), rheology=PL)
    assert hc.eq11 == pytest.approx([hstop_closed_form(M, 0.9, 0.5, t) for t in th], rel=1e-14)
    ps = profile_sets(27.0, R=(1.5, 3.0), z_tops=(0.0,), samples=11, rheology=PL)[0]
    assert ps.Fr == pytest.approx([solve_incline(PL, 27.0, r * float(PL.hstop(27.0)), z_top=0.0).Fr
                                   for r in (1.5, 3.0)], rel=1e-10)
    pm = phase_map([24.0, 27.0], 4, H_max=60.0, rheology=PL)
    assert np.all(pm.Fr[1:] > 0) and pm.hstop == pytest.approx([float(PL.hstop(t)) for t in (24.0, 27.0)])
    with pytest.raises(ValueError, match="conflicts with rheology.material"):
        profile_sets(27.0, R=(1.5,), material=M.replace(A=0.6), rheology=PL)
