"""Records of the well-posedness results recompute: ``recompute(to_record(x))`` is ``x`` again.

``WellPosedness``, ``DispersionMap``, ``WellPosedWindow`` and ``LocalCriterion`` record their
rheology (name, material with its amplitude as ``material_A``, own constants) and the model's
``I``, ``A``, ``t0``, ``tol``: read back from JSON, the record alone gives the same result
(value equality: the closed forms are deterministic), for a built-in law, Barker & Gray's
regularised law (a class with a constant) and a user's law defined here.  That the record drives
the answer is checked by editing a constant (the answer moves, to exactly what that edited law
gives when asked directly).  The CLI's ``wellposed`` record recomputes too, one result per I.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from user_rheology import PowerLawRheology

from ngf_spectral import GLASS_BEADS, make_rheology
from ngf_spectral.analysis.wellposedness import WellPosedness, dispersion_map, well_posedness
from ngf_spectral.cli.main import main
from ngf_spectral.io.export import to_json
from ngf_spectral.io.recompute import headline, recompute
from ngf_spectral.model.barker_gray import RegularisedRheology
from ngf_spectral.model.wellposedness import local_criterion, well_posed_window
from ngf_spectral.results import values_equal


class DifferentiablePowerLaw(PowerLawRheology):
    """The tests' power law with the derivative the well-posedness criterion needs."""

    name = "power_law_d"

    def I_loc_derivative(self, mu):  # type: ignore[no-untyped-def]
        m = self._check_mu(mu)
        out = ((m - self.material.mu_s) / self.c) ** (1.0 / self.n - 1.0) / (self.n * self.c)
        return float(out) if out.ndim == 0 else out


LAWS = {
    "jop": lambda: make_rheology("jop", GLASS_BEADS),
    "regularised": lambda: RegularisedRheology(GLASS_BEADS.replace(mu_s=0.39), alpha=1.7),
    "user": lambda: DifferentiablePowerLaw(GLASS_BEADS.replace(A=0.6), c=2.0, n=0.5),
}

QUESTIONS = {
    "ngf": lambda rh: well_posedness(rh, 0.005, tol=1e-8),
    "local": lambda rh: well_posedness(rh, 0.005, A=0.0),
    "relaxing": lambda rh: well_posedness(rh, 0.05, A=0.3, t0=2.0),
    "map": lambda rh: dispersion_map(rh, 0.01, [0.05, 0.5, 5.0], np.linspace(0.0, 3.0, 7), A=0.4, t0=0.5),
    "window": lambda rh: well_posed_window(rh),
    "criterion": lambda rh: local_criterion(rh, [1e-3, 0.05, 1.0]),
}


def _round_trip(result: object) -> dict:
    return json.loads(to_json(result))


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("question", list(QUESTIONS))
def test_the_record_recomputes_to_the_same_result(law: str, question: str) -> None:
    result = QUESTIONS[question](LAWS[law]())
    rec = _round_trip(result)
    again = recompute(rec)
    assert values_equal(again, result)
    assert np.array_equal(np.asarray(headline(again)), np.asarray(headline(rec)), equal_nan=True)


@pytest.mark.parametrize(("law", "key", "value"), [("jop", "mu_s", 0.37), ("regularised", "alpha", 1.9),
                                                   ("user", "c", 1.5)])
def test_an_edited_constant_changes_the_answer(law: str, key: str, value: float) -> None:
    """The edited record gives what the edited law gives asked directly, not the original."""
    rh = LAWS[law]()
    result = well_posedness(rh, 0.005)
    rec = _round_trip(result)
    edited = copy.deepcopy(rec)
    own = edited["parameters"].get("rheology_parameters")
    if key in (own or {}):
        own[key] = value
        changed = type(rh)(rh.material, **{**rh.parameters(), key: value})
    else:
        edited["parameters"][key] = value
        changed = type(rh)(rh.material.replace(**{key: value}), **rh.parameters()) if rh.parameters() else \
            make_rheology(rh.name, rh.material.replace(**{key: value}))
    again = recompute(edited)
    assert again.sup_growth_rate != result.sup_growth_rate
    assert values_equal(again, well_posedness(changed, 0.005))


def test_the_model_settings_are_read_from_the_record() -> None:
    """A, t0 and I of the record, not the material's A: editing each moves the answer."""
    result = well_posedness(LAWS["jop"](), 0.005, A=0.2)
    rec = _round_trip(result)
    assert rec["parameters"]["A"] == 0.2 and rec["parameters"]["material_A"] == GLASS_BEADS.A
    for key, value in (("A", 0.3), ("t0", 1.0), ("I", 0.004), ("material_A", 0.3)):
        edited = copy.deepcopy(rec)
        edited["parameters"][key] = value
        again = recompute(edited)
        settings = {"A": 0.2, "t0": 0.0, "I": 0.005, **{key: value}}
        if key == "material_A":  # the material's amplitude does not enter when A is given
            assert values_equal(again, well_posedness(make_rheology("jop", GLASS_BEADS.replace(A=0.3)), 0.005, A=0.2))
            continue
        assert again.sup_growth_rate != result.sup_growth_rate
        assert values_equal(again, well_posedness(LAWS["jop"](), settings["I"], A=settings["A"], t0=settings["t0"]))


@pytest.mark.parametrize("argv", [
    ["--I", "0.005", "0.1", "2"],
    ["--I", "0.005", "0.1", "--A", "0"],
    ["--I", "0.005", "--A", "0.2", "--t0", "1"],
    ["--I", "0.005", "0.02", "--rheology", "regularised", "--rheology-param", "alpha=1.7", "--A", "0"],
    ["--I", "0.005", "--rheology", "test_wellposedness_records:DifferentiablePowerLaw", "--rheology-param", "c=2",
     "--rheology-param", "n=0.5"],
])
def test_the_cli_record_recomputes_row_by_row(capsys, argv: list[str]) -> None:
    assert main(["wellposed", *argv, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    again = recompute(rec)
    assert [w.I for w in again] == rec["profiles"]["I"]
    assert np.array_equal(np.asarray(headline(again)), headline(rec))
    for w, C, k in zip(again, rec["profiles"]["C"], rec["profiles"]["k_at_sup"], strict=True):
        assert w.C == C and w.k_at_sup == float(k)


def test_a_result_without_its_rheology_is_refused_by_name() -> None:
    built = well_posedness(LAWS["jop"](), 0.1)
    bare = WellPosedness(**{f: getattr(built, f) for f in ("rheology_name", "I", "mu", "nu", "C", "well_posed_local",
                                                           "hadamard_rate", "short_wave_limit", "bounded",
                                                           "sup_growth_rate", "k_at_sup", "phi_at_sup_deg",
                                                           "long_wave_rate", "peak_growth_rate", "k_at_peak",
                                                           "nonlocal_bound", "A", "t0")},
                         N=built.N, converged=True, message="by hand", error_estimate=0.0)
    with pytest.raises(ValueError, match="material_A"):
        recompute(_round_trip(bare))
