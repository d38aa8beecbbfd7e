"""Is the model well-posed?  Dispersion relation of local mu(I), regularised mu(I) and NGF in simple shear.

The linearisation (docs/design.md, section 5; derived in ``derivations/06_wellposedness.py``)
---------------------------------------------------------------------------------------------
Base state: homogeneous simple shear ``u = gamma0 y e_x``, uniform pressure ``p0``, fluidity
``g0 = gamma0/mu``, ``mu = mu_loc(I)``, ``I = gamma0 d sqrt(rho_s/p0)``.  NGF (docs/design.md,
section 1): ``sigma' = 2 (p/g) D`` (so ``gamma = mu g``), incompressible momentum
``rho Du/Dt = -grad p + div sigma'``, ``rho = phi rho_s``, and the fluidity equation
``t0 Dg/Dt = A^2 d^2 lap g + k(mu) g (I_loc(mu) - I)``.  Units: time ``1/gamma0``, length ``d``,
pressure ``p0``, fluidity ``g0``.  Three numbers of the base state enter besides ``mu`` and
``nu = I mu'/mu``::

    epsilon = phi I^2            (inertia: rho gamma0^2 d^2 / p0)
    kappa   = k(mu) I_loc(mu)    (the fluidity's reaction rate, = source(mu), in 1/t0)
    T       = t0 gamma0          (the fluidity's relaxation time; t0 given in d sqrt(rho_s/p0), T = t0 I)

Coefficients are frozen (as Barker et al. 2015): plane waves ``exp(i k.x + lambda t)``, the
base advection removed by moving with the local velocity (a Doppler shift), the base shear kept
in ``(du.grad) u0 = dv e_x``; no wave-vector stretching (Goddard & Lee 2017: in a shear flow
``k_y`` drifts as ``-k_x gamma0 t``; their Kelvin-mode analysis would replace ``lambda`` by the
growth along ``phi(t)``).  With the wave vector ``k (cos phi, sin phi)``, the velocity
``a (-sin phi, cos phi)`` (incompressible), and ``P = dp/p0``, ``G = dg/g0``, the symbol is
a 3 x 3 pencil ``lambda B x = L x`` with ``B = diag(epsilon, 0, T)`` (singular: the pressure has
no time derivative, and for ``t0 = 0`` the fluidity neither).  Eliminating ``P`` leaves the 2 x 2
``diag(epsilon, T) lambda (a, G) = M (a, G)``, with ``c, s = cos phi, sin phi``,
``C2, S2 = cos 2phi, sin 2phi``, ``D1 = 1 - mu S2``, ``D = 1 - mu (1 - nu/2) S2``::

    m11 = epsilon (c s - mu C2 c^2/D1) - mu k^2        m12 = -i k mu C2/D1
    m21 = i kappa ((1/nu - 1) k C2 + epsilon c^2/(2 k D1))
    m22 = -A^2 k^2 - kappa D/(nu D1)

solved in closed form (a scalar for ``t0 = 0``, a quadratic otherwise), vectorised over any
(k, phi) grid; :func:`primitive_symbol` gives the 4 x 4 pencil in (u, v, P, G) for checking.

What it says
------------
* Local mu(I) (``A = 0``, ``t0 = 0``): ``lambda = h(phi) k^2 + lambda_0(phi)`` exactly, with
  ``h = (mu/epsilon)(-1 + (1 - nu) C2^2/D)``; ``max h > 0`` exactly when Barker & Gray's C > 0:
  growth unbounded in k (Hadamard ill-posed).
* NGF (``A > 0``): the leading branch tends to ``-mu k^2/epsilon`` (or ``-A^2 k^2/T``): short
  waves decay, the growth rate is bounded.  Where the local law is ill-posed a finite-wavelength
  instability remains, at ``k d ~ sqrt(kappa/nu)/A``, with supremum
  ``(mu kappa/(epsilon nu A^2)) max_phi (sqrt(Q) - sqrt(D))^2/D1 + O(1)``, ``Q = (1 - nu) C2^2``:
  the bound scales as ``A^-2`` (:func:`nonlocal_bound`).
* ``A = 0`` with ``t0 > 0``: bounded as well, but the fluidity branch tends to a constant,
  ``kappa ((1 - nu) C2^2 - D)/(nu D1 T)`` -- no short-wave cut-off.
* Every state has ``Re lambda -> c s - ... = 1/2`` at ``k -> 0``, ``phi = 45 deg``: the frozen base
  shear's inviscid term (transient in reality, the Orr mechanism); :attr:`WellPosedness.long_wave_rate`.

Growth rates are in units of ``gamma0``, wavenumbers in ``1/d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.model.rheology import ArrayLike, Rheology
from ngf_spectral.model.wellposedness import local_criterion, shear_record_parts
from ngf_spectral.results import Result

__all__ = ["ShearState", "shear_state", "reduced_symbol", "pencil", "primitive_symbol", "growth_rates",
           "leading_growth_rate", "short_wave_asymptote", "nonlocal_bound", "DispersionMap", "dispersion_map",
           "WellPosedness", "well_posedness", "WellPosednessFigure", "wellposedness_figure_data"]

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class ShearState:
    """The frozen coefficients of homogeneous simple shear at inertial number ``I`` (units: module notes).

    Attributes
    ----------
    I, mu, nu : float
        Inertial number, ``mu_loc(I)``, ``nu = I mu'(I)/mu``.
    epsilon : float
        ``phi I^2``, the inertia ``rho gamma0^2 d^2/p0``.
    kappa : float
        ``k(mu) I``, the fluidity's reaction rate (``source(mu)``).
    A : float
        Nonlocal amplitude (0: the local law).
    T : float
        ``t0 gamma0 = t0 I`` with ``t0`` in ``d sqrt(rho_s/p0)`` (0: the slaved fluidity).
    C : float
        Barker & Gray's criterion at ``I`` (Eq. 3.9).
    """

    rheology_name: str
    I: float
    mu: float
    nu: float
    epsilon: float
    kappa: float
    A: float
    T: float
    C: float

    @property
    def local(self) -> bool:
        """``A = 0`` and ``t0 = 0``: the local mu(I) law."""
        return self.A == 0.0 and self.T == 0.0


def shear_state(rheology: Rheology, I: float, *, A: float | None = None, t0: float = 0.0) -> ShearState:
    """The base state of ``rheology`` at inertial number ``I`` (``A``: default the material's; 0 for local mu(I);
    ``t0 >= 0`` in units of ``d sqrt(rho_s/p0)``)."""
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {check.show(rheology)}")
    i = check.real_number("I", I)
    if not (math.isfinite(i) and i > 0):
        raise ValueError(f"I = {i!r} is outside the valid range (0, inf) of the inertial number")
    amp = rheology.material.A if A is None else check.in_range("A", A, 0.0, 1e100)
    t = check.in_range("t0", t0, 0.0, 1e100)
    crit = local_criterion(rheology, i)
    mu, nu = float(crit.mu[0]), float(crit.nu[0])
    if not nu > 0:
        raise ValueError(f"I = {i!r}: nu = I mu'/mu = {nu!r} of the {rheology.name} rheology must be positive "
                         "(a rate-weakening law is ill-posed there, and the slaved fluidity undefined)")
    if mu >= 1.0:
        raise ValueError(f"I = {i!r}: mu = {mu!r} >= 1, where the pressure elimination (1 - mu sin 2phi) is "
                         "singular; valid range: mu_loc(I) < 1")
    kappa = float(rheology.k(mu)) * i
    return ShearState(rheology.name, i, mu, nu, rheology.material.phi * i * i, kappa, float(amp), t * i,
                      float(crit.C[0]))


def _trig(phi: np.ndarray) -> tuple[np.ndarray, ...]:
    c, s = np.cos(phi), np.sin(phi)
    return c, s, np.cos(2 * phi), np.sin(2 * phi)


def reduced_symbol(state: ShearState, k: ArrayLike, phi: ArrayLike) -> tuple[np.ndarray, ...]:
    """``(m11, m12, m21, m22)`` of the 2 x 2 symbol after eliminating the pressure (module notes),
    broadcast over ``k`` (in 1/d) and ``phi`` (radians)."""
    kk = np.asarray(k, dtype=float)
    c, s, C2, S2 = _trig(np.asarray(phi, dtype=float))
    mu, nu, eps, kap, A = state.mu, state.nu, state.epsilon, state.kappa, state.A
    D1 = 1.0 - mu * S2
    D = 1.0 - mu * (1.0 - 0.5 * nu) * S2
    with np.errstate(divide="ignore", invalid="ignore"):
        m11 = eps * (c * s - mu * C2 * c * c / D1) - mu * kk * kk + 0j
        m12 = -1j * kk * mu * C2 / D1
        m21 = 1j * kap * ((1.0 / nu - 1.0) * kk * C2 + eps * c * c / (2.0 * kk * D1))
        m22 = -(A * A) * kk * kk - kap * D / (nu * D1) + 0j
    return np.broadcast_arrays(m11, m12, m21, m22)  # type: ignore[return-value]


def pencil(state: ShearState, k: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """``(L, B)``: the 3 x 3 pencil ``lambda B x = L x`` in ``x = (a, P, G)`` before any elimination
    (rows: momentum along the velocity, momentum along k, fluidity); ``B = diag(epsilon, 0, T)``."""
    c, s, C2, S2 = (float(v) for v in _trig(np.asarray(phi, dtype=float)))
    mu, nu, eps, kap, A = state.mu, state.nu, state.epsilon, state.kappa, state.A
    L = np.array([
        [eps * c * s - mu * k * k, 1j * k * mu * C2, -1j * k * mu * C2],
        [eps * c * c, 1j * k * (1.0 - mu * S2), 1j * k * mu * S2],
        [1j * kap * (1.0 / nu - 1.0) * k * C2, 0.5 * kap, -(A * A) * k * k - kap / nu],
    ], dtype=complex)
    return L, np.diag([eps, 0.0, state.T]).astype(complex)


def primitive_symbol(state: ShearState, k: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """``(L, B)``: the 4 x 4 pencil in the primitive unknowns ``(u, v, P, G)`` -- x- and y-momentum,
    continuity ``i k.u = 0``, fluidity -- with ``B = diag(epsilon, epsilon, 0, T)`` (singular).
    Its finite eigenvalues are those of :func:`growth_rates` (an independent check of the elimination)."""
    kx, ky = k * math.cos(phi), k * math.sin(phi)
    mu, nu, eps, kap, A = state.mu, state.nu, state.epsilon, state.kappa, state.A
    k2 = k * k
    # div sigma' = -mu (k^2 u + k (k.u)) + i mu (k_y, k_x) (P - G);  d gamma = i (k_x v + k_y u)
    L = np.array([
        [-mu * (k2 + kx * kx), -eps - mu * kx * ky, -1j * kx + 1j * mu * ky, -1j * mu * ky],
        [-mu * kx * ky, -mu * (k2 + ky * ky), -1j * ky + 1j * mu * kx, -1j * mu * kx],
        [1j * kx, 1j * ky, 0.0, 0.0],
        [1j * kap * (1.0 / nu - 1.0) * ky, 1j * kap * (1.0 / nu - 1.0) * kx, 0.5 * kap, -(A * A) * k2 - kap / nu],
    ], dtype=complex)
    return L, np.diag([eps, eps, 0.0, state.T]).astype(complex)


def growth_rates(state: ShearState, k: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """Eigenvalues ``lambda`` (units gamma0), shape ``broadcast(k, phi) + (branches,)``, leading first.

    One branch for ``t0 = 0`` (the fluidity slaved), two otherwise (momentum and fluidity), from the
    closed form of the reduced symbol."""
    m11, m12, m21, m22 = reduced_symbol(state, k, phi)
    eps, T = state.epsilon, state.T
    if T == 0.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (m11 - m12 * m21 / m22) / eps
        return lam[..., None]
    a, b, c, d = m11 / eps, m12 / eps, m21 / T, m22 / T
    half_tr = 0.5 * (a + d)
    root = np.sqrt(0.25 * (a - d) ** 2 + b * c)  # no tr^2 - 4 det cancellation inside the root
    # the larger root without cancellation, the smaller from det = lambda_1 lambda_2: at short waves
    # half_tr - root would lose every digit of the O(1) fluidity branch beside the O(k^2) momentum one
    root = np.where((np.conj(half_tr) * root).real >= 0, root, -root)
    big = half_tr + root
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.where(big == 0, 0.0, (a * d - b * c) / np.where(big == 0, 1.0, big))
    lam = np.stack([big, small], axis=-1)
    order = np.argsort(-lam.real, axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def leading_growth_rate(state: ShearState, k: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """``Re lambda`` of the leading branch (units gamma0), broadcast over ``k`` (1/d) and ``phi`` (rad)."""
    return np.asarray(growth_rates(state, k, phi)[..., 0].real)


def short_wave_asymptote(state: ShearState, phi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(a2, a0)``: the leading branch ``Re lambda = a2(phi) k^2 + a0(phi) + O(k^-2)`` as ``k d -> inf``.

    Local mu(I): ``a2 = h(phi) = (mu/epsilon)(-1 + (1 - nu) C2^2/D)`` and the expansion is exact.
    Otherwise the two branches tend to ``-mu k^2/epsilon`` (momentum) and ``-A^2 k^2/T`` (fluidity), each
    shifted by ``+- kappa mu C2^2 (1/nu - 1)/(D1 (mu T - epsilon A^2))``; the leading one is returned
    (derived in ``derivations/06_wellposedness.py``).  The degenerate ``mu T = epsilon A^2``, where
    the branches cross and split at O(k), is refused.
    """
    p = np.asarray(phi, dtype=float)
    c, s, C2, S2 = _trig(p)
    mu, nu, eps, kap, A, T = state.mu, state.nu, state.epsilon, state.kappa, state.A, state.T
    D1 = 1.0 - mu * S2
    D = 1.0 - mu * (1.0 - 0.5 * nu) * S2
    lam_u0 = c * s - mu * C2 * c * c / D1
    if state.local:
        return (mu / eps) * (-1.0 + (1.0 - nu) * C2 * C2 / D), lam_u0 + mu * nu * C2 * c * c / (2.0 * D1 * D)
    gap = mu * T - eps * A * A
    if abs(gap) <= 1e-12 * max(mu * T, eps * A * A):
        raise ValueError(f"t0 = {T / state.I!r} with A = {A!r}: mu t0 gamma0 = phi I^2 A^2, where the momentum and "
                         "fluidity branches cross and the two-term asymptote does not hold")
    shift = kap * mu * C2 * C2 * (1.0 / nu - 1.0) / (D1 * gap)
    momentum = (np.full_like(p, -mu / eps), lam_u0 - shift)
    if T == 0.0 or -mu / eps > -A * A / T:
        return momentum
    fluidity = (np.full_like(p, -A * A / T), -kap * D / (nu * D1 * T) + shift)
    if A == 0.0 or -A * A / T > -mu / eps:
        return fluidity
    return momentum  # pragma: no cover  (equal coefficients are the refused degenerate case)


