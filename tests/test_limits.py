"""Hypothesis property tests of the limits of the incline problem.

Random materials (mu_s, mu2, A, b, phi in physical ranges) and angles inside
(theta_1, theta_2).  Each property is checked against the law that
:mod:`ngf_spectral.analysis.asymptotics` predicts, with that law's error as tolerance.

Depth follows the suite's hypothesis profiles (``tests/conftest.py``): the
default ``ci`` runs 3 derandomised examples per property (each example costs a
continuation; the file takes ~10 s of CPU), ``HYPOTHESIS_PROFILE=deep`` runs 40
random ones per property, shrunk on failure (a few minutes).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from ngf_spectral import ConsistentRheology, JopRheology, LinearRheology, Material
from ngf_spectral.analysis import asymptotics as asy
from ngf_spectral.analysis.incline import incline_curve

_DEEP = os.environ.get("HYPOTHESIS_PROFILE", "ci").lower() == "deep"
#: CI: a few derandomised examples and no shrinking (each example costs a continuation);
#: deep: many random examples, shrunk on failure.
SETTINGS = settings(max_examples=40 if _DEEP else 3, deadline=None, derandomize=not _DEEP,
                    phases=list(Phase) if _DEEP else [Phase.explicit, Phase.reuse, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow], print_blob=_DEEP)
BETA = 0.136


@st.composite
def materials(draw: st.DrawFn) -> Material:
    mu_s = draw(st.floats(0.25, 0.55))
    return Material(mu_s=mu_s, mu2=mu_s + draw(st.floats(0.1, 0.4)), b=draw(st.floats(0.5, 1.5)),
                    A=draw(st.floats(0.3, 1.0)), phi=draw(st.floats(0.5, 0.65)))


def angle_in(rh, u: float) -> float:
    """An angle a fraction ``u`` into the flowing range (capped at 60 deg for the linear rheology)."""
    lo, hi = rh.theta_range_deg
    return lo + u * (min(hi, 60.0) - lo)


FRACTION = st.floats(0.1, 0.9)
RHEOLOGIES = st.sampled_from(["jop", "linear", "consistent-B"])


def build(name: str, mat: Material):
    return {"jop": JopRheology, "linear": LinearRheology,
            "consistent-B": lambda m: ConsistentRheology(m, B=2.17)}[name](mat)


def eq18():
    """Eq. 18 from R = 1 to 1e3 (cached in the library: computed once per process)."""
    return asy.eq18_branch(1e3, BETA)


@SETTINGS
@given(mat=materials(), u=FRACTION)
def test_tall_layers_tend_to_bagnold(mat: Material, u: float) -> None:
    """Normalised v -> 1 - (z/H)^(3/2); the sup deviation follows the base-layer law ~ 3(3 - sqrt 3)/(pi R)."""
    rh = JopRheology(mat)
    th = angle_in(rh, u)
    hs = float(rh.hstop(th))
    R = np.array([40.0, 160.0])
    flows = incline_curve(mat, th, R * hs, rheology=rh, z_top=0.0, tol=1e-11)
    dev = np.array([asy.profile_deviation(f.state, "bagnold") for f in flows])
    pred = np.array([asy.bagnold_deviation_prediction(r) for r in R])
    assert np.all(np.abs(dev / pred - 1) < 1.0 / R)                   # error O(log R / R^2)
    # the rate: ~1/R up to the log correction the composite law contains (ratio 3.76, not 4)
    assert dev[0] / dev[1] == pytest.approx(pred[0] / pred[1], rel=0.01)
    assert dev[1] * R[1] == pytest.approx(3 * (3 - math.sqrt(3)) / math.pi, rel=0.05)


@SETTINGS
@given(mat=materials(), u=FRACTION, beta=st.floats(0.08, 0.25))
def test_consistent_fr_over_beta_R_tends_to_one(mat: Material, u: float, beta: float) -> None:
    """Consistent rheology (exact B): Fr/(beta R) -> 1 as 1 - c0/(beta R) + ..., the full expansion to O(R^-7)."""
    rh = ConsistentRheology(mat, beta=beta)
    th = angle_in(rh, u)
    hs = float(rh.hstop(th))
    R = np.array([25.0, 100.0, 400.0])
    Fr = np.array([f.Fr for f in incline_curve(mat, th, R * hs, rheology=rh, z_top=0.0, tol=1e-11)])
    tall = asy.tall_layer_expansion(beta)
    ratio = Fr / (beta * R)
    assert np.all(np.diff(ratio) > 0) and np.all(ratio < 1)
    assert np.all(np.abs((1 - ratio) / (tall.c0 / (beta * R)) - 1) < 2.0 / R)
    assert np.all(np.abs(Fr - tall.fr(R)) < 1e-9 * Fr + 20 * R**-7.0)


@SETTINGS
@given(mat=materials(), u=FRACTION, name=RHEOLOGIES, z_top=st.sampled_from([0.0, 0.5]))
def test_onset_is_linear_with_the_predicted_slope(mat: Material, u: float, name: str, z_top: float) -> None:
    """H -> H_stop+: Fr -> 0 linearly, Fr/(R - 1) -> onset_slope (solvability), error O(R - 1)."""
    rh = build(name, mat)
    th = angle_in(rh, u)
    o = asy.onset_slope_jop(mat, th, z_top, rheology=rh)
    eps = np.array([1e-3, 2e-3, 4e-3])
    flows = incline_curve(mat, th, o.hstop_over_d * (1 + eps), rheology=rh, z_top=z_top, tol=1e-12)
    q = np.array([f.Fr for f in flows]) / eps
    assert np.all(np.isfinite(q)) and np.all(q > 0)
    # q = s1 + s2 eps + O(eps^2): the first differences are linear in eps, the extrapolation is s1
    assert 2 * q[0] - q[1] == pytest.approx(o.slope_R, rel=2e-5)
    assert (q[1] - q[0]) / 1e-3 == pytest.approx((q[2] - q[1]) / 2e-3, rel=0.05, abs=1e-3 * o.slope_R)


@SETTINGS
@given(mat=materials(), u=FRACTION, name=RHEOLOGIES, z_top=st.sampled_from([0.0, 0.5]))
def test_fr_monotone_in_H(mat: Material, u: float, name: str, z_top: float) -> None:
    rh = build(name, mat)
    th = angle_in(rh, u)
    hs = float(rh.hstop(th))
    H = hs * np.geomspace(1.01, 60.0, 14)
    Fr = np.array([f.Fr for f in incline_curve(mat, th, H, rheology=rh, z_top=z_top)])
    assert Fr[0] > 0 and np.all(np.diff(Fr) > 0)


@SETTINGS
@given(mat=materials(), u=st.lists(FRACTION, min_size=2, max_size=2), beta=st.floats(0.08, 0.25))
def test_consistent_exact_B_collapses(mat: Material, u: list[float], beta: float) -> None:
    """Eq. 18's claim: Fr(theta, H) = Fr_18(H/H_stop) for every theta, to 1e-10 (z_top = 0, exact B)."""
    rh = ConsistentRheology(mat, beta=beta)
    R = np.array([1.5, 3.0, 10.0, 60.0])
    ref = beta / BETA * np.array([r * eq18().solve_at(float(r), 1e-13).first_moment() for r in R])
    for fraction in u:
        th = angle_in(rh, fraction)
        hs = float(rh.hstop(th))
        Fr = np.array([f.Fr for f in incline_curve(mat, th, R * hs, rheology=rh, z_top=0.0, tol=1e-13)])
        np.testing.assert_allclose(Fr, ref, rtol=1e-10)


