"""Input coercion, by cause (issue 12): every public number goes through validation.

Buffers, masks, huge integers, numpy scalars, durations and out-of-range
parameters give one clear ValueError naming the parameter, or the right
number -- never a silently reinterpreted input, a numpy error or a NaN.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ngf_spectral import GLASS_BEADS, Material, RobinBC, froude_curve, solve_incline
from ngf_spectral.analysis.asymptotics import (
    fr_onset,
    fr_tall,
    onset_expansion,
    tall_layer_expansion,
)
from ngf_spectral.validation import real_array, real_number, show

BAD_ARRAYS = {
    "bytearray": bytearray(b"24"),          # numpy reads it as the numbers 50 and 52
    "bytes": b"24",
    "memoryview": memoryview(b"24"),
    "masked": np.ma.masked_array([2.0, 3.0], mask=[False, True]),
    "huge int": [10**400],
    "duration": np.array([3], dtype="timedelta64[s]"),
    "complex": [1 + 2j],
    "string": "24",
}


@pytest.mark.parametrize("kind", sorted(BAD_ARRAYS))
def test_froude_curve_refuses_reinterpretable_inputs(kind: str) -> None:
    with pytest.raises(ValueError, match=r"^R "):
        froude_curve(BAD_ARRAYS[kind])


@pytest.mark.parametrize("value", [10**400, -(10**400), np.timedelta64(3, "s"), True, np.bool_(True), 1 + 0j, None])
def test_scalars_refused_with_the_parameter_name(value: object) -> None:
    with pytest.raises(ValueError, match="^H_over_d "):
        solve_incline(GLASS_BEADS, 24.0, value)  # type: ignore[arg-type]


@given(st.floats(1e-3, 1e3), st.sampled_from([np.float16, np.float32, np.float64, np.int32, np.int64, float]))
def test_numpy_scalars_are_numbers(x: float, kind: type) -> None:
    v = kind(x)
    assert real_number("x", v) == float(v)
    assert real_array("x", [v, v])[0] == float(v)
    assert RobinBC(v).ell == float(v)


def test_messages_show_plain_numbers() -> None:
    assert show(np.float64(0.999)) == "0.999"
    with pytest.raises(ValueError) as exc:
        fr_onset([np.float64(-1.0)])
    assert "np.float64" not in str(exc.value)
    for R in ([0.5], [2.0, 0.5], np.array([3.0, 2e5])):  # one R and an array: the same plain message
        with pytest.raises(ValueError) as exc:
            froude_curve(R)
        bad = float(np.asarray(R)[-1])
        assert str(exc.value) == f"R = {bad!r} is outside the valid range [1, 100000]"


def test_asymptotic_helpers_inside_their_range() -> None:
    # below onset there is no flow: Fr = 0, not the expansion's negative value
    assert fr_onset(0.5) == 0.0 and fr_onset(1.0) == 0.0
    eps = 1e-3
    e = onset_expansion()
    assert fr_onset(1 + eps) == pytest.approx(e.slope * eps + e.second * eps**2, rel=1e-14)
    with pytest.raises(ValueError, match="R must be finite"):
        fr_onset(math.nan)
    with pytest.raises(ValueError, match="valid range \\[1, "):
        fr_tall(0.5)
    for f in (onset_expansion, tall_layer_expansion):
        with pytest.raises(ValueError, match="beta = 1e\\+308 is outside the valid range"):
            f(1e308)
    # Fr is proportional to beta exactly, also far from glass beads
    assert tall_layer_expansion(1e-90).c0 == pytest.approx(1e-90 / 0.136 * tall_layer_expansion(0.136).c0, rel=1e-13)


def test_degenerate_material_refused() -> None:
    with pytest.raises(ValueError, match="must exceed mu_s = 0.382 by more than 1e-09 relative"):
        GLASS_BEADS.replace(mu2=0.382 * (1 + 4e-16))
    with pytest.raises(ValueError, match="foo is not a Material parameter"):
        GLASS_BEADS.replace(foo=1.0)
    assert isinstance(GLASS_BEADS.replace(mu2=0.382 * (1 + 1e-6)), Material)


def test_extreme_but_legal_scales_are_solved_in_scaled_form() -> None:
    # g'' + a g - b g^2/sqrt(z + z_top) = 0 is invariant under (g, b) -> (c g, b/c), and Fr of
    # Eq. 18 is proportional to beta: the exact scalings are the independent reference.
    ref = froude_curve([2.0, 5.0])
    tiny = froude_curve([2.0, 5.0], beta=1e-150)
    assert tiny.Fr == pytest.approx(ref.Fr * (1e-150 / 0.136), rel=1e-13)
    base = solve_incline(GLASS_BEADS, 24.0, 10.0)
    for phi in (1e-300, 1e-100):                 # b ~ 1/sqrt(phi), so Fr ~ sqrt(phi)
        f = solve_incline(GLASS_BEADS.replace(phi=phi), 24.0, 10.0)
        assert f.flowing and f.Fr == pytest.approx(base.Fr * math.sqrt(phi / GLASS_BEADS.phi), rel=1e-12)
    huge_b = solve_incline(GLASS_BEADS.replace(b=1e300), 24.0, 10.0)
    assert huge_b.flowing and 0 < huge_b.Fr < 1e-290


def test_targets_an_ulp_above_onset_are_answers() -> None:
    # a point at (or an ulp from) onset is legal, with a known answer: the onset slope (Fresnel
    # closed form); beside other points it must not spoil the march either
    from ngf_spectral import JopRheology, incline_curve

    s1 = onset_expansion().slope
    R = [1 + 2**-52, 1 + 1e-9, 10.0]
    fc = froude_curve(R)
    assert fc.Fr[0] == pytest.approx(s1 * 2**-52, rel=1e-6)
    assert fc.Fr[1] == pytest.approx(s1 * 1e-9, rel=1e-6)
    assert fc.Fr[2] == pytest.approx(froude_curve([10.0]).Fr[0], rel=1e-10)
    jop = JopRheology(GLASS_BEADS)
    flows = incline_curve(GLASS_BEADS, 22.0, jop.hstop(22.0) * np.array([1.0, 2.0, 5.0]))
    assert flows[0].Fr < 1e-12 and flows[1].Fr > 0.01 and flows[2].Fr > flows[1].Fr


def test_zero_d_arrays_are_their_scalars_everywhere() -> None:
    """One rule for 0-d arrays (validation.scalar_of): some entries took np.array(24.0), others
    refused it ('theta_deg must be a real number, got array(24.)'); the answer is the scalar's."""
    import numpy as np

    import ngf_spectral as ns

    a = ns.solve_incline(ns.GLASS_BEADS, np.array(24.0), np.array(10.0), tol=np.array(1e-10))
    b = ns.solve_incline(ns.GLASS_BEADS, 24.0, 10.0)
    assert a.Fr == b.Fr
    assert ns.RobinBC(np.array(1.0)).ell == 1.0
    with pytest.raises(ValueError, match="theta_deg must be a real number"):
        ns.solve_incline(ns.GLASS_BEADS, np.array([24.0]), 10.0)
    with pytest.raises(ValueError, match="theta_deg must be a real number"):
        ns.solve_incline(ns.GLASS_BEADS, np.array(True), 10.0)