def nonlocal_bound(state: ShearState, phi: ArrayLike | None = None) -> tuple[float, float, float]:
    """``(sup, k_star, phi_star)``: the leading-order supremum of the slaved NGF growth rate (``t0 = 0``, ``A > 0``)
    where the local law is ill-posed, ``(mu kappa/(epsilon nu A^2)) max_phi (sqrt(Q) - sqrt(D))^2/D1`` with
    ``Q = (1 - nu) C2^2`` (0 where ``Q <= D``), attained at ``k^2 = kappa (sqrt(D Q) - D)/(nu D1 A^2)``.

    Neglects the O(1) inertial terms: the true supremum is this plus O(1), so the ratio tends to 1 as
    ``A -> 0`` (the scaling ``A^-2``)."""
    if state.A <= 0.0:
        raise ValueError(f"A = {state.A!r}: the nonlocal bound needs A > 0 (the local law is unbounded where ill-posed)")
    p = np.linspace(0.0, math.pi, 3601) if phi is None else np.asarray(phi, dtype=float)
    _, _, C2, S2 = _trig(p)
    mu, nu = state.mu, state.nu
    D1 = 1.0 - mu * S2
    D = 1.0 - mu * (1.0 - 0.5 * nu) * S2
    Q = (1.0 - nu) * C2 * C2
    gain = np.where(Q > D, (np.sqrt(np.maximum(Q, 0.0)) - np.sqrt(D)) ** 2 / D1, 0.0)
    j = int(np.argmax(gain))
    scale = mu * state.kappa / (state.epsilon * nu * state.A**2)
    if gain[j] <= 0.0:
        return 0.0, 0.0, float(p[j])
    k2 = state.kappa * (math.sqrt(D[j] * Q[j]) - D[j]) / (nu * D1[j] * state.A**2)
    return float(scale * gain[j]), math.sqrt(k2), float(p[j])


