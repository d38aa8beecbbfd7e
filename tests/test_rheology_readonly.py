"""A rheology is read-only once built: a constant of a result's rheology cannot be changed after the fact.

Built-in laws and a user's (tests/user_rheology.py, whose ``__init__`` sets ``self.c, self.n``
after ``super().__init__``) are sealed when construction returns; copies and pickles stay
sealed and equal; ``with_parameters`` is the way to a changed law, and the result computed
before keeps its own.
"""

from __future__ import annotations

import copy
import functools
import pickle

import pytest
from user_rheology import PowerLawRheology, hstop_closed_form

from ngf_spectral import GLASS_BEADS, Incline, make_rheology, solve_incline
from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology

LAWS = {
    "jop": lambda: make_rheology("jop", GLASS_BEADS),
    "consistent": lambda: make_rheology("consistent", GLASS_BEADS, beta=0.2),
    "weakening": lambda: VelocityWeakeningRheology(GLASS_BEADS, delta_mu=0.02),
    "user": lambda: PowerLawRheology(GLASS_BEADS, c=2.0, n=0.5),
}


@pytest.mark.parametrize("name", list(LAWS))
def test_rheology_is_read_only_once_built(name: str) -> None:
    rh = LAWS[name]()
    h = hash(rh)
    with pytest.raises(AttributeError, match="read-only once built"):
        rh.material = GLASS_BEADS.replace(A=1.0)  # type: ignore[misc]
    with pytest.raises(AttributeError, match="read-only once built"):
        rh.extra = 1.0  # type: ignore[attr-defined]
    with pytest.raises(AttributeError, match="read-only once built"):
        del rh.material
    assert rh.material == GLASS_BEADS and hash(rh) == h
    for twin in (copy.copy(rh), copy.deepcopy(rh), pickle.loads(pickle.dumps(rh))):
        assert twin == rh and hash(twin) == h
        with pytest.raises(AttributeError):
            twin.material = GLASS_BEADS  # type: ignore[misc]


def test_a_results_rheology_keeps_its_constants() -> None:
    """The user's c = 2 of an H_stop result cannot be edited to 3; with_parameters gives a new law."""
    rh = PowerLawRheology(GLASS_BEADS, c=2.0, n=0.5)
    hs = Incline(rh).hstop(24.0)
    assert hs.incline is not None
    with pytest.raises(AttributeError):
        hs.incline.rheology.c = 3.0  # type: ignore[attr-defined]
    changed = rh.with_parameters(c=3.0)
    assert changed.c == 3.0 and rh.c == 2.0  # type: ignore[attr-defined]
    assert hs.hstop_over_d == pytest.approx(hstop_closed_form(GLASS_BEADS, 2.0, 0.5, 24.0), rel=1e-14)
    assert Incline(changed).hstop(24.0).hstop_over_d == pytest.approx(
        hstop_closed_form(GLASS_BEADS, 3.0, 0.5, 24.0), rel=1e-14)
    flow = solve_incline(rh, 24.0, 30.0)
    assert flow.incline is not None and flow.incline.rheology is rh


class CachingPowerLaw(PowerLawRheology):
    """A user's law that caches a derived number: functools.cached_property still works."""

    name = "caching_power_law"

    @functools.cached_property
    def scale(self) -> float:
        return self.c * self.material.A


def test_cached_property_of_a_user_law_still_caches() -> None:
    rh = CachingPowerLaw(GLASS_BEADS, c=2.0)
    assert rh.scale == 2.0 * GLASS_BEADS.A and "scale" in rh.__dict__
