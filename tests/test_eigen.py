"""Tests of ngf_spectral.solvers.eigen, each against an independent reference.

References: closed-form eigenvalues of ``d^2/dz^2`` (Dirichlet/Neumann ends),
the paper's Eq. 10 exponent and Eq. 11 (through ``Rheology.source`` and
``Rheology.hstop``), and for Robin ends the roots of a hand-derived
transcendental equation found with mpmath at 30 digits (see
:func:`robin_eigenvalues`).

Errors of growth rates are measured relative to ``max(|sigma|, kappa/H^2)``
(the natural scale of the operator ``kappa d^2/dz^2`` on ``[0, H]``; plain
relative error is meaningless where ``sigma`` crosses zero).
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import ConsistentRheology, JopRheology, LinearRheology, Material
from ngf_spectral.solvers.eigen import growth_rate, hstop_general, mesh_eigenvalues, spectrum
from ngf_spectral.spectral.collocation import Mesh

SETTINGS = settings(max_examples=25, deadline=None)
INF = math.inf
MP_DPS = 30


# ---------------------------------------------------------------------------
# references
# ---------------------------------------------------------------------------
def default_eigenvalues(a: float, H: float, kappa: float, m: int) -> np.ndarray:
    """Neumann at z = 0, Dirichlet at z = H: modes cos((2k+1) pi z/(2H))."""
    k = np.arange(m)
    return kappa * (a - ((2 * k + 1) * math.pi / (2 * H)) ** 2)


def scaled_error(got: np.ndarray, exact: np.ndarray, kappa: float, H: float) -> np.ndarray:
    got, exact = np.asarray(got, dtype=float), np.asarray(exact, dtype=float)
    return np.abs(got - exact) / np.maximum(np.abs(exact), kappa / H**2)


def _robin_coefficients(ell: float) -> tuple[mp.mpf, mp.mpf]:
    """(alpha, beta) with alpha + beta = 1 and alpha g + beta dg/dn = 0 <=> g + ell dg/dn = 0."""
    if math.isinf(ell):
        return mp.mpf(0), mp.mpf(1)
    e = mp.mpf(ell)
    return 1 / (1 + e), e / (1 + e)


def _robin_G(k, H, ell_s: float, ell_b: float):
    """Characteristic function, see :func:`robin_eigenvalues` (mpmath numbers)."""
    a_s, b_s = _robin_coefficients(ell_s)
    a_b, b_b = _robin_coefficients(ell_b)
    return (a_b * a_s - b_b * b_s * k**2) * H * mp.sinc(k * H) + (a_b * b_s + b_b * a_s) * mp.cos(k * H)


def robin_eigenvalues(H: float, ell_s: float, ell_b: float, m: int) -> list[mp.mpf]:
    r"""First ``m`` eigenvalues ``lam`` of ``-g'' = lam g`` on ``[0, H]`` with
    ``g - ell_s g'(0) = 0`` and ``g + ell_b g'(H) = 0`` (30 digits).

    Derivation.  Write each condition as ``alpha g + beta dg/dn = 0`` with
    ``alpha = 1/(1 + ell)``, ``beta = ell/(1 + ell)`` (so that ``ell = inf`` is
    ``alpha = 0``); the outward normal is ``-z`` at z = 0 and ``+z`` at z = H:

        z = 0:  alpha_s g(0) - beta_s g'(0) = 0,     z = H:  alpha_b g(H) + beta_b g'(H) = 0.

    For ``lam = k^2 > 0`` the solution satisfying the z = 0 condition is (up to
    a factor) ``g = beta_s k cos(kz) + alpha_s sin(kz)``: indeed ``g(0) = beta_s k``,
    ``g'(0) = alpha_s k`` and ``alpha_s beta_s k - beta_s alpha_s k = 0``.  The
    z = H condition then reads

        (alpha_b alpha_s - beta_b beta_s k^2) sin(kH) + k (alpha_b beta_s + beta_b alpha_s) cos(kH) = 0,

    i.e. ``(1 - k^2 ell_s ell_b) sin(kH) + k (ell_s + ell_b) cos(kH) = 0`` after
    multiplying by ``(1 + ell_s)(1 + ell_b)``.  Dividing by ``k`` removes the
    trivial root ``k = 0``:

        G(k) = (alpha_b alpha_s - beta_b beta_s k^2) H sinc(kH) + c cos(kH),
        c = alpha_b beta_s + beta_b alpha_s.

    No eigenvalue is <= 0 unless both ends are Neumann: multiplying
    ``-g'' = lam g`` by g and integrating by parts,
    ``lam int g^2 = int g'^2 + g(0)^2/ell_s + g(H)^2/ell_b``.

    Brackets.  By the min-max principle ``lam_n`` decreases with each ``ell``,
    so it lies between its Neumann--Neumann value ``((n-1) pi/H)^2`` and its
    Dirichlet--Dirichlet value ``(n pi/H)^2``: ``k_n in [(n-1) pi/H, n pi/H]``.
    At ``k = j pi/H`` (j >= 1) ``G = (-1)^j c``, and ``G(0) = alpha_b alpha_s H + c``;
    for ``c > 0`` (not Dirichlet at both ends, not Neumann at both ends) the
    n-th interval therefore holds a sign change and, the n-th eigenvalue
    lying in it for every n, exactly one root.  The two excluded cases have
    closed forms: ``k_n = n pi/H`` (DD) and ``(n-1) pi/H`` (NN).
    """
    if ell_s == 0 and ell_b == 0:
        return [(n * mp.pi / H) ** 2 for n in range(1, m + 1)]
    if math.isinf(ell_s) and math.isinf(ell_b):
        return [((n - 1) * mp.pi / H) ** 2 for n in range(1, m + 1)]
    with mp.workdps(MP_DPS):
        Hm = mp.mpf(H)
        out = []
        for n in range(1, m + 1):
            lo, hi = (n - 1) * mp.pi / Hm, n * mp.pi / Hm
            glo, ghi = _robin_G(lo, Hm, ell_s, ell_b), _robin_G(hi, Hm, ell_s, ell_b)
            assert glo * ghi < 0, (n, glo, ghi)
            k = mp.findroot(lambda x: _robin_G(x, Hm, ell_s, ell_b), (lo, hi), solver="anderson")
            assert lo <= k <= hi
            assert abs(_robin_G(k, Hm, ell_s, ell_b)) < mp.mpf(10) ** (-MP_DPS + 5) * (1 + Hm)
            out.append(k**2)
        return out


def robin_hstop(a: float, ell_s: float, ell_b: float) -> mp.mpf:
    r"""The smallest H at which ``lam_1(H) = a``: the root in H of the equation of
    :func:`robin_eigenvalues` with ``k = sqrt(a)`` fixed.

    In ``t = k H`` the characteristic function ``k G = A sin t + c cos t`` with
    ``A = (alpha_b alpha_s - beta_b beta_s a)/sqrt(a)`` is a pure sinusoid; it
    equals ``c > 0`` at t = 0 and ``-c`` at ``t = pi``, so it has exactly one
    root in ``(0, pi)``, which is ``k_1 H`` (``k_1 H <= pi`` always).
    DD: ``H = pi/sqrt(a)``.
    """
    if ell_s == 0 and ell_b == 0:
        return mp.pi / mp.sqrt(a)
    with mp.workdps(MP_DPS):
        k = mp.sqrt(mp.mpf(a))
        lo, hi = mp.mpf(0), mp.pi / k
        H = mp.findroot(lambda h: _robin_G(k, h, ell_s, ell_b), (lo, hi), solver="anderson")
        assert lo < H <= hi
        return H


def robin_problem(a: float, H: float, ell_s: float, ell_b: float, kappa: float = 1.0,
                  z_top: float = 0.0) -> FluidityProblem:
    return FluidityProblem(a=a, b=1.0, H=H, z_top=z_top, surface=RobinBC(ell_s),
                           base=RobinBC(ell_b), kappa=kappa)


def test_reference_reproduces_closed_forms() -> None:
    """The mpmath reference itself, on the cases with closed forms."""
    with mp.workdps(MP_DPS):
        _reference_checks()


def _reference_checks() -> None:
    H = 1.3
    # Neumann surface, Dirichlet base: k = (2n-1) pi/(2H)
    got = robin_eigenvalues(H, INF, 0.0, 4)
    for n, lam in enumerate(got, start=1):
        assert abs(lam - ((2 * n - 1) * mp.pi / (2 * H)) ** 2) < mp.mpf(10) ** -25
    got = robin_eigenvalues(H, 0.0, INF, 4)  # mirrored
    for n, lam in enumerate(got, start=1):
        assert abs(lam - ((2 * n - 1) * mp.pi / (2 * H)) ** 2) < mp.mpf(10) ** -25
    # symmetric Robin: first mode cos(k(z - H/2)), cot(kH/2) = ell k
    ell = 0.7
    k1 = mp.sqrt(robin_eigenvalues(H, ell, ell, 1)[0])
    assert abs(mp.cot(k1 * H / 2) - ell * k1) < mp.mpf(10) ** -25
    assert abs(robin_hstop(2.0, INF, 0.0) - mp.pi / (2 * mp.sqrt(2))) < mp.mpf(10) ** -25


# ---------------------------------------------------------------------------
# 1. default BCs, static state
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("a", "H", "kappa"), [(3.0, 1.0, 1.0), (2.0, 3.0, 0.3), (0.1, 20.0, 2.0),
                                               (-1.0, 0.7, 1.0), (50.0, 0.05, 0.2304)])
def test_default_bcs_closed_form(a: float, H: float, kappa: float) -> None:
    """sigma_k = kappa (a - ((2k+1) pi/(2H))^2), k = 0, 1, 2; tolerance 1e-12."""
    p = FluidityProblem(a=a, b=1.0, H=H, kappa=kappa)
    s = spectrum(p, modes=3)
    exact = default_eigenvalues(a, H, kappa, 3)
    assert np.all(scaled_error(s.growth_rates, exact, kappa, H) < 1e-12)
    assert growth_rate(p) == pytest.approx(s.leading, rel=1e-13, abs=1e-13 * kappa / H**2)
    # the leading eigenfunction is cos(pi z/(2H)), max 1 at the surface
    assert np.max(np.abs(s.eigenfunctions[:, 0] - np.cos(math.pi * s.z / (2 * H)))) < 1e-10


@st.composite
def material_angle_height(draw: st.DrawFn):
    mu_s = draw(st.floats(0.2, 0.6))
    mu2 = mu_s + draw(st.floats(0.05, 0.6))
    mat = Material(mu_s=mu_s, mu2=mu2, b=draw(st.floats(0.3, 2.0)), A=draw(st.floats(0.2, 1.5)),
                   phi=draw(st.floats(0.5, 0.65)))
    kind = draw(st.sampled_from([JopRheology, ConsistentRheology, LinearRheology]))
    rheo = kind(mat)
    t1, t2 = mat.theta1_deg, mat.theta2_deg  # LinearRheology flows up to 90 deg; use theta_2 too
    theta = t1 + draw(st.floats(0.02, 0.98)) * (t2 - t1)
    H = draw(st.floats(0.5, 50.0))
    return rheo, theta, H


def _dimensional_problem(rheo, theta: float, H: float) -> FluidityProblem:
    a, b = rheo.steady_coefficients(theta)
    return FluidityProblem(a=a, b=b, H=H, kappa=rheo.material.A**2)


@SETTINGS
@given(material_angle_height())
def test_dimensional_growth_rate_eq10(case) -> None:
    """sigma = -pi^2 A^2/(4 H^2) + k I_loc (exponent of paper Eq. 10); tolerance 1e-12."""
    rheo, theta, H = case
    p = _dimensional_problem(rheo, theta, H)
    mu = math.tan(math.radians(theta))
    A = rheo.material.A
    exact = -(math.pi**2) * A**2 / (4 * H**2) + float(rheo.source(mu))
    sigma = growth_rate(p)
    assert scaled_error(sigma, exact, A**2, H) < 1e-12


@SETTINGS
@given(material_angle_height())
def test_hstop_general_is_eq11(case) -> None:
    """hstop_general (root of sigma_max(H)) equals the closed form Eq. 11 to 1e-12 relative."""
    rheo, theta, H = case
    p = _dimensional_problem(rheo, theta, H)
    assert hstop_general(p) == pytest.approx(float(rheo.hstop(theta)), rel=1e-12)


def test_hstop_general_ignores_H() -> None:
    p = FluidityProblem(a=2.0, b=1.0, H=1.0, surface=RobinBC(0.4), base=RobinBC(0.1))
    assert hstop_general(p) == pytest.approx(hstop_general(p.with_H(37.0)), rel=1e-13)


# ---------------------------------------------------------------------------
# 2. Robin BCs
# ---------------------------------------------------------------------------
def _check_robin_spectrum(a: float, H: float, ell_s: float, ell_b: float, kappa: float,
                          modes: int = 3, tol: float = 1e-11) -> None:
    p = robin_problem(a, H, ell_s, ell_b, kappa)
    s = spectrum(p, modes=modes)
    lam = robin_eigenvalues(H, ell_s, ell_b, modes)
    exact = np.array([float(kappa * (a - x)) for x in lam])
    err = scaled_error(s.growth_rates, exact, kappa, H)
    assert np.all(err < tol), (err, s.growth_rates, exact)


@SETTINGS
@given(ell_s=st.floats(0.01, 10.0), ell_b=st.floats(0.01, 10.0), H=st.floats(0.5, 5.0),
       a=st.floats(-2.0, 20.0), kappa=st.floats(0.1, 3.0))
def test_robin_eigenvalues_mpmath(ell_s: float, ell_b: float, H: float, a: float, kappa: float) -> None:
    """First three sigma = kappa (a - lam_k), lam_k from the mpmath roots; tolerance 1e-11."""
    _check_robin_spectrum(a, H, ell_s, ell_b, kappa)


@pytest.mark.parametrize(("ell_s", "ell_b"), [
    (INF, 0.3), (INF, 5.0), (0.0, 0.3), (0.3, 0.0), (0.3, INF), (0.0, INF), (INF, 0.0),
    (0.0, 0.0), (1.0, 1.0), (0.01, 10.0), (10.0, 0.01),
])
def test_robin_eigenvalues_fixed(ell_s: float, ell_b: float) -> None:
    """Mixed ends (one Dirichlet/Neumann, the other Robin), tolerance 1e-11."""
    _check_robin_spectrum(2.5, 1.7, ell_s, ell_b, 0.7)


@SETTINGS
@given(ell_s=st.floats(0.01, 10.0), ell_b=st.floats(0.01, 10.0), a=st.floats(0.01, 50.0))
def test_robin_hstop_mpmath(ell_s: float, ell_b: float, a: float) -> None:
    """hstop_general with Robin ends equals the mpmath root in H (lam = a), 1e-12 relative."""
    p = robin_problem(a, 1.0, ell_s, ell_b)
    assert hstop_general(p) == pytest.approx(float(robin_hstop(a, ell_s, ell_b)), rel=1e-12)


@pytest.mark.parametrize(("ell_s", "ell_b"), [
    (INF, 0.3), (0.0, 0.3), (0.3, 0.0), (0.3, INF), (0.0, INF), (INF, 0.0), (0.0, 0.0), (4.0, 4.0),
])
def test_robin_hstop_fixed(ell_s: float, ell_b: float) -> None:
    for a in (0.05, 2.0, 40.0):
        p = robin_problem(a, 1.0, ell_s, ell_b)
        assert hstop_general(p) == pytest.approx(float(robin_hstop(a, ell_s, ell_b)), rel=1e-12)


@pytest.mark.parametrize("end", ["surface", "base", "both"])
def test_robin_limits(end: str) -> None:
    """ell = 1e-10 recovers Dirichlet, ell = 1e10 Neumann, to ~1e-9 (eigenvalues and H_stop)."""
    a, H, kappa = 3.0, 1.2, 0.5
    for small, large in ((1e-10, 0.0), (1e10, INF)):
        other = 0.25  # a genuine Robin end opposite the limiting one
        if end == "surface":
            near, ref = (small, other), (large, other)
        elif end == "base":
            near, ref = (other, small), (other, large)
        else:
            # both ends in the limit: Dirichlet--Dirichlet, or Neumann--Neumann
            near, ref = (small, small), (large, large)
        s_near = spectrum(robin_problem(a, H, *near, kappa), modes=3).growth_rates
        lam = robin_eigenvalues(H, *ref, 3)
        exact = np.array([float(kappa * (a - x)) for x in lam])
        assert np.all(scaled_error(s_near, exact, kappa, H) < 1e-9), (near, s_near, exact)
        if not (math.isinf(ref[0]) and math.isinf(ref[1])):
            # (near Neumann--Neumann H_stop -> 0 like 1/ell: no finite limit to compare with)
            h_near = hstop_general(robin_problem(a, H, *near))
            assert h_near == pytest.approx(float(robin_hstop(a, *ref)), rel=1e-9)


# ---------------------------------------------------------------------------
# 3. Neumann--Neumann
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("a", "H", "kappa"), [(2.0, 1.0, 1.0), (0.3, 7.0, 0.25), (-1.5, 2.0, 3.0)])
def test_neumann_neumann(a: float, H: float, kappa: float) -> None:
    """Uniform mode grows at kappa a; then kappa (a - (k pi/H)^2); hstop 0 (a > 0) or inf."""
    p = FluidityProblem(a=a, b=1.0, H=H, surface=NEUMANN, base=NEUMANN, kappa=kappa)
    s = spectrum(p, modes=3)
    exact = kappa * (a - (np.arange(3) * math.pi / H) ** 2)
    assert np.all(scaled_error(s.growth_rates, exact, kappa, H) < 1e-12)
    assert np.max(np.abs(s.eigenfunctions[:, 0] - 1.0)) < 1e-10
    assert hstop_general(p) == (0.0 if a > 0 else INF)


@pytest.mark.parametrize("bcs", [(NEUMANN, DIRICHLET), (NEUMANN, NEUMANN), (DIRICHLET, DIRICHLET),
                                 (RobinBC(0.5), RobinBC(2.0))])
@pytest.mark.parametrize("a", [0.0, -1e-300, -2.0])
def test_hstop_inf_for_nonpositive_a(bcs, a: float) -> None:
    p = FluidityProblem(a=a, b=1.0, H=1.0, surface=bcs[0], base=bcs[1])
    assert hstop_general(p) == INF


# ---------------------------------------------------------------------------
# 4. wavenumber along the slope
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bcs", [(NEUMANN, DIRICHLET), (RobinBC(0.3), RobinBC(1.5)),
                                 (NEUMANN, NEUMANN)])
@pytest.mark.parametrize("kx", [0.1, 1.0, 7.5])
def test_kx_shift(bcs, kx: float) -> None:
    """sigma(kx) = sigma(0) - kappa kx^2 for the static state; tolerance 1e-12."""
    a, H, kappa = 2.0, 1.5, 0.6
    p = FluidityProblem(a=a, b=1.0, H=H, surface=bcs[0], base=bcs[1], kappa=kappa)
    s0 = spectrum(p, modes=3)
    s1 = spectrum(p, modes=3, kx=kx)
    assert np.all(scaled_error(s1.growth_rates, s0.growth_rates - kappa * kx**2, kappa, H) < 1e-12)
    # same modes (the shift does not change eigenfunctions)
    for j in range(3):
        # (up to sign: a mode with |g| maximal at both ends, e.g. cos(pi z/H), has no
        # preferred sign under "positive where largest")
        f0 = s0.mesh.evaluate(s0.eigenfunctions[:, j], s1.z)
        f1 = s1.eigenfunctions[:, j]
        assert min(np.max(np.abs(f1 - f0)), np.max(np.abs(f1 + f0))) < 1e-9


# ---------------------------------------------------------------------------
# 5. no spurious eigenvalues, honest error estimates
# ---------------------------------------------------------------------------
SPURIOUS_CASES = [
    # (a, H, ell_s, ell_b, kappa)
    (3.0, 1.0, INF, 0.0, 1.0),
    (0.5, 4.0, INF, INF, 0.2),
    (10.0, 0.8, 0.0, 0.0, 2.0),
    (2.0, 2.0, 0.3, 1.7, 1.0),
    (1.0, 1.0, 0.0, 5.0, 0.5),
]


@pytest.mark.parametrize(("a", "H", "ell_s", "ell_b", "kappa"), SPURIOUS_CASES)
def test_no_spurious_eigenvalues(a: float, H: float, ell_s: float, ell_b: float, kappa: float) -> None:
    """modes=8: the returned list equals the first 8 exact eigenvalues, in order
    (same length, one-to-one -- nothing missing, nothing extra), to 1e-10; the
    error estimates are < 1e-9 relative and not smaller than true error/100
    unless both are at round-off (< 1e-13 relative)."""
    p = robin_problem(a, H, ell_s, ell_b, kappa)
    s = spectrum(p, modes=8)
    lam = robin_eigenvalues(H, ell_s, ell_b, 8)
    exact = np.array([float(kappa * (a - x)) for x in lam])
    assert s.growth_rates.shape == (8,)
    assert np.all(np.diff(s.growth_rates) < 0)
    true = scaled_error(s.growth_rates, exact, kappa, H)
    assert np.all(true < 1e-10), true
    est = s.growth_rate_errors / np.maximum(np.abs(exact), kappa / H**2)  # the absolute estimate, on the test scale
    assert np.all(est < 1e-9), est
    assert np.all((est >= true / 100) | ((est < 1e-13) & (true < 1e-13))), (est, true)
    # and in the raw discrete spectrum (finer mesh, all finite eigenvalues) the
    # top 8 are those same eigenvalues: no spurious value in between
    raw, _ = mesh_eigenvalues(s.mesh, None, 0.0, vectors=False)
    assert np.all(np.isfinite(raw))
    assert np.max(np.abs(raw.imag[:8])) < 1e-10 * max(np.max(np.abs(raw[:8].real)), 1 / H**2)
    assert np.all(scaled_error(kappa * raw[:8].real, exact, kappa, H) < 1e-10)


@pytest.mark.parametrize("n", [4, 5, 6, 8])
def test_error_estimate_is_genuine_when_underresolved(n: int) -> None:
    """At a loose tol on a coarse mesh the error is visible; the estimate must cover it."""
    a, H, kappa = 3.0, 1.0, 1.0
    p = robin_problem(a, H, 0.3, 1.7, kappa)
    s = spectrum(p, modes=3, n=n, tol=1e-2)
    lam = robin_eigenvalues(H, 0.3, 1.7, 3)
    exact = np.array([float(kappa * (a - x)) for x in lam])
    true = scaled_error(s.growth_rates, exact, kappa, H)
    est = s.growth_rate_errors / np.maximum(np.abs(exact), kappa / H**2)  # the absolute estimate, on the test scale
    assert np.all(est < 1e-2)
    assert np.all((est >= true / 100) | ((est < 1e-13) & (true < 1e-13))), (est, true)


@pytest.mark.parametrize("H", [50.0, 1e3])
@pytest.mark.parametrize("modes", [1, 3])
def test_tolerance_relative_to_kappa_over_H2(H: float, modes: int) -> None:
    """Acceptance is relative to max(|sigma|, kappa/H^2), as documented: from a
    coarse start (n = 4) on a thick layer with sigma ~ 1/H^2, the returned
    estimate meets tol = 1e-10 on that scale and the true error is < 1e-9."""
    a, kappa = 3.0 / H**2, 0.5
    p = FluidityProblem(a=a, b=1.0, H=H, kappa=kappa)
    s = spectrum(p, modes=modes, n=4)
    exact = default_eigenvalues(a, H, kappa, modes)
    assert np.all(s.growth_rate_errors / np.maximum(np.abs(exact), kappa / H**2) < 1e-10)
    assert np.all(scaled_error(s.growth_rates, exact, kappa, H) < 1e-9)


# Regression: before the flux unknown was scaled by H (Mesh.flux_scale) these lost
# accuracy in proportion to H (ConvergenceError at H = 1e4, 1e-11 in H_stop).


def test_spectrum_scale_invariant_thick_layer() -> None:
    """[0, H] with a = a1/H^2 is [0, 1] with a1, sigma scaled by 1/H^2: same accuracy expected."""
    H = 1e4
    a = 3.0 / H**2
    # max_n = 64: the H = 1 problem needs N = 27 (also keeps the failing run short)
    s = spectrum(FluidityProblem(a=a, b=1.0, H=H), modes=3, max_n=64)
    assert np.all(scaled_error(s.growth_rates, default_eigenvalues(a, H, 1.0, 3), 1.0, H) < 1e-11)
    assert spectrum(FluidityProblem(a=3.0, b=1.0, H=1.0), modes=3, max_n=64).N <= 32


def test_hstop_general_scale_invariant_thick_layer() -> None:
    """H_stop = 1e4 (angles just above theta_1): 1e-12 relative, as for H_stop = O(1)."""
    hs = 1e4
    a = (math.pi / (2 * hs)) ** 2
    assert hstop_general(FluidityProblem(a=a, b=1.0, H=1.0)) == pytest.approx(hs, rel=1e-12)


# ---------------------------------------------------------------------------
# 6. z_top and the sqrt map
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("z_top", [0.0, 0.5])
@pytest.mark.parametrize("n", [24, 48, 96, 128])
def test_sqrt_map_matches_linear(z_top: float, n: int) -> None:
    """Static state: the two coordinates give the same eigenvalues (1e-11), also
    at z_top = 0 where z_y = 0 at the surface, and both match the closed form.

    One piece of degree exactly n (the discretisation itself, no refinement),
    plus :func:`spectrum` with ``coordinate="sqrt"`` and ``n`` given."""
    a, H, kappa = 2.0, 3.0, 0.7
    p = FluidityProblem(a=a, b=1.0, H=H, z_top=z_top, kappa=kappa)

    def fixed(coordinate: str) -> np.ndarray:
        vals, _ = mesh_eigenvalues(Mesh(p, [0.0, 1.0], n, coordinate), None, 0.0, vectors=False)
        return kappa * vals[:3].real

    lin, sq = fixed("linear"), fixed("sqrt")
    if n <= 48:
        via_spectrum = spectrum(p, modes=3, n=n, coordinate="sqrt").growth_rates
        assert np.all(scaled_error(via_spectrum, lin, kappa, H) < 1e-11)
    exact = default_eigenvalues(a, H, kappa, 3)
    assert np.all(scaled_error(sq, lin, kappa, H) < 1e-11)
    assert np.all(scaled_error(sq, exact, kappa, H) < 1e-11)
    assert np.all(scaled_error(lin, exact, kappa, H) < 1e-11)


def test_sqrt_map_robin_z_top() -> None:
    a, H, kappa = 2.0, 1.5, 1.0
    lam = robin_eigenvalues(H, 0.4, 0.2, 3)
    exact = np.array([float(kappa * (a - x)) for x in lam])
    for z_top in (0.0, 0.5):
        p = robin_problem(a, H, 0.4, 0.2, kappa, z_top=z_top)
        sq = spectrum(p, modes=3, coordinate="sqrt").growth_rates
        assert np.all(scaled_error(sq, exact, kappa, H) < 1e-11)


# ---------------------------------------------------------------------------
# 7. validation
# ---------------------------------------------------------------------------
def test_validation_messages() -> None:
    p = FluidityProblem(a=1.0, b=1.0, H=1.0)
    with pytest.raises(ValueError, match="ell"):
        RobinBC(-0.1)
    with pytest.raises(ValueError, match="ell"):
        RobinBC(float("nan"))
    with pytest.raises(ValueError, match="ell"):
        parse_bc("robin:-1")
    with pytest.raises(ValueError, match="ELL"):
        parse_bc("robin:abc")
    with pytest.raises(ValueError, match="'periodic'.*neumann, dirichlet, robin"):
        parse_bc("periodic")
    with pytest.raises(ValueError, match="boundary condition"):
        parse_bc(3.0)  # type: ignore[arg-type]
    for H in (0.0, -1.0):
        with pytest.raises(ValueError, match="H"):
            FluidityProblem(a=1.0, b=1.0, H=H)
    with pytest.raises(ValueError, match="kx"):
        spectrum(p, kx=-1.0)
    with pytest.raises(ValueError, match="modes"):
        spectrum(p, modes=0)
    with pytest.raises(ValueError, match="modes"):
        spectrum(p, modes=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tol"):
        spectrum(p, tol=0.0)
    with pytest.raises(ValueError, match="n"):
        spectrum(p, n=2)
    with pytest.raises(ValueError, match="surface"):
        FluidityProblem(a=1.0, b=1.0, H=1.0, surface="neumann")  # type: ignore[arg-type]


def test_parse_bc_accepts() -> None:
    assert parse_bc("Neumann") == NEUMANN
    assert parse_bc(" dirichlet ") == DIRICHLET
    assert parse_bc("robin:0.25") == RobinBC(0.25)
    assert parse_bc("robin:inf") == NEUMANN
    assert parse_bc(RobinBC(2.0)) == RobinBC(2.0)


# ---------------------------------------------------------------------------
# 8. spectral convergence
# ---------------------------------------------------------------------------
def test_exponential_convergence_sqrt_map() -> None:
    """Leading eigenvalue, sqrt map, z_top = 0, one piece of degree n = 6..20.

    Measured: log(error) falls with slope -1.96 per unit n (errors 7e-5 at
    n = 6 to 6e-14 at n = 16, round-off after); the bound -1.2 leaves margin.
    """
    a, H = 3.0, 1.0
    p = FluidityProblem(a=a, b=1.0, H=H, z_top=0.0)
    exact = default_eigenvalues(a, H, 1.0, 1)[0]
    ns = np.arange(6, 21, 2)
    errs = []
    for n in ns:
        vals, _ = mesh_eigenvalues(Mesh(p, [0.0, 1.0], int(n), "sqrt"), None, 0.0, vectors=False)
        errs.append(float(scaled_error(vals[0].real, exact, 1.0, H)))
    errs = np.array(errs)
    pre = errs > 1e-13  # before round-off
    assert pre.sum() >= 4
    slope = np.polyfit(ns[pre], np.log(errs[pre]), 1)[0]
    assert slope < -1.2, (slope, errs)
    assert errs[-1] < 1e-13


# -- spectrum(flow): the flowing state's own spectrum ----------------------------------------
def test_spectrum_of_a_flow_is_that_of_its_state() -> None:
    """spectrum(flow) linearises about flow.state on its problem.  Reference: the exchange of
    stability at H_stop is transcritical, so just above onset the flowing state's leading rate
    is minus the static state's (Eq. 10, closed form) up to O(H/H_stop - 1): measured 6.4e-2 e."""
    from ngf_spectral import GLASS_BEADS, solve_incline

    hs = JopRheology(GLASS_BEADS).hstop(24.0)
    for e in (1e-2, 1e-3):
        flow = solve_incline(GLASS_BEADS, 24.0, hs * (1 + e))
        sp = spectrum(flow, modes=1)
        assert sp == spectrum(flow.state.problem, flow.state, modes=1) == spectrum(flow.state, modes=1)
        assert abs(sp.leading / -flow.static_growth_rate - 1) < 0.2 * e


def test_spectrum_of_a_flow_refuses_what_it_cannot_answer() -> None:
    from ngf_spectral import GLASS_BEADS, solve_incline

    rest = solve_incline(GLASS_BEADS, 24.0, 2.0)
    with pytest.raises(ValueError, match=r"at rest .* static_growth_rate = -0\.058") as info:
        spectrum(rest)
    assert "\n" not in str(info.value)
    flow = solve_incline(GLASS_BEADS, 24.0, 10.0)
    with pytest.raises(ValueError, match="base_state = .* conflicts") as info:
        spectrum(flow, flow.state)
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="a FluidityProblem, a SteadyState or a flow"):
        spectrum(3.0)  # type: ignore[arg-type]
