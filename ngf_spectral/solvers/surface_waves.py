"""Inertial free-surface linear stability of a steady layer on an incline (issue 22).

The flow
--------
Lengths in ``d``, velocities in ``sqrt(G d)``, time in ``sqrt(d/G)``, stresses in
``rho_s G d``; ``x`` downslope, ``z`` the depth below the free surface (0 at the
surface, ``H`` at the base, as everywhere in the toolkit).  With ``rho = phi rho_s``::

    phi (u_t + u . grad u) = -grad p + div sigma' + phi (sin theta, cos theta),   div u = 0,

and one of three closures of the deviatoric stress ``sigma'``:

``"ngf"``
    ``sigma' = 2 (p/g) D`` with the fluidity ``g`` obeying the unified equation
    (docs/design.md, section 1) with ``mu = gammadot/g`` and ``p`` dynamic and ``g``
    advected: ``T0 (g_t + u . grad g) = A^2 lap g + k(mu) g (I_loc(mu) - I)``,
    ``I = gammadot/sqrt(p)``, ``T0 = t0/sqrt(d/G)``.
``"local"``
    Jop's local law ``sigma' = 2 mu(I) p D / gammadot`` (no fluidity).
``"newtonian"``
    ``sigma' = 2 eta D`` with a constant viscosity (the verification film).

The base state is the steady flow ``U(z)``, ``P = phi cos theta (z + z_top)``,
``tau = -tan theta P``; the free surface carries the weight of the ``z_top``
overburden, a fixed traction vector ``(tan theta, 1) P_top`` that the waves do not
perturb (docs/design.md, section 7).

The linear problem
------------------
Perturbations ``~ exp(i k x + lambda t)`` of ``(u, v, p, g)`` (``v`` the velocity
along ``+z``, i.e. into the layer) and of the surface height ``h`` (surface at
``z = -h``).  With ``T`` the perturbation of the shear stress ``sigma'_xz``, ``N`` that of
the total normal stress ``-p + sigma'_zz``, ``E = u_z + i k v`` the perturbation of
the strain (``gammadot' = -E`` since ``U_z < 0``) and ``eta_n`` the viscosity of
the normal stresses, the first-order system is ::

    v_z = -i k u
    u_z = E - i k v,                E = e_T T + e_p p + e_g g,   p = -N - 2 i k eta_n u
    T_z = phi_i (lambda + i k U) u + phi_i U_z v - i k N + 4 k^2 eta_n u
    N_z = phi_i (lambda + i k U) v - i k T
    g_z = w
    A^2 w_z = T0 (lambda + i k U) g + T0 G_z v + A^2 k^2 g - F'

with ``phi_i`` the inertial density (``phi``; 0 for the quasi-static limit) and ``F'`` the
linearised source ``k(mu) g (I_loc(mu) - I)``, or the general ``g sigma(mu, I)`` of a rheology
with its own local term (:class:`SourceRate`; :func:`fluidity_source_coefficients`).
Boundary conditions: at the base ``u = v = 0`` and the problem's fluidity condition;
at the displaced surface ::

    T(0) = -h (phi sin theta - i k P_top),      N(0) = -h (phi cos theta - i k tan theta P_top),
    lambda h + i k U(0) h + v(0) = 0,           c_g (g - h G_z) - c_n (w - h G_zz) = 0 at z = 0,

(the kinematic condition and the base-state gradient terms of the Taylor shift to
``z = -h``).  At ``z_top = 0`` (NGF) the unknowns are the surface-following ``q - h dQ0/dz``
instead (:func:`translation_mode`; the Eulerian ``w`` is infinite at an exact surface).  ``symbolic/surface_waves.py`` derives the same rows from the full
equations with SymPy and the tests compare them with these matrices.

The discretisation
------------------
Each equation ``f_z = RHS`` is collocated as ``f_y = z_y RHS`` on the pieces of the
steady solver's grid (rectangular collocation: ``n_j`` first-kind points per piece for
``n_j + 1`` nodal values), the boundary conditions and the continuity of every field
across interfaces are extra rows, and the unknown ``h`` closes the system: ``A q =
lambda B q`` with ``B`` singular (the rows without ``lambda``).  The ``"sqrt"`` map
keeps ``z_y/sqrt(P)`` finite, so the local law converges spectrally at ``z_top = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from ngf_spectral import validation as check
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.local_term import LocalTerm, QuadraticLocalTerm
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC
from ngf_spectral.model.rheology import Rheology
from ngf_spectral.spectral.grid import DepthMap, LayerGrid
from ngf_spectral.spectral.piecewise import PiecewiseChebyshev

__all__ = ["WaveBase", "newtonian_base", "ngf_base", "local_base", "assemble", "translation_mode", "Pencil", "long_wave_coefficients",
           "long_wave_pencil", "fluidity_source_coefficients", "rheology_derivative", "SourceRate", "FIELDS"]

#: The unknown fields of the first-order system, in the order of the unknown vector.
FIELDS: tuple[str, ...] = ("u", "v", "T", "N", "g", "w")


def rheology_derivative(f: Any, mu: float, lo: float, hi: float) -> float:
    """``f'(mu)`` by the fourth-order central difference, with a step inside ``(lo, hi)``.

    The rheology interface gives ``I_loc`` and ``k`` only (a user's class as well);
    the step ``1e-3`` of the distance to the ends balances truncation (``h^4``) and
    rounding (``eps/h``): about 1e-11 relative for the built-in laws (tested against
    their closed forms).
    """
    span = min(mu - lo, hi - mu) if math.isfinite(hi) else mu - lo
    h = 1e-3 * min(span, max(abs(mu), 1e-3))
    vals = [float(np.asarray(f(mu + s * h))) for s in (-2.0, -1.0, 1.0, 2.0)]
    return (vals[0] - 8.0 * vals[1] + 8.0 * vals[2] - vals[3]) / (12.0 * h)


@dataclass(frozen=True, eq=False)
class SourceRate:
    """The fluidity source per unit fluidity, ``F = g sigma(mu, I)``, read from a rheology's steady
    local term (the general form the wave problem linearises; docs/design.md, section 7).

    A steady local term at angle ``theta`` is ``f(g, s) = F/A^2`` with ``I = c_I g/s``,
    ``c_I = mu/sqrt(phi cos theta)`` (the stresses of Eq. 9), so ``sigma(mu, I) = A^2 f(I/c_I, 1)
    / (I/c_I)`` (``A^2 df/dg (0, 1)`` at ``I = 0``) and ``I sigma_I = A^2 df/dg - sigma``.
    ``sigma_mu`` at fixed ``I`` is the fourth-order difference over the terms of neighbouring
    angles (step ``1e-3`` of the distance to 0 and ``mu_max``, as :func:`rheology_derivative`).
    Jop's ``k(mu) (I_loc(mu) - I)`` and the velocity-weakening ``Pf(mu, I) (mu - mu_loc(I))`` are
    both of this form.

    Parameters
    ----------
    term_at : callable
        ``theta_deg -> LocalTerm`` (``Rheology.local_term``, or the quadratic of
        ``Rheology.steady_coefficients``).
    A, phi, mu_max : float
        The material's nonlocal amplitude and packing fraction; the largest friction of the law.
    """

    term_at: Callable[[float], LocalTerm]
    A: float
    phi: float
    mu_max: float

    @classmethod
    def of(cls, rheology: Rheology, theta_deg: float) -> SourceRate:
        """The rheology's local term (its own, or the quadratic ``a g - b g^2/s``), checked to be of the
        form ``g sigma(mu, c_I g/s)`` at ``theta_deg`` (one-line ValueError otherwise)."""
        def quadratic(th: float) -> LocalTerm:
            return QuadraticLocalTerm(*rheology.steady_coefficients(th))

        own = rheology.local_term(theta_deg)
        m = rheology.material
        src = cls(quadratic if own is None else rheology.local_term, m.A, m.phi, rheology.mu_max)  # type: ignore[arg-type]
        term = src.term_at(theta_deg)
        g = np.array([1e-3, 1e-1, 1.0])
        one, two = np.asarray(term.value(g, np.ones(3))), 0.5 * np.asarray(term.value(2.0 * g, np.full(3, 2.0)))
        if not np.allclose(one, two, rtol=1e-10, atol=1e-300):
            raise ValueError(f"rheology = {rheology.name!r}: its local term is not of the form g sigma(mu, I) with "
                             "I = mu g / sqrt(P), which the wave problem linearises")
        return src

    def _c_I(self, mu: float) -> float:
        return mu / math.sqrt(self.phi * math.cos(math.atan(mu)))

    def value(self, mu: float, I: np.ndarray) -> np.ndarray:
        """``sigma(mu, I)`` at ``I >= 0``."""
        term = self.term_at(math.degrees(math.atan(mu)))
        I = np.asarray(I, dtype=float)
        g = I / self._c_I(mu)
        pos = g > 0
        out = np.empty_like(g)
        out[pos] = np.asarray(term.value(g[pos], np.ones(int(np.count_nonzero(pos))))) / g[pos]
        rest = int(np.count_nonzero(~pos))
        out[~pos] = np.asarray(term.dg(np.zeros(rest), np.ones(rest)))
        return self.A**2 * out

    def d_mu(self, mu: float, I: np.ndarray) -> np.ndarray:
        """``d sigma/d mu`` at fixed ``I``."""
        span = min(mu, self.mu_max - mu) if math.isfinite(self.mu_max) else mu
        h = 1e-3 * min(span, max(abs(mu), 1e-3))
        v = [self.value(mu + k * h, I) for k in (-2.0, -1.0, 1.0, 2.0)]
        return (v[0] - 8.0 * v[1] + 8.0 * v[2] - v[3]) / (12.0 * h)

    def I_d_I(self, mu: float, G: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``I d sigma/d I`` at the base state ``(G, s)`` of the angle ``arctan mu``: ``A^2 df/dg - sigma``."""
        term = self.term_at(math.degrees(math.atan(mu)))
        return self.A**2 * np.asarray(term.dg(G, s)) - self.value(mu, self._c_I(mu) * G / s)


@dataclass(frozen=True)
class WaveBase:
    """The base state and closure of a wave problem, as functions of depth.

    Build it with :func:`newtonian_base`, :func:`ngf_base` or :func:`local_base`.
    All quantities are in the units of the module docstring.  The eigenproblem is posed on
    ``grid`` and on a coarser copy (degrees times 2/3) for the error estimate.

    Attributes
    ----------
    kind : {"newtonian", "ngf", "local"}
    theta_deg, H, z_top, phi : float
    grid : LayerGrid
        The grid of the base state (the steady solver's for NGF).
    surface, base : RobinBC
        Fluidity conditions (NGF only).
    params : dict
        Closure constants: ``eta`` (Newtonian); ``A, k, I_loc, dk, dI_loc`` (NGF with the source
        ``k(mu) g (I_loc(mu) - I)``; ``A`` only with another local term); ``I, mu_I`` (local).
    base_g, base_w : ndarray or None
        The NGF base state's nodal ``g`` and ``g_z`` on ``grid``.
    source : SourceRate or None
        NGF with a rheology's own local term (e.g. velocity weakening): the general source
        ``g sigma(mu, I)`` the linearisation reads instead of ``k, I_loc`` and their slopes.
    """

    kind: str
    theta_deg: float
    H: float
    z_top: float
    phi: float
    grid: LayerGrid
    surface: RobinBC = NEUMANN
    base: RobinBC = DIRICHLET
    params: dict[str, float] = field(default_factory=dict)
    base_g: np.ndarray | None = None
    base_w: np.ndarray | None = None
    problem: FluidityProblem | None = None
    source: SourceRate | None = None

    @property
    def mu(self) -> float:
        return math.tan(math.radians(self.theta_deg))

    @property
    def P_top(self) -> float:
        return self.phi * math.cos(math.radians(self.theta_deg)) * self.z_top

    def pressure(self, z: np.ndarray) -> np.ndarray:
        return self.phi * math.cos(math.radians(self.theta_deg)) * (np.asarray(z, dtype=float) + self.z_top)

    # -- the base flow at any depths ---------------------------------------------------
    def fluidity(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G, G_z, G_zz`` at depths ``z`` (NGF; G_zz from the steady equation, inf at z = 0 if z_top = 0)."""
        assert self.base_g is not None and self.base_w is not None and self.problem is not None
        z = np.atleast_1d(np.asarray(z, dtype=float))
        G = self.grid.evaluate(self.base_g, z)
        Gz = self.grid.evaluate(self.base_w, z)
        s = np.sqrt(z + self.z_top)
        pr = self.problem
        with np.errstate(divide="ignore"):  # G_zz ~ z^(-1/2) is infinite at an exact surface (z_top = 0)
            f = pr.local.value(G, s) if pr.local is not None else pr.a * G - pr.b * G * G / s
        return G, Gz, -np.asarray(f, dtype=float)

    def velocity(self, z: np.ndarray) -> np.ndarray:
        """``U(z)`` (no slip at the base)."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        c = math.cos(math.radians(self.theta_deg))
        if self.kind == "newtonian":
            return self.phi * math.sin(math.radians(self.theta_deg)) / (2 * self.params["eta"]) * (
                (self.H + self.z_top) ** 2 - (z + self.z_top) ** 2)
        if self.kind == "local":
            return self.params["I"] * math.sqrt(self.phi * c) * (2.0 / 3.0) * (
                (self.H + self.z_top) ** 1.5 - (z + self.z_top) ** 1.5)
        assert self.base_g is not None
        U = self.mu * self.grid.integral_to_base(self.base_g)
        return self.grid.evaluate(U, z)

    def shear(self, z: np.ndarray) -> np.ndarray:
        """``U_z`` (negative: the velocity grows towards the surface)."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        if self.kind == "newtonian":
            return -self.phi * math.sin(math.radians(self.theta_deg)) / self.params["eta"] * (z + self.z_top)
        if self.kind == "local":
            return -self.params["I"] * np.sqrt(self.pressure(z))
        return -self.mu * self.fluidity(z)[0]

    def flux(self) -> float:
        """``int_0^H U dz`` (= mean velocity times H)."""
        w = self.grid.quadrature_weights
        return float(w @ self.velocity(self.grid.z))

    def mean_velocity(self) -> float:
        return self.flux() / self.H

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "theta_deg": self.theta_deg, "H_over_d": self.H,
                               "z_top": self.z_top, "phi": self.phi}
        if self.kind == "ngf":
            out.update(surface=self.surface.name, base=self.base.name)
        out.update({k: v for k, v in self.params.items() if k in ("eta", "A")})
        return out


def _single_piece_grid(H: float, z_top: float, n: int, coordinate: str) -> LayerGrid:
    return LayerGrid(PiecewiseChebyshev([0.0, 1.0], n), DepthMap(H, z_top, coordinate))


def newtonian_base(theta_deg: float, H: float, eta: float, *, phi: float = 1.0, n: int = 30) -> WaveBase:
    """A Newtonian film of viscosity ``eta`` (semi-parabolic ``U``; ``Re = U_mean H phi/eta``)."""
    theta = check.in_range("theta_deg", theta_deg, 0.0, 90.0, lo_open=True, hi_open=True)
    H = check.positive("H", H)
    eta = check.positive("eta", eta)
    return WaveBase("newtonian", theta, H, 0.0, check.positive("phi", phi),
                    _single_piece_grid(H, 0.0, n, "linear"), params={"eta": eta})


def local_base(rheology: Rheology, theta_deg: float, H: float, *, z_top: float = 0.5, n: int = 30) -> WaveBase:
    """The Bagnold flow of the local law ``mu(I)`` of ``rheology`` (``I = I_loc(tan theta)`` uniform).

    The sqrt map makes ``U`` (``~ (z + z_top)^(3/2)``) a polynomial, so ``n = 30`` is ample.
    """
    theta = check.angle_deg("theta_deg", theta_deg)
    mu = math.tan(math.radians(theta))
    lo, hi = rheology.theta_range_deg
    if not lo < theta < hi:
        raise ValueError(f"theta_deg = {theta!r} is outside the flowing range ({lo:.6g}, {hi:.6g}) deg of the "
                         f"local {rheology.name} law")
    I = float(rheology.I_loc(mu))
    dI = rheology_derivative(rheology.I_loc, mu, rheology.mu_min, rheology.mu_max)
    return WaveBase("local", theta, check.positive("H", H), check.nonnegative("z_top", z_top),
                    rheology.material.phi, _single_piece_grid(H, z_top, n, "sqrt"),
                    params={"I": I, "mu_I": 1.0 / dI})


def ngf_base(rheology: Rheology, theta_deg: float, problem: FluidityProblem, grid: LayerGrid,
             g: np.ndarray, w: np.ndarray) -> WaveBase:
    """The NGF base state from the steady solver's state (nodal ``g``, ``g_z`` on ``grid``)."""
    theta = check.angle_deg("theta_deg", theta_deg)
    mu = math.tan(math.radians(theta))
    if rheology.local_term(theta) is not None:  # not k(mu) g (I_loc - I): the general source g sigma(mu, I)
        return WaveBase("ngf", theta, problem.H, problem.z_top, rheology.material.phi, grid,
                        surface=problem.surface, base=problem.base, params={"A": rheology.material.A},
                        base_g=np.asarray(g, dtype=float), base_w=np.asarray(w, dtype=float), problem=problem,
                        source=SourceRate.of(rheology, theta))
    k = float(rheology.k(mu))
    I_loc = float(rheology.I_loc(mu))
    dk = rheology_derivative(rheology.k, mu, rheology.mu_min, rheology.mu_max)
    dI = rheology_derivative(rheology.I_loc, mu, rheology.mu_min, rheology.mu_max)
    return WaveBase("ngf", theta, problem.H, problem.z_top, rheology.material.phi, grid,
                    surface=problem.surface, base=problem.base,
                    params={"A": rheology.material.A, "k": k, "I_loc": I_loc, "dk": dk, "dI_loc": dI},
                    base_g=np.asarray(g, dtype=float), base_w=np.asarray(w, dtype=float), problem=problem)


# -- the operator --------------------------------------------------------------------------
def _coefficients(base: WaveBase, grid: LayerGrid) -> dict[str, Any]:
    """The z_y-weighted coefficients of the first-order system at the collocation points, and the
    other parts of :func:`assemble` that do not depend on ``k`` (the fluidity source's
    linearisation, the base state at the surface): the same for every wavenumber, so that a
    :class:`Pencil` evaluates them once for its three."""
    z = np.asarray(grid.z_t)
    zy = np.asarray(grid.zy_t)
    P = base.pressure(z)
    mu = base.mu
    out: dict[str, Any] = {"zy": zy, "U": base.velocity(z), "Uz": base.shear(z)}
    if base.kind == "newtonian":
        eta = base.params["eta"]
        out.update(eta_n=np.full_like(z, eta), zy_eT=zy / eta, zy_ep=np.zeros_like(z), zy_eg=np.zeros_like(z))
    elif base.kind == "local":
        I, mu_I = base.params["I"], base.params["mu_I"]
        c = math.sqrt(base.phi * math.cos(math.radians(base.theta_deg)))
        zy_rsq = np.asarray(grid.zy_rsq_t)  # z_y / sqrt(z + z_top), finite on the sqrt map
        zy_inv_eta_s = zy_rsq / (mu_I * c)  # eta_s = mu_I sqrt(P)
        out.update(eta_n=mu * np.sqrt(P) / I, zy_eT=zy_inv_eta_s, zy_ep=(mu - 0.5 * mu_I * I) * zy_inv_eta_s,
                   zy_eg=np.zeros_like(z))
    else:
        G, Gz, _ = base.fluidity(z)
        out.update(eta_n=P / np.where(G > 0, G, np.inf), zy_eT=zy * G / P, zy_ep=zy * mu * G / P,
                   zy_eg=np.full_like(z, -mu) * zy, G=G, Gz=Gz, P=P)
        out["source"] = fluidity_source_coefficients(base, G, P)
        if base.z_top > 0.0:
            _, Gz0, Gzz0 = base.fluidity(np.array([0.0]))
            out["surface_Gz_Gzz"] = (float(Gz0[0]), float(Gzz0[0]))
    out["U0"] = float(base.velocity(np.array([0.0]))[0])
    return out


def fluidity_source_coefficients(base: WaveBase, G: np.ndarray, P: np.ndarray) -> dict[str, np.ndarray]:
    """``F' = c_E E + c_g g + c_p p`` of the source ``F = k(mu) g (I_loc(mu) - I)`` (or of the general
    ``g sigma(mu, I)`` of ``base.source``: ``c_E = -sigma_mu - G sigma_I/sqrt(P)``, ``c_g = sigma -
    mu sigma_mu``, ``c_p = -mu G^2 sigma_I/(2 P^(3/2))``).

    ``mu' = (gammadot' - mu g)/G``, ``gammadot' = -E``, ``I' = gammadot'/sqrt(P) - mu G p/(2 P^(3/2))``,
    ``F_mu = G xi`` with ``xi = k'(I_loc - I) + k I_loc'``: the ``1/G`` of ``mu'`` cancels (G = 0 at a
    Dirichlet base is harmless).
    """
    pr = base.params
    mu = base.mu
    if base.source is not None:
        # F = g sigma(mu, I): F' = sigma g + G (sigma_mu mu' + sigma_I I'); with I0 = mu G/sqrt(P),
        # G sigma_I / sqrt(P) = (I sigma_I)/mu and G^2 mu sigma_I/(2 P^1.5) = (I sigma_I) G/(2P)
        s = np.sqrt(P / (base.phi * math.cos(math.radians(base.theta_deg))))
        sig = base.source.value(mu, mu * G / np.sqrt(P))
        sig_mu = base.source.d_mu(mu, mu * G / np.sqrt(P))
        i_sig_i = base.source.I_d_I(mu, G, s)
        return {"E": -sig_mu - i_sig_i / mu, "g": sig - mu * sig_mu, "p": -i_sig_i * G / (2.0 * P)}
    I0 = mu * G / np.sqrt(P)
    xi = pr["dk"] * (pr["I_loc"] - I0) + pr["k"] * pr["dI_loc"]
    return {"E": -xi + pr["k"] * G / np.sqrt(P), "g": -xi * mu + pr["k"] * (pr["I_loc"] - I0),
            "p": pr["k"] * mu * G * G / (2.0 * P ** 1.5)}


def translation_mode(base: WaveBase, grid: LayerGrid) -> np.ndarray:
    """``d = dQ0/dz`` of the base state at the nodes of ``grid``, in the layout of the unknowns.

    The base state moved down by ``h`` is ``Q0 + h d``; it solves the bulk equations at
    ``k = 0`` exactly (they do not depend on ``z``), so ``q = q~ + h d`` is the perturbation
    split into the translation and the part ``q~`` measured from the moved surface (the
    surface-following unknowns of :func:`assemble`).  ``d_u = -mu G``, ``d_T = -phi sin
    theta``, ``d_N = -phi cos theta``, ``d_g = G_z``; the ``w`` part ``G_zz`` is left 0 (it
    enters no row that depends on ``k`` or ``lambda``; at ``z_top = 0`` it is infinite at
    the surface, ``~ z^(-1/2)``), and so is ``h``'s.  NGF only.
    """
    assert base.base_g is not None and base.base_w is not None and base.kind == "ngf"
    S = grid.S
    th = math.radians(base.theta_deg)
    z = np.asarray(grid.z)
    d = np.zeros(6 * S + 1)
    d[0:S] = -base.mu * base.grid.evaluate(base.base_g, z)
    d[2 * S:3 * S] = -base.phi * math.sin(th)
    d[3 * S:4 * S] = -base.phi * math.cos(th)
    d[4 * S:5 * S] = base.grid.evaluate(base.base_w, z)
    return d


def assemble(base: WaveBase, grid: LayerGrid, k: float, *, t0: float = 1.0, inertia: float | None = None,
             surface_following: bool | None = None, coefficients: Mapping[str, Any] | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of ``A q = lambda B q`` at wavenumber ``k`` (units 1/d) on ``grid``.

    ``q`` holds the nodal values of the fields (:data:`FIELDS`: u, v, T, N, and g, w for
    NGF) piece after piece, then ``h``.  ``t0`` is ``T0 = t0/sqrt(d/G)`` (0: the fluidity
    slaved); ``inertia`` the density of the acceleration terms (default ``phi``; 0 is the
    quasi-static limit).

    ``surface_following`` (NGF; default: at ``z_top = 0`` only) poses the problem for
    ``q~ = q - h d`` (:func:`translation_mode`) instead of the Eulerian ``q``: the surface
    conditions then hold at ``z = 0`` with no Taylor shift, and the bulk rows get the
    ``h`` column ``(A(k) - A(0)) d`` and ``B d`` (``A(0) d = 0`` used exactly).  At an exact
    surface the Eulerian ``w`` holds ``h G_zz ~ z^(-1/2)`` (the base state ``G0 + c z^(3/2)``
    moved by ``h``) and the source rows terms ``~ z^(-3/2)`` that cancel only in the limit;
    ``q~`` is regular (docs/design.md, section 7).

    ``coefficients``: the base state's parts on ``grid`` that do not depend on ``k``, from an
    earlier call for the same ``base`` and ``grid`` (:class:`Pencil` passes them between its
    three wavenumbers); computed here if not given.
    """
    if surface_following is None:
        surface_following = base.kind == "ngf" and base.z_top == 0.0
    c = _coefficients(base, grid) if coefficients is None else coefficients
    if surface_following:
        if base.kind != "ngf":
            raise ValueError(f"surface_following applies to the NGF wave problem only, not {base.kind!r}")
        return _assemble_following(base, grid, k, t0=t0, inertia=inertia, coefficients=c)
    ngf = base.kind == "ngf"
    m = 6 if ngf else 4
    S, R = grid.S, grid.P.shape[0]
    Pm, PD = np.asarray(grid.P), np.asarray(grid.PD)
    n_unk = m * S + 1
    A = np.zeros((n_unk, n_unk), dtype=complex)
    B = np.zeros((n_unk, n_unk), dtype=complex)
    zy = c["zy"]
    phi_i = base.phi if inertia is None else float(inertia)
    ik = 1j * k
    iu, iv, iT, iN, ig, iw = (slice(j * S, (j + 1) * S) for j in range(6))

    def put(M: np.ndarray, row: int, col: slice, coef: np.ndarray | complex, op: np.ndarray = Pm) -> None:
        M[row * R:(row + 1) * R, col] += np.asarray(coef)[:, None] * op if np.ndim(coef) else coef * op

    def zeros() -> np.ndarray:
        return np.zeros(R)

    # row 0: v_y = z_y (-i k u)
    put(A, 0, iv, 1.0, PD)
    put(A, 0, iu, ik * zy)
    # row 1: u_y = z_y (e_T T + e_p p + e_g g - i k v), p = -N - 2 i k eta_n u
    put(A, 1, iu, 1.0, PD)
    put(A, 1, iT, -c["zy_eT"])
    put(A, 1, iN, c["zy_ep"])
    put(A, 1, iu, c["zy_ep"] * 2 * ik * c["eta_n"])
    put(A, 1, iv, ik * zy)
    # row 2: T_y = z_y (phi_i (lambda + i k U) u + phi_i U_z v - i k N + 4 k^2 eta_n u)
    put(A, 2, iT, 1.0, PD)
    put(A, 2, iu, -zy * (phi_i * ik * c["U"] + 4 * k * k * c["eta_n"]))
    put(A, 2, iv, -zy * phi_i * c["Uz"])
    put(A, 2, iN, ik * zy)
    put(B, 2, iu, zy * phi_i)
    # row 3: N_y = z_y (phi_i (lambda + i k U) v - i k T)
    put(A, 3, iN, 1.0, PD)
    put(A, 3, iv, -zy * phi_i * ik * c["U"])
    put(A, 3, iT, ik * zy)
    put(B, 3, iv, zy * phi_i)
    if ngf:
        T0 = float(t0)
        A2 = base.params["A"] ** 2
        put(A, 1, ig, -c["zy_eg"])
        # row 4: g_y = z_y w
        put(A, 4, ig, 1.0, PD)
        put(A, 4, iw, -zy)
        # row 5: A^2 w_y = z_y (T0 (lambda + i k U) g + T0 G_z v + A^2 k^2 g - F')
        src = c["source"]
        # E = e_T T + e_p p + e_g g with p = -N - 2 i k eta_n u (the z_y factor is in the e's)
        eT, ep, eg = c["zy_eT"], c["zy_ep"], c["zy_eg"]
        put(A, 5, iw, A2, PD)
        put(A, 5, ig, -zy * (T0 * ik * c["U"] + A2 * k * k) + src["E"] * eg + zy * src["g"])
        put(A, 5, iv, -zy * T0 * c["Gz"])
        put(A, 5, iT, src["E"] * eT)
        put(A, 5, iN, -(src["E"] * ep + zy * src["p"]))
        put(A, 5, iu, -(src["E"] * ep + zy * src["p"]) * 2 * ik * c["eta_n"])
        put(B, 5, ig, zy * T0)
    # constraints: continuity of every field across interfaces, then the boundary rows
    row = m * R
    offs = grid.basis.offsets
    for j in range(len(grid.pieces) - 1):
        i_end, i_start = offs[j + 1] - 1, offs[j + 1]
        for f in range(m):
            A[row, f * S + i_end], A[row, f * S + i_start] = 1.0, -1.0
            row += 1
    s0, sH, ih = 0, S - 1, m * S
    th = math.radians(base.theta_deg)
    # base: u = v = 0 (and the fluidity condition, c_g g + c_n dg/dn = 0, outward normal +z)
    A[row, iu.start + sH] = 1.0
    A[row + 1, iv.start + sH] = 1.0
    row += 2
    if ngf:
        cg, cn = base.base.coefficients
        A[row, ig.start + sH], A[row, iw.start + sH] = cg, cn
        row += 1
        # surface: c_g (g - h G_z) + c_n (-(w - h G_zz)) = 0 (outward normal -z), at the displaced surface
        cg, cn = base.surface.coefficients
        A[row, ig.start + s0], A[row, iw.start + s0] = cg, -cn
        if base.z_top > 0.0:  # (the surface-following rows replace these at z_top = 0, where G_zz(0) = inf)
            Gz0, Gzz0 = c["surface_Gz_Gzz"]
            A[row, ih] = -cg * Gz0 + cn * Gzz0
        row += 1
    # surface tractions: T(0) + h (phi sin - i k P_top) = 0, N(0) + h (phi cos - i k tan P_top) = 0
    A[row, iT.start + s0], A[row, ih] = 1.0, base.phi * math.sin(th) - ik * base.P_top
    A[row + 1, iN.start + s0], A[row + 1, ih] = 1.0, base.phi * math.cos(th) - ik * math.tan(th) * base.P_top
    # kinematic: lambda h + i k U(0) h + v(0) = 0
    A[row + 2, iv.start + s0], A[row + 2, ih] = 1.0, ik * c["U0"]
    B[row + 2, ih] = -1.0
    assert row + 3 == n_unk
    return A, B


def _assemble_following(base: WaveBase, grid: LayerGrid, k: float, *, t0: float, inertia: float | None,
                        coefficients: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`assemble` for the surface-following unknowns ``q~ = q - h d`` (NGF)."""
    kw: dict[str, Any] = {"t0": t0, "inertia": inertia, "surface_following": False, "coefficients": coefficients}
    A, B = assemble(base, grid, k, **kw)
    A0, _ = assemble(base, grid, 0.0, **kw)
    d = translation_mode(base, grid)
    S, R = grid.S, grid.P.shape[0]
    ih = 6 * S
    bulk = slice(0, 6 * R)
    # the bulk rows: A(0) d = 0 exactly (translation invariance), so only the k and lambda parts act on h d;
    # d's w part is left 0 -- the columns of w carry neither k nor lambda
    A[bulk, ih] = (A[bulk] - A0[bulk]) @ d
    B[bulk, ih] = B[bulk] @ d
    # the interface rows: d is continuous, its rows stay; the base rows: u~ + h d_u = 0, and the
    # fluidity condition c_g (g~ + h G_z) + c_n (w~ + h G_zz) = 0 at z = H
    row = 6 * R + 6 * (len(grid.pieces) - 1)
    sH = S - 1
    G_H, Gz_H, Gzz_H = (float(a[0]) for a in base.fluidity(np.array([base.H])))
    A[row, ih] = -base.mu * G_H
    cg, cn = base.base.coefficients
    A[row + 2, ih] = cg * Gz_H + cn * Gzz_H
    assert A[row + 2, 4 * S + sH] == cg
    # the surface rows: the fluidity condition c_g g~ - c_n w~ = 0 holds at z = 0 (no shift); the tractions
    # T~(0) - i k P_top h = 0 and N~(0) - i k tan(theta) P_top h = 0 (d_T = -phi sin, d_N = -phi cos cancel
    # the shift terms); the kinematic row has no d (d_v = 0)
    th = math.radians(base.theta_deg)
    A[row + 3, ih] = 0.0
    A[row + 4, ih] = -1j * k * base.P_top
    A[row + 5, ih] = -1j * k * math.tan(th) * base.P_top
    return A, B


def _finite_eigen(A: np.ndarray, B: np.ndarray, vectors: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """All finite eigenvalues of the pencil, decreasing real part (B singular: the infinite ones dropped)."""
    if vectors:
        vals, vecs = sla.eig(A, B)
    else:
        vals, vecs = sla.eig(A, B, right=False), None
    keep = np.isfinite(vals) & (np.abs(vals) < 1e12)
    vals = vals[keep]
    order = np.argsort(-vals.real)
    if vecs is None:
        return vals[order], None
    return vals[order], vecs[:, keep][:, order]


def long_wave_coefficients(base: WaveBase, grid: LayerGrid, *, t0: float = 1.0, inertia: float | None = None
                           ) -> tuple[complex, complex, np.ndarray]:
    """``(lambda_1, lambda_2, q0)`` of ``lambda = lambda_1 k + lambda_2 k^2 + O(k^3)`` on ``grid``.

    A regular perturbation of the discrete eigenproblem in ``k``: ``A(k) = A0 + k A1 +
    k^2 A2`` exactly (the rows are quadratic in ``k``; the three matrices come from
    ``k = 0, +-1``).  At ``k = 0``, ``v = 0`` and the kinematic row is void, so ``A0``
    has the one null vector ``q0`` with ``h = 1``: the change of the base state with
    ``H`` (the layer made thicker by ``h``).  With ``psi`` the left null vector,

        order 1:  A0 q1 = (lambda_1 B - A1) q0,  lambda_1 = psi^H A1 q0 / psi^H B q0,
        order 2:  lambda_2 = psi^H (A1 q1 + A2 q0 - lambda_1 B q1) / psi^H B q0.

    ``lambda_1 = -i c1`` (c1 the long-wave speed), ``lambda_2 = c2`` real.
    """
    p = Pencil(base, grid, t0=t0, inertia=inertia)
    return _long_wave(p.A0, p.A1, p.A2, p.B, grid.N)


def _long_wave(A0: np.ndarray, A1: np.ndarray, A2: np.ndarray, B: np.ndarray, N: int
               ) -> tuple[complex, complex, np.ndarray]:
    # the kinematic row r is void at k = 0 and h (column c) is free: A0 without them is regular,
    # so one LU gives the right null vector (h = 1), the left one (psi_r = 1) and q1 (q1_h = 0)
    n = A0.shape[0]
    r = c = n - 1
    keep = np.arange(n - 1)
    M = A0[np.ix_(keep, keep)]
    lu = sla.lu_factor(M)
    q0 = np.empty(n, dtype=complex)
    q0[keep] = sla.lu_solve(lu, -A0[keep, c])
    q0[c] = 1.0
    psi = np.empty(n, dtype=complex)
    psi[keep] = sla.lu_solve(lu, -A0[r, keep].conj(), trans=2)
    psi[r] = 1.0
    resid = float(np.max(np.abs(psi.conj() @ A0)) / max(float(np.max(np.abs(A0))), 1.0))
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(psi)) and resid < 1e-8):
        raise ConvergenceError(f"the k = 0 operator does not have a simple null vector (left residual {resid:.3g})",
                               N=N)
    den = psi.conj() @ (B @ q0)
    lam1 = (psi.conj() @ (A1 @ q0)) / den
    rhs = (lam1 * B - A1) @ q0
    q1 = np.zeros(n, dtype=complex)
    q1[keep] = sla.lu_solve(lu, rhs[keep])
    lam2 = (psi.conj() @ (A1 @ q1 + A2 @ q0 - lam1 * (B @ q1))) / den
    return complex(lam1), complex(lam2), q0


class Pencil:
    """``A(k) = A0 + k A1 + k^2 A2`` and ``B`` of one base state on one grid (assembled once)."""

    def __init__(self, base: WaveBase, grid: LayerGrid, *, t0: float = 1.0, inertia: float | None = None,
                 surface_following: bool | None = None) -> None:
        self.base, self.grid = base, grid
        if surface_following is None:
            surface_following = base.kind == "ngf" and base.z_top == 0.0
        #: the unknowns are q~ = q - h d (:func:`translation_mode`); :meth:`eulerian` gives q back
        self.surface_following = bool(surface_following)
        kw: dict[str, Any] = {"t0": t0, "inertia": inertia, "surface_following": surface_following,
                              "coefficients": _coefficients(base, grid)}
        A0, self.B = assemble(base, grid, 0.0, **kw)
        Ap, _ = assemble(base, grid, 1.0, **kw)
        Am, _ = assemble(base, grid, -1.0, **kw)
        self.A0, self.A1, self.A2 = A0, 0.5 * (Ap - Am), 0.5 * (Ap + Am) - A0
        self.N = grid.N

    def A(self, k: float) -> np.ndarray:
        return self.A0 + k * self.A1 + (k * k) * self.A2

    def eulerian(self, q: np.ndarray) -> np.ndarray:
        """The Eulerian unknowns ``q = q~ + h d`` of an eigenvector (itself unless surface-following;
        the ``w`` part stays ``w~``: the Eulerian ``w`` is infinite at an exact surface)."""
        if not self.surface_following:
            return q
        return q + q[-1] * translation_mode(self.base, self.grid)

    def eigenvalues(self, k: float, vectors: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """All finite eigenvalues at ``k`` (dense QZ), decreasing real part."""
        return _finite_eigen(self.A(k), self.B, vectors)

    def refine_mode(self, k: float, guess: complex, q: np.ndarray | None = None, iterations: int = 30,
                    rtol: float = 1e-13) -> tuple[complex, np.ndarray]:
        """The eigenvalue nearest ``guess`` by shift-invert iteration, with its eigenvector.

        One LU of ``A - sigma B`` (``sigma = guess``) and inverse iterations ``x <- (A - sigma
        B)^-1 B x``; ``lambda = sigma + 1/nu`` from the Rayleigh-type ratio.  Stops when
        ``lambda`` changes by less than ``rtol |lambda|``.
        """
        Ak = self.A(k)
        lu = sla.lu_factor(Ak - guess * self.B)
        x = np.ones(Ak.shape[0], dtype=complex) if q is None else np.asarray(q, dtype=complex).copy()
        lam = complex(guess)
        for _ in range(iterations):
            y = sla.lu_solve(lu, self.B @ x)
            nu = complex(np.vdot(x, y) / np.vdot(x, x))
            x = y / np.linalg.norm(y)
            new = guess + 1.0 / nu if nu != 0 else complex(np.inf)
            if abs(new - lam) <= rtol * max(abs(new), 1e-300):
                lam = new
                break
            lam = new
        return lam, x


def long_wave_pencil(pencil: Pencil) -> tuple[complex, complex, np.ndarray]:
    """:func:`long_wave_coefficients` on an assembled :class:`Pencil`."""
    return _long_wave(pencil.A0, pencil.A1, pencil.A2, pencil.B, pencil.N)