@dataclass(frozen=True, repr=False, eq=False)
class DispersionMap(Result):
    """``Re lambda(k, phi)`` of the leading branch on a grid (headline quantity: ``growth_rate``).

    Attributes
    ----------
    k : ndarray
        Wavenumbers, 1/d.
    phi : ndarray
        Directions of the wave vector from the flow direction, radians.
    growth_rate : ndarray, shape (k.size, phi.size)
        ``Re lambda`` of the leading branch, units gamma0.
    frequency : ndarray, shape (k.size, phi.size)
        ``Im lambda`` of that branch (after the Doppler shift), units gamma0.
    I, A, t0 : float
        The base state (``t0`` in ``d sqrt(rho_s/p0)``).
    rheology : Rheology or None
        The law (its record describes it under ``parameters``, with ``I``, ``A``, ``t0``: it recomputes).
    N, converged, message, error_estimate :
        The report; ``N = 0`` (closed form); ``error_estimate`` a round-off bound relative to
        ``|Re lambda|`` (large where the rate nearly vanishes).
    """

    rheology_name: str
    k: np.ndarray
    phi: np.ndarray
    growth_rate: np.ndarray
    frequency: np.ndarray
    I: float
    A: float
    t0: float
    version: str = __version__
    rheology: Rheology | None = field(default=None, repr=False)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The generic split; ``parameters``: the question (:func:`~ngf_spectral.model.wellposedness.shear_record_parts`)."""
        return shear_record_parts(self, self.rheology, I=self.I, A=self.A, t0=self.t0)


def _wavenumbers(name: str, k: ArrayLike) -> np.ndarray:
    kk = np.atleast_1d(check.real_array(name, k)).astype(float).ravel()
    bad = ~np.isfinite(kk) | (kk <= 0)
    if np.any(bad):
        raise ValueError(f"{name} = {float(kk[bad][0])!r} is outside the valid range (0, inf) of wavenumbers (1/d)")
    return kk


def dispersion_map(rheology: Rheology, I: float, k: ArrayLike, phi: ArrayLike, *, A: float | None = None,
                   t0: float = 0.0) -> DispersionMap:
    """``Re lambda(k, phi)`` (units gamma0) of the leading branch on the grid ``k`` (1/d) x ``phi`` (rad).

    ``A = 0`` and ``t0 = 0`` give the local mu(I) law; ``A`` defaults to the material's.  Closed form,
    vectorised: a 200 x 90 map takes about a millisecond.
    """
    state = shear_state(rheology, I, A=A, t0=t0)
    kk = _wavenumbers("k", k)
    pp = np.atleast_1d(check.real_array("phi", phi)).astype(float).ravel()
    lam = growth_rates(state, kk[:, None], pp[None, :])[..., 0]
    scale = state.mu * kk[:, None] ** 2 / state.epsilon + 1.0 + np.abs(lam)
    with np.errstate(divide="ignore"):
        err = np.where(lam.real == 0.0, np.inf, 64.0 * _EPS * scale / np.abs(lam.real))
    return DispersionMap(rheology.name, kk, pp, lam.real.copy(), lam.imag.copy(), state.I, state.A,
                         float(t0), rheology=rheology, N=0, converged=True, message="closed form of the reduced symbol",
                         error_estimate=err)


@dataclass(frozen=True, repr=False, eq=False)
class WellPosedness(Result):
    """Is the linearised model well-posed at ``I``, and how fast do its waves grow?  (headline: ``sup_growth_rate``)

    Attributes
    ----------
    I, mu, nu, C : float
        The base state and Barker & Gray's criterion (Eq. 3.9).
    well_posed_local : bool
        ``C <= 0``: the *local* law is well-posed at ``I``.
    hadamard_rate : float
        ``lim_{k->inf} max_phi Re lambda/k^2`` of this model (units gamma0 d^2): positive = growth
        unbounded like ``k^2`` (ill-posed); ``-mu/epsilon`` or ``-A^2/T`` for NGF; 0 for ``A = 0, t0 > 0``.
    short_wave_limit : float
        ``lim_{k->inf} max_phi Re lambda`` (gamma0): ``+inf`` ill-posed, ``-inf`` when short waves decay,
        finite for ``A = 0, t0 > 0``.
    bounded : bool
        ``sup Re lambda < inf`` over all k and phi.
    sup_growth_rate : float
        ``sup_{k, phi} Re lambda`` (units gamma0; ``inf`` when unbounded).
    k_at_sup : float
        Where it is attained, 1/d (``0``: as ``k -> 0``; ``inf``: as ``k -> inf``).
    phi_at_sup_deg : float
        Direction of the wave vector there, degrees from the flow direction, in [0, 180).
    long_wave_rate : float
        ``max_phi Re lambda`` as ``k -> 0`` (the frozen base shear's inviscid rate, >= 1/2).
    peak_growth_rate, k_at_peak : float or None
        The finite-wavelength instability: the largest interior local maximum over k of
        ``max_phi Re lambda`` (gamma0, 1/d), None if the envelope has none (it then falls from k -> 0).
    nonlocal_bound : float or None
        The leading-order supremum ``(mu kappa/(epsilon nu A^2)) max (sqrt Q - sqrt D)^2/D1`` for
        ``A > 0, t0 = 0`` (:func:`nonlocal_bound`), else None.
    A, t0 : float
        The model (``A = 0, t0 = 0``: local mu(I); ``t0`` in ``d sqrt(rho_s/p0)``).
    rheology : Rheology or None
        The law; ``tol`` the tolerance asked.  The record describes both under ``parameters``
        with ``I``, ``A``, ``t0`` (:func:`~ngf_spectral.model.wellposedness.describe_shear_question`): it recomputes.
    N : int
        Grid points of the search (k x phi).
    converged, message, error_estimate :
        ``error_estimate``: relative error of ``sup_growth_rate`` (two refinements' difference plus round-off).
    """

    rheology_name: str
    I: float
    mu: float
    nu: float
    C: float
    well_posed_local: bool
    hadamard_rate: float
    short_wave_limit: float
    bounded: bool
    sup_growth_rate: float
    k_at_sup: float
    phi_at_sup_deg: float
    long_wave_rate: float
    peak_growth_rate: float | None
    k_at_peak: float | None
    nonlocal_bound: float | None
    A: float
    t0: float
    version: str = __version__
    rheology: Rheology | None = field(default=None, repr=False)
    tol: float = 1e-9

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The generic split (``tol`` under ``parameters`` only); ``parameters``: the question."""
        return shear_record_parts(self, self.rheology, ("tol",), I=self.I, A=self.A, t0=self.t0, tol=self.tol)


_PHI_GRID = np.linspace(0.0, math.pi, 181, endpoint=False)


def _argmax_phi(f: np.ndarray) -> tuple[float, float]:
    """Max over the phi grid of f(phi), refined by a parabola through the three best points."""
    j = int(np.argmax(f))
    n = f.size
    fm, f0, fp = f[(j - 1) % n], f[j], f[(j + 1) % n]
    h = _PHI_GRID[1] - _PHI_GRID[0]
    den = fm - 2 * f0 + fp
    shift = 0.5 * (fm - fp) / den if den < 0 else 0.0
    return float(f0 - 0.25 * (fm - fp) * shift), float((_PHI_GRID[j] + shift * h) % math.pi)


def well_posedness(rheology: Rheology, I: float, *, A: float | None = None, t0: float = 0.0,
                   tol: float = 1e-9) -> WellPosedness:
    """Well-posedness and the supremum of the growth rate at inertial number ``I``.

    Parameters
    ----------
    rheology : Rheology
        Any rheology with :meth:`~ngf_spectral.model.rheology.Rheology.I_loc_derivative`.
    I : float
        Inertial number of the base shear, > 0.
    A : float, optional
        Nonlocal amplitude (default the material's); ``A = 0`` with ``t0 = 0`` is local mu(I).
    t0 : float
        Fluidity time in ``d sqrt(rho_s/p0)`` (``t0 gamma0 = t0 I``); 0 slaves the fluidity.
    tol : float
        Relative tolerance of the supremum.

    The supremum is searched on a log-spaced k grid spanning the problem's scales, three decades
    either side, x 180 directions (the scales: ``sqrt(epsilon/mu)``, ``sqrt(kappa/nu)/A``
    and, for ``t0 > 0``, ``sqrt(epsilon kappa/(mu nu T))``), refined by zooming grids in
    (log k, phi) (each 5 times finer; the last two rounds' difference is the error); the ends of the k
    range are the analytic limits (:func:`short_wave_asymptote`, the ``k -> 0`` limit).
    """
    tol = check.tolerance("tol", tol)
    state = shear_state(rheology, I, A=A, t0=t0)
    a2, a0 = short_wave_asymptote(state, _PHI_GRID)
    hadamard, phi_h = _argmax_phi(a2)
    if state.local:
        # the Hadamard coefficient vanishes with C; its refined maximum is the sharper test
        fine = np.linspace(phi_h - 0.02, phi_h + 0.02, 401)
        hadamard = float(np.max(short_wave_asymptote(state, fine)[0]))
    hadamard += 0.0  # -0.0 (the fluidity branch's -A^2/T at A = 0) prints as 0
    bounded = not hadamard > 0.0
    if hadamard > 0.0:
        short = math.inf
    elif hadamard < 0.0:
        short = -math.inf
    else:
        short = float(np.max(a0[a2 == 0.0])) if np.any(a2 == 0.0) else float(np.max(a0))
    k_small = 1e-8 * min(1.0, math.sqrt(state.epsilon / state.mu))
    long_wave, _ = _argmax_phi(leading_growth_rate(state, k_small, _PHI_GRID))
    bound = nonlocal_bound(state)[0] if (state.A > 0.0 and state.T == 0.0 and state.C > 0.0) else (
        0.0 if state.A > 0.0 and state.T == 0.0 else None)
    common = dict(rheology_name=state.rheology_name, I=state.I, mu=state.mu, nu=state.nu, C=state.C,
                  well_posed_local=bool(state.C <= 0.0), hadamard_rate=hadamard, short_wave_limit=short,
                  bounded=bounded, long_wave_rate=long_wave, nonlocal_bound=bound, A=state.A, t0=float(t0),
                  rheology=rheology, tol=tol)
    if not bounded:
        return WellPosedness(**common, sup_growth_rate=math.inf, k_at_sup=math.inf,  # type: ignore[arg-type]
                             phi_at_sup_deg=math.degrees(phi_h), peak_growth_rate=None, k_at_peak=None, N=0, converged=True,
                             message=f"Re lambda ~ {hadamard:.6g} k^2 at phi = {math.degrees(phi_h):.4g} deg: "
                                     "ill-posed (growth unbounded)", error_estimate=0.0)
    scales = [math.sqrt(state.epsilon / state.mu)]
    if state.A > 0.0:
        scales.append(math.sqrt(state.kappa / state.nu) / state.A)
    if state.T > 0.0:  # where the momentum branch's mu k^2/epsilon passes the fluidity's kappa/(nu T)
        scales.append(math.sqrt(state.epsilon * state.kappa / (state.mu * state.nu * state.T)))
    k_grid = np.geomspace(1e-3 * min(scales), 1e3 * max(scales), 241)
    rate = leading_growth_rate(state, k_grid[:, None], _PHI_GRID[None, :])
    n_grid = rate.size

    candidates = [(long_wave, 0.0, float(_PHI_GRID[int(np.argmax(leading_growth_rate(state, k_small, _PHI_GRID)))]))]
    if math.isfinite(short):
        candidates.append((short, math.inf, float(_PHI_GRID[int(np.argmax(np.where(a2 == 0.0, a0, -np.inf)))])))

    def rate_at(logk: np.ndarray, ph: np.ndarray) -> np.ndarray:
        return leading_growth_rate(state, np.exp(logk), ph)

    def refine(ik: int, jp: int) -> tuple[float, float, float, float]:
        """An interior maximum, refined by zooming grids: (value, k, phi, relative error).

        Each round evaluates a 21 x 21 grid (vectorised) over +- 10 spacings around the best point
        and shrinks the spacing 5-fold; at a smooth maximum the value's error falls like the
        spacing squared, so the last two rounds' difference bounds it."""
        x, y = math.log(k_grid[ik]), float(_PHI_GRID[jp])
        hx, hy = math.log(k_grid[1] / k_grid[0]), float(_PHI_GRID[1] - _PHI_GRID[0])
        offsets = np.linspace(-10.0, 10.0, 21)
        values: list[float] = []
        for _ in range(14):
            gx, gy = x + hx * offsets[:, None], y + hy * offsets[None, :]
            f = rate_at(np.broadcast_to(gx, (21, 21)), np.broadcast_to(gy, (21, 21)))
            a, b = np.unravel_index(int(np.argmax(f)), f.shape)
            x, y = float(gx[a, 0]), float(gy[0, b])
            values.append(float(f[a, b]))
            hx, hy = hx / 5.0, hy / 5.0
        value = values[-1]
        k_star = math.exp(x)
        roundoff = 64.0 * _EPS * (state.mu * k_star**2 / state.epsilon + 1.0)
        return value, k_star, y % math.pi, (abs(values[-1] - values[-2]) + roundoff) / max(abs(value), 1e-300)

    # the finite-wavelength peak: the largest interior local maximum of max_phi Re lambda(k)
    envelope = rate.max(axis=1)
    interior = np.flatnonzero((envelope[1:-1] > envelope[:-2]) & (envelope[1:-1] >= envelope[2:])) + 1
    peak: tuple[float, float, float, float] | None = None
    if interior.size:
        ip = int(interior[np.argmax(envelope[interior])])
        peak = refine(ip, int(np.argmax(rate[ip])))
    err = 0.0
    if peak is not None:
        candidates.append(peak[:3])
    sup, k_at, phi_at = max(candidates, key=lambda c: c[0])
    if peak is not None and k_at == peak[1]:
        err = peak[3]
    else:
        err = 64.0 * _EPS * (1.0 + abs(sup)) / max(abs(sup), 1e-300)
    where = "as k -> 0" if k_at == 0.0 else ("as k -> inf" if k_at == math.inf else f"at k d = {k_at:.6g}")
    converged = err <= tol
    message = (f"sup Re lambda = {sup:.6g} gamma0 {where}, phi = {math.degrees(phi_at):.4g} deg"
               + ("" if converged else f"; estimated relative error {err:.2g} exceeds tol = {tol:g}"))
    return WellPosedness(**common, sup_growth_rate=sup, k_at_sup=k_at,  # type: ignore[arg-type]
                         phi_at_sup_deg=math.degrees(phi_at),
                         peak_growth_rate=None if peak is None else peak[0],
                         k_at_peak=None if peak is None else peak[1], N=n_grid, converged=converged,
                         message=message, error_estimate=err)


@dataclass(frozen=True, repr=False, eq=False)
class WellPosednessFigure(Result):
    """What the ``wellposedness`` figure shows (headline quantity: the growth-rate envelopes).

    Attributes
    ----------
    I : ndarray
        Inertial numbers of the C(I) panel.
    C_local, C_regularised : ndarray
        Barker & Gray's C (Eq. 3.9) of Jop's law and of the regularised law.
    I_min, I_max : float
        The window of Jop's law; ``I_min_regularised`` is the regularised law's lower end (0).
    k : ndarray
        Wavenumbers of the dispersion panels, 1/d.
    I_cases : tuple of float
        The inertial numbers of the dispersion panels.
    envelopes : mapping "model@I" -> ndarray
        ``max_phi Re lambda(k)`` (units gamma0) for the models "local", "regularised" (both A = 0,
        t0 = 0) and "ngf" (Jop's law, the material's A, t0 = 0).
    A : float
        NGF's amplitude.
    N, converged, message, error_estimate :
        The report (closed forms: ``N`` the grid size, round-off relative to the rates).
    """

    I: np.ndarray
    C_local: np.ndarray
    C_regularised: np.ndarray
    I_min: float
    I_max: float
    I_min_regularised: float
    k: np.ndarray
    I_cases: tuple[float, ...]
    envelopes: dict[str, np.ndarray]
    A: float
    version: str = __version__


def wellposedness_figure_data(rheology: Rheology | None = None, I_cases: tuple[float, ...] = (0.005, 0.1, 2.0),
                              *, small: bool = False) -> WellPosednessFigure:
    """C(I) of Jop's and the regularised law, and ``max_phi Re lambda(k)`` of local mu(I), regularised mu(I)
    and NGF at the ``I_cases`` (default: ill-posed at low I, well-posed, ill-posed at high I)."""
    from ngf_spectral.model.barker_gray import RegularisedRheology
    from ngf_spectral.model.rheology import GLASS_BEADS, JopRheology
    from ngf_spectral.model.wellposedness import well_posed_window

    jop = JopRheology(GLASS_BEADS) if rheology is None else rheology
    reg = RegularisedRheology(jop.material)
    I = np.geomspace(1e-4, 10.0, 120 if small else 400)
    k = np.geomspace(1e-3, 1e2, 80 if small else 300)
    phi = np.linspace(0.0, math.pi, 90 if small else 360, endpoint=False)
    window, reg_window = well_posed_window(jop), well_posed_window(reg)
    envelopes: dict[str, np.ndarray] = {}
    for i in I_cases:
        for name, law, amp in (("local", jop, 0.0), ("regularised", reg, 0.0), ("ngf", jop, None)):
            st = shear_state(law, i, A=amp)
            envelopes[f"{name}@{i:g}"] = leading_growth_rate(st, k[:, None], phi[None, :]).max(axis=1)
    assert window.I_min is not None and window.I_max is not None and reg_window.I_min is not None
    return WellPosednessFigure(I, local_criterion(jop, I).C, local_criterion(reg, I).C, window.I_min,
                               window.I_max, reg_window.I_min, k, tuple(I_cases), envelopes, jop.material.A,
                               N=I.size + k.size * phi.size, converged=True, message="closed forms",
                               error_estimate=window.error_estimate)
