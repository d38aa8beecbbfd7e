"""Records that recompute: ``recompute(to_record(result))`` gives the result's headline number again.

For every built-in rheology and for a user's rheology (tests/user_rheology.py) the record
alone -- no ``parameters=`` added -- holds the material, the rheology and its constants,
the BCs, z_top and tol; read back from JSON and recomputed it gives the same Fr (the
solve is deterministic, so to 1e-13).  A user's rheology whose constants the record
cannot hold is refused, with a message saying what to add, and never rebuilt with its
defaults.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from user_rheology import PowerLawRheology, hstop_closed_form

from ngf_spectral import (
    GLASS_BEADS,
    Incline,
    Material,
    Rheology,
    froude_curve,
    make_rheology,
    solve_incline,
)
from ngf_spectral.io.export import rheology_from_record, to_json, to_record
from ngf_spectral.io.recompute import headline, recompute
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

M = GLASS_BEADS


class NoParametersRheology(PowerLawRheology):
    """The power law, written without ``parameters()``: its constants are invisible to a record."""

    name = "power_law_no_params"

    def parameters(self) -> dict[str, float]:
        return Rheology.parameters(self)


CASES = {
    "jop": lambda: make_rheology("jop", M),
    "linear": lambda: make_rheology("linear", M),
    "consistent_beta": lambda: make_rheology("consistent", M, beta=0.2),
    "consistent_B": lambda: make_rheology("consistent", M, B=2.17),
    "weakening": lambda: VelocityWeakeningRheology(M, delta_mu=0.02),
    "user": lambda: PowerLawRheology(M.replace(A=0.6), c=2.0, n=0.5),
}


def _json_record(result: object) -> dict:
    return json.loads(to_json(result))


@pytest.mark.parametrize("name", list(CASES))
def test_flow_record_recomputes(name: str) -> None:
    rh = CASES[name]()
    flow = solve_incline(Incline(rh, z_top=0.25, base="robin:0.5"), 25.0, 30.0, tol=1e-9)
    rec = _json_record(flow)
    p = rec["parameters"]
    assert p["tol"] == 1e-9 and p["z_top"] == 0.25 and p["base"] == "robin:0.5" and p["A"] == rh.material.A
    again = recompute(rec)
    assert again.flowing == flow.flowing and flow.flowing
    assert headline(again) == pytest.approx(headline(rec), rel=1e-13, abs=0)
    assert again.incline == flow.incline


def test_user_rheology_constants_are_recorded_not_defaults() -> None:
    """c = 2 (not the class default 0.9) in the record, and H_stop back from it is the closed form at c = 2."""
    rh = PowerLawRheology(M, c=2.0, n=0.5)
    rec = _json_record(Incline(rh).hstop(24.0))
    assert rec["parameters"]["rheology_parameters"] == {"c": 2.0, "n": 0.5}
    h = recompute(rec).hstop_over_d
    assert h == pytest.approx(hstop_closed_form(M, 2.0, 0.5, 24.0), rel=1e-14)
    assert h != pytest.approx(hstop_closed_form(M, 0.9, 0.5, 24.0), rel=1e-3)


def test_uncapturable_rheology_is_refused_with_what_to_add() -> None:
    flow = solve_incline(NoParametersRheology(M, c=2.0), 24.0, 30.0)
    with pytest.raises(ValueError, match=r"parameters\(\) returning them .*'c': self.c"):
        to_record(flow)
    # given its constants (the CLI's --rheology-param), it is recorded with them and recomputes
    inc = Incline(NoParametersRheology(M, c=2.0), constants={"c": 2.0})
    rec = _json_record(solve_incline(inc, 24.0, 30.0))
    assert rec["parameters"]["rheology_parameters"] == {"c": 2.0}
    assert recompute(rec).Fr == pytest.approx(rec["Fr"], rel=1e-13)
    with pytest.raises(ValueError, match="differs in c=2.0"):
        Incline(NoParametersRheology(M, c=2.0), constants={"c": 3.0})


def test_record_without_constants_is_refused() -> None:
    rec = to_record(Incline(PowerLawRheology(M, c=2.0)).hstop(24.0))
    del rec["parameters"]["rheology_parameters"]
    with pytest.raises(ValueError, match="not its constants"):
        rheology_from_record(rec)


def test_hstop_array_and_froude_records_recompute() -> None:
    """An array of H_stop (columns) and a Froude curve (R column, beta, tol) come back equal."""
    th = np.array([20.0, 24.0, 28.0])
    rec = _json_record(Incline(make_rheology("jop", M), base="robin:1").hstop(th))
    back = recompute(rec).hstop_over_d
    assert back[0] == math.inf and np.array_equal(back, headline(rec))
    fc = froude_curve([1.5, 4.0], beta=0.2, tol=1e-11)
    again = recompute(_json_record(fc))
    np.testing.assert_allclose(again.Fr, fc.Fr, rtol=1e-13)
    assert again.tol == 1e-11 and again.beta == 0.2


def test_record_from_another_material_is_not_mixed_up() -> None:
    m2 = Material(mu_s=0.3, mu2=0.6, b=0.5, A=0.7, phi=0.55, rho_s=2500.0, d=1e-3)
    flow = solve_incline(make_rheology("jop", m2), 25.0, 40.0)
    assert recompute(_json_record(flow)).incline.material == m2


def test_cli_records_the_constants_it_was_given(capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """``--rheology-param c=2`` of a class without parameters(): the CLI's record holds c = 2 and
    recomputes H_stop at c = 2 (the closed form), not at the class default c = 0.9."""
    from pathlib import Path

    from ngf_spectral.cli.main import main

    monkeypatch.chdir(Path(__file__).parent)
    argv = ["incline", "--theta", "24", "--H", "10", "--rheology", "test_recompute:NoParametersRheology",
            "--rheology-param", "c=2", "--json"]
    assert main(argv) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["parameters"]["rheology_parameters"] == {"c": 2.0}
    h = recompute(rec).hstop_over_d
    assert h == rec["hstop_over_d"] == pytest.approx(hstop_closed_form(M, 2.0, 0.5, 24.0), rel=1e-14)
    assert main(["hstop", "--theta", "24", "--rheology", "test_recompute:NoParametersRheology",
                 "--rheology-param", "c=2", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert recompute(rec).hstop_over_d[0] == rec["profiles"]["hstop_over_d"][0] == pytest.approx(h, rel=1e-15)
