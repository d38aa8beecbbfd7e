"""Records that recompute, beyond flows and H_stop: spectra, stability tables and the wave results.

``recompute(record)`` must give back the very result the record was made of (value equality:
every solve is deterministic, so the same question gives the same bits), for a built-in law
and for a user's (tests/user_rheology.py), read back from JSON, with no ``parameters=``
added.  That the record is what drives the recomputation -- not something cached -- is
checked by editing a recorded input (``t0``, a user's constant) and getting a different
answer.  The CLI's ``growth`` and ``waves`` records hold the same keys and recompute too.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from user_rheology import PowerLawRheology

from ngf_spectral import GLASS_BEADS, Incline, make_rheology
from ngf_spectral.analysis import surface_waves as aw
from ngf_spectral.analysis.stability import NoFlowingStateError, growth_spectrum, stability_exchange
from ngf_spectral.io.export import to_json, to_record
from ngf_spectral.io.recompute import headline, recompute
from ngf_spectral.solvers.eigen import spectrum

LAWS = {
    "jop": lambda: make_rheology("jop", GLASS_BEADS),
    "user": lambda: PowerLawRheology(GLASS_BEADS.replace(A=0.6), c=2.0, n=0.5),
}

THETA = 25.0


def _incline(name: str) -> Incline:
    # not the paper's setting, so that a record that dropped z_top or a BC would recompute wrong
    return Incline(LAWS[name](), z_top=0.25, base="robin:0.5")


def _hstop(inc: Incline) -> float:
    return float(inc.hstop(THETA).hstop_over_d)


def _round_trip(result: object) -> dict:
    return json.loads(to_json(result))


QUESTIONS = {
    "spectrum_static": lambda inc, hs: growth_spectrum(inc, THETA, 0.5 * hs, modes=2),
    "spectrum_flowing": lambda inc, hs: growth_spectrum(inc, THETA, 3.0 * hs, state="flowing", modes=2, kx=0.1,
                                                        tol=1e-9),
    "stability_table": lambda inc, hs: stability_exchange(inc, THETA, [0.5 * hs, 2.0 * hs, 4.0 * hs], tol=1e-9),
    "long_wave": lambda inc, hs: aw.long_wave(inc, THETA, 4.0 * hs, t0=2.0),
    "long_wave_local": lambda inc, hs: aw.long_wave(inc, THETA, 4.0 * hs, local=True),
    "dispersion": lambda inc, hs: aw.dispersion(inc, THETA, 4.0 * hs, [0.0, 0.01, 0.1], t0=0.5),
    "unstable_band": lambda inc, hs: aw.unstable_band(inc, THETA, 8.0 * hs, points=12),
}


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("question", list(QUESTIONS))
def test_record_recomputes_the_same_result(law: str, question: str) -> None:
    inc = _incline(law)
    result = QUESTIONS[question](inc, _hstop(inc))
    rec = _round_trip(result)
    p = rec["parameters"]
    assert p["z_top"] == 0.25 and p["base"] == "robin:0.5" and p["A"] == inc.material.A
    if law == "user":
        assert p["rheology_parameters"] == {"c": 2.0, "n": 0.5}
    again = recompute(rec)
    assert type(again) is type(result)
    assert again == result  # every field, arrays and eigenfunctions included
    np.testing.assert_array_equal(np.asarray(headline(again), float), np.asarray(headline(rec), float))


def test_wave_threshold_record_recomputes() -> None:
    """A short scan (few points, low H_max) of the user's law: the record holds the scan's settings."""
    inc = _incline("user")
    res = aw.wave_threshold(inc, [THETA], H_max=6.0 * _hstop(inc), scan_points=5, t0=0.5)
    rec = _round_trip(res)
    assert rec["parameters"]["scan_points"] == 5 and rec["parameters"]["t0"] == 0.5
    assert recompute(rec) == res


def test_the_record_drives_the_recomputation() -> None:
    """Change t0 (the inertial problem depends on it) or the user's constant c in a record: the
    answer changes, so the recorded inputs are the ones used."""
    inc = _incline("user")
    hs = _hstop(inc)
    rec = _round_trip(aw.long_wave(inc, THETA, 4.0 * hs, t0=2.0))
    slower = copy.deepcopy(rec)
    slower["parameters"]["t0"] = 5.0
    assert recompute(slower).c2 != pytest.approx(rec["c2"], rel=1e-6)
    assert recompute(slower).c2 == aw.long_wave(inc, THETA, 4.0 * hs, t0=5.0).c2
    spec = _round_trip(growth_spectrum(inc, THETA, 3.0 * hs, state="flowing", modes=1))
    other = copy.deepcopy(spec)
    other["parameters"]["rheology_parameters"]["c"] = 3.0
    assert recompute(other).leading != pytest.approx(spec["growth_rates"][0], rel=1e-6)


def test_incline_and_loose_arguments_give_the_same_answer() -> None:
    """The Incline form and the keyword bundle it replaces are one question (bit for bit)."""
    rh = make_rheology("jop", GLASS_BEADS)
    inc = Incline(rh, z_top=0.0, surface="robin:0.5")
    loose = {"z_top": 0.0, "surface": "robin:0.5"}
    assert aw.long_wave(inc, THETA, 20.0).c2 == aw.long_wave(rh, THETA, 20.0, **loose).c2
    a = aw.dispersion(inc, THETA, 20.0, [0.05])
    b = aw.dispersion(rh, THETA, 20.0, [0.05], **loose)
    assert np.array_equal(a.growth_rate, b.growth_rate) and a.incline == b.incline == inc
    s = growth_spectrum(inc, THETA, 5.0, modes=2)
    np.testing.assert_array_equal(s.growth_rates, spectrum(inc.problem(THETA, 5.0), modes=2).growth_rates)
    with pytest.raises(ValueError, match="conflicts with the Incline"):
        aw.long_wave(inc, THETA, 20.0, z_top=0.5 + 0.25)


def test_unrecomputable_records_are_refused() -> None:
    """A spectrum of a bare problem, a dispersion on a base state given by hand: no incline recorded."""
    inc = _incline("jop")
    with pytest.raises(ValueError, match="bare problem"):
        recompute(to_record(spectrum(inc.problem(THETA, 1.0), modes=1)))
    wb = aw.wave_base(inc, THETA, 20.0)
    with pytest.raises(ValueError, match="does not describe an incline"):
        recompute(to_record(aw.dispersion(None, THETA, 20.0, [0.05], wave_base_state=wb)))
    with pytest.raises(NoFlowingStateError, match=r"H_over_d = 1 is not above H_stop"):
        growth_spectrum(inc, THETA, 1.0, state="flowing")


@pytest.mark.parametrize("argv", [
    ["growth", "--theta", "24", "--H", "5", "--modes", "2", "--state", "flowing"],
    ["growth", "--theta", "24", "--H", "2", "--modes", "2", "--kx", "0.3"],
    ["waves", "--theta", "25", "--H", "20", "--long-wave", "--t0", "2"],
    ["waves", "--theta", "25", "--H", "20", "--k", "0.01", "0.05", "--z-top", "0"],
    ["waves", "--newtonian", "--theta", "5", "30"],
])
def test_cli_records_recompute(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI's JSON holds the question (the incline, angle, thickness, t0, state, modes, kx, tol):
    recomputed, it gives the record's table to the last bit."""
    from ngf_spectral.cli.main import main

    assert main([*argv, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    np.testing.assert_array_equal(np.asarray(headline(recompute(rec)), float), headline(rec))