@SETTINGS
@given(mat=materials(), u=FRACTION, name=RHEOLOGIES)
def test_universal_froude_function(mat: Material, u: float, name: str) -> None:
    """Any rheology, z_top = 0: Fr(theta, H) = (beta_eff/beta) Fr_18(H/H_stop)."""
    rh = build(name, mat)
    th = angle_in(rh, u)
    hs = float(rh.hstop(th))
    H = hs * np.array([1.2, 5.0, 50.0])
    Fr = np.array([f.Fr for f in incline_curve(mat, th, H, rheology=rh, z_top=0.0, tol=1e-12)])
    np.testing.assert_allclose(Fr, asy.universal_froude(rh, th, H, branch=eq18()), rtol=1e-9)
    # beta_eff is the tall-layer (Bagnold) slope (2/5) I_loc sqrt(phi cos theta) H_stop/d
    mu = math.tan(math.radians(th))
    bagnold = 0.4 * float(rh.I_loc(mu)) * math.sqrt(mat.phi * math.cos(math.radians(th))) * hs
    assert asy.beta_eff(rh, th) == pytest.approx(bagnold, rel=1e-12)


@SETTINGS
@given(mat=materials(), u=FRACTION)
def test_surface_shear_rate_tends_to_a_constant(mat: Material, u: float) -> None:
    """mu g(0) -> mu a^(3/4) h0/b, exponentially fast in H/H_stop, never the Bagnold 0."""
    rh = JopRheology(mat)
    th = angle_in(rh, u)
    hs = float(rh.hstop(th))
    flows = incline_curve(mat, th, hs * np.array([15.0, 60.0]), rheology=rh, z_top=0.0, tol=1e-11)
    lim = asy.surface_shear_rate_limit(rh, th)
    assert lim > 0
    np.testing.assert_allclose([f.shear_rate[0] for f in flows], lim, rtol=1e-8)
