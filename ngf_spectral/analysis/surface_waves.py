"""Is the uniform flow stable?  Long surface waves (roll waves) of a steady layer (issue 22).

The questions a user asks of :mod:`ngf_spectral.solvers.surface_waves`:

* :func:`dispersion` -- the growth rate ``Re lambda`` and phase speed ``c = -Im lambda / k``
  (waves ``exp(i k (x - c t))`` travel downslope for ``c > 0``) of the surface mode at
  wavenumbers ``k``, continued from ``k -> 0``;
* :func:`wave_modes` -- every resolved mode at one ``k`` (dense QZ);
* :func:`long_wave` -- ``lambda = -i c1 k + c2 k^2 + O(k^3)`` by a regular perturbation of
  the eigenproblem, with ``c1`` checked against the kinematic speed ``d(U_mean H)/dH`` of
  the steady branch (``c2 > 0``: long waves grow);
* :func:`neutral_thicknesses` / :func:`wave_threshold` -- every thickness at which
  ``c2`` changes sign between ``H_stop`` and ``H_max`` at an angle, the critical
  thickness ``H_c`` above which every layer is unstable, and the critical Froude numbers;
* :func:`newtonian_threshold` -- the Benjamin--Yih check, ``Re_c = (5/6) cot theta``.

Units: lengths in ``d``, velocities in ``sqrt(G d)``, ``k`` in ``1/d``, ``lambda`` in
``sqrt(G/d)``, ``t0`` in ``sqrt(d/G)``.  Every eigenvalue is solved on two grids (the
steady solver's, and its 1.5x refinement); the difference is the error estimate, and
eigenvalues that drift between them (spurious) are not reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.analysis.spec import Z_TOP_DEFAULT, Incline
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import RobinBC
from ngf_spectral.model.rheology import Material, Rheology
from ngf_spectral.results import Result, dataclass_parts, relative_error
from ngf_spectral.solvers.surface_waves import (
    Pencil,
    WaveBase,
    local_base,
    long_wave_pencil,
    newtonian_base,
    ngf_base,
)

__all__ = ["T0_DEFAULT", "wave_base", "Dispersion", "dispersion", "WaveModes", "wave_modes", "LongWave", "WaveDiagram",
           "wave_diagram", "WaveDispersionSet", "wave_dispersion_set", "kinematic_speed", "resolved_modes",
           "UnstableBand", "unstable_band",
           "long_wave", "WaveThreshold", "wave_threshold", "NewtonianThreshold", "newtonian_threshold"]

#: Default ``t0`` in units of ``sqrt(d/G)``: the fluidity relaxes on the time a grain takes to
#: fall through its own size under gravity (docs/design.md, section 7).
T0_DEFAULT = 1.0

#: Relative tolerance an eigenvalue must meet between the two grids to be reported.
WAVE_TOL = 1e-6


InclineLike = Material | Rheology | Incline


def wave_base(
    material: InclineLike,
    theta_deg: float,
    H_over_d: float,
    *,
    rheology: str | Rheology | None = None,
    z_top: float = Z_TOP_DEFAULT,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    local: bool = False,
    tol: float = 1e-10,
) -> WaveBase:
    """The base state of the wave problem: the toolkit's steady flow, or the local law's Bagnold flow.

    ``material`` is an :class:`~ngf_spectral.analysis.spec.Incline` (rheology, ``z_top`` and
    BCs in one value; give none of ``rheology``, ``z_top``, ``surface``, ``base`` then) or the
    loose arguments of :func:`~ngf_spectral.analysis.incline.solve_incline`, which build one.
    ``local=True`` uses the incline's rheology and ``z_top`` (its BCs do not enter).

    Raises
    ------
    ValueError
        ``theta_deg`` outside the flowing range, ``H_over_d <= H_stop`` (NGF: the layer is at
        rest, there is no flow to destabilise).  ``z_top = 0`` is the exact surface (NGF: the
        surface-following unknowns of :func:`~ngf_spectral.solvers.surface_waves.assemble`).
    """
    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    rh = incline.rheology
    theta = check.angle_deg("theta_deg", theta_deg)
    H = check.in_range("H_over_d", H_over_d, *check.H_OVER_D_RANGE)
    lo, hi = rh.theta_range_deg
    if not lo < theta < hi:
        raise ValueError(f"theta_deg = {theta!r} is outside the flowing range ({lo:.6g}, {hi:.6g}) deg of the "
                         f"{rh.name} rheology")
    if local:
        return local_base(rh, theta, H, z_top=incline.z_top)
    flow = solve_incline(incline, theta, H, tol=tol)
    if not flow.flowing or flow.state is None:
        raise ValueError(f"H_over_d = {H!r} is at or below H_stop = {flow.hstop_over_d:.6g} at theta_deg = "
                         f"{theta!r}: the layer is at rest, there is no flow whose waves could grow")
    st = flow.state
    return ngf_base(rh, theta, st.problem, st.mesh.grid, st.g, st.w)


#: The coarse grid of the two-grid comparison: the base state's grid with its degrees times this
#: (the fine grid is the base state's own).  N against 1.5 N, as the fluidity eigen-solver compares.
COARSE_FACTOR = 2.0 / 3.0


def _pencils(base: WaveBase, t0: float, inertia: float | None) -> tuple[Pencil, Pencil]:
    return (Pencil(base, _coarse_grid(base), t0=t0, inertia=inertia),
            Pencil(base, base.grid, t0=t0, inertia=inertia))


def _coarse_grid(base: WaveBase) -> Any:
    return base.grid.refined(COARSE_FACTOR)


def _check_t0(t0: float, kind: str) -> float:
    if kind != "ngf":
        return 0.0
    return check.in_range("t0", t0, 0.0, 1e6)


def _question(base: dict[str, Any] | None, incline: Incline | None, **settings: Any) -> dict[str, Any]:
    """A wave result's record parameters: its base state's description, the settings that define
    it (``t0``, ``local``, ...) and, when it was asked of an incline, :meth:`Incline.describe`
    (rheology, material, constants, ``z_top``, BCs): with those
    :func:`~ngf_spectral.io.recompute.recompute` asks the question again."""
    return {**(base or {}), **settings, **(incline.describe() if incline is not None else {})}


# -- the long-wave expansion ------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class LongWave(Result):
    """``lambda = -i c1 k + c2 k^2 + O(k^3)`` of the surface mode.

    Headline quantities: ``c1`` and ``c2``; ``error_estimate`` is the larger of their relative
    changes between the two grids.  ``kinematic_speed`` is ``d(U_mean H)/dH`` at fixed theta
    of the steady branch, computed independently (a fourth-order difference of the steady
    solver's flux, or the closed form of the Newtonian and Bagnold profiles).

    Attributes
    ----------
    c1, c2 : float
        Long-wave speed (``sqrt(G d)``) and growth coefficient (``d sqrt(G d)``).
    mean_velocity, kinematic_speed : float
    kinematic_error : float
        ``|c1 - kinematic_speed| / kinematic_speed`` (the identity, measured).
    unstable : bool
        ``c2 > 0``.
    Fr, Fr_cos : float
        ``U_mean / sqrt(G H)`` and ``U_mean / sqrt(G H cos theta)``.
    """

    base: dict[str, Any]
    c1: float
    c2: float
    mean_velocity: float
    kinematic_speed: float
    kinematic_error: float
    unstable: bool
    Fr: float
    Fr_cos: float
    t0: float
    version: str = __version__
    local: bool = False
    incline: Incline | None = field(default=None, repr=False)

    def _derive_report(self) -> dict[str, Any]:
        # resolved means the two grids agree to WAVE_TOL (it said converged whatever they gave:
        # consistent rheology, z_top = 0, 25 deg, H = 10 d had an estimate of 1.1e-6)
        ok = bool(self.error_estimate <= WAVE_TOL)
        shortfall = "" if ok else (f"; not converged: c1, c2 change by {self.error_estimate:.1e} between the two "
                                   f"grids (> {WAVE_TOL:g})")
        return {"converged": ok, "message": (f"c1 = {self.c1 / self.mean_velocity:.10g} U_mean (kinematic {self.kinematic_speed / self.mean_velocity:.10g}), "
                f"c2 = {self.c2:.6g}: long waves {'grow' if self.unstable else 'decay'}; N = {self.N}{shortfall}")}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        scalars = {"c1": self.c1, "c2": self.c2, "c1_over_mean_velocity": self.c1 / self.mean_velocity,
                   "kinematic_speed_over_mean_velocity": self.kinematic_speed / self.mean_velocity,
                   "kinematic_error": self.kinematic_error, "unstable": self.unstable, "Fr": self.Fr,
                   "Fr_cos": self.Fr_cos, "mean_velocity": self.mean_velocity, "N": self.N,
                   "error_estimate": self.error_estimate}
        return _question(dict(self.base), self.incline, t0=self.t0, local=self.local), scalars, {}


def kinematic_speed(base: WaveBase, flux: Any = None) -> float:
    """``d(U_mean H)/dH`` at fixed theta: closed forms (Newtonian ``3 U_mean``, Bagnold
    ``I sqrt(phi cos) H sqrt(H + z_top)``), or the fourth-order difference of ``flux(H)``."""
    c = math.cos(math.radians(base.theta_deg))
    if base.kind == "newtonian":
        return 3.0 * base.mean_velocity()
    if base.kind == "local":
        return base.params["I"] * math.sqrt(base.phi * c) * base.H * math.sqrt(base.H + base.z_top)
    e = 1e-3 * base.H
    q = [flux(base.H + s * e) for s in (-2.0, -1.0, 1.0, 2.0)]
    return (q[0] - 8.0 * q[1] + 8.0 * q[2] - q[3]) / (12.0 * e)


def _long_wave_of(base: WaveBase, t0: float, inertia: float | None, flux: Any, incline: Incline | None = None,
                  local: bool = False) -> LongWave:
    p1, p2 = _pencils(base, t0, inertia)
    (l1a, l2a, _), (l1b, l2b, _) = long_wave_pencil(p1), long_wave_pencil(p2)
    c1, c2 = float((1j * l1b).real), float(l2b.real)
    err = max(float(relative_error(abs(l1b - l1a), abs(l1b))), float(relative_error(abs(l2b - l2a), abs(l2b))))
    kin = kinematic_speed(base, flux)
    ub = base.mean_velocity()
    c = math.cos(math.radians(base.theta_deg))
    return LongWave(base=base.describe(), c1=c1, c2=c2, mean_velocity=ub, kinematic_speed=kin,
                    kinematic_error=abs(c1 - kin) / abs(kin), unstable=c2 > 0, Fr=ub / math.sqrt(base.H),
                    Fr_cos=ub / math.sqrt(base.H * c), N=p2.N, error_estimate=err, t0=t0, local=local,
                    incline=incline)


def _steady_flux(incline: Incline, theta: float) -> Any:
    def flux(H: float) -> float:
        f = solve_incline(incline, theta, H, tol=1e-12)
        return f.Fr * H ** 1.5  # U_mean H = Fr sqrt(H) H (Eq. 20)
    return flux


def long_wave(
    material: InclineLike,
    theta_deg: float,
    H_over_d: float,
    *,
    rheology: str | Rheology | None = None,
    z_top: float = Z_TOP_DEFAULT,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    t0: float = T0_DEFAULT,
    local: bool = False,
) -> LongWave:
    """The long-wave coefficients ``c1, c2`` at ``(theta, H)`` (module docstring).

    ``material``: an :class:`~ngf_spectral.analysis.spec.Incline`, or the loose arguments that
    build one (:func:`wave_base`).  ``t0 = 0`` is the slaved limit (the fluidity follows the
    flow instantly).  The result carries the incline, ``t0`` and ``local``: its record recomputes.
    """
    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    wb = wave_base(incline, theta_deg, H_over_d, local=local)
    T0 = _check_t0(t0, wb.kind)
    flux = None if local else _steady_flux(incline, wb.theta_deg)
    return _long_wave_of(wb, T0, None, flux, incline, local)


# -- the dispersion relation --------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class Dispersion(Result):
    """``lambda(k)`` of the surface mode at one ``(theta, H)``.

    Headline quantity: the eigenvalue ``lambda`` at every ``k``; ``error_estimate[i]`` is
    ``|lambda_N - lambda_1.5N| / |lambda|`` at ``k[i]`` (the growth rate's absolute error is
    ``growth_rate_errors``).  The mode is the one continued from ``k -> 0``, where it is
    ``-i c1 k``.

    Attributes
    ----------
    k : ndarray
        Wavenumbers (1/d).
    growth_rate : ndarray
        ``Re lambda`` (``sqrt(G/d)``).
    phase_speed : ndarray
        ``-Im lambda / k`` (``sqrt(G d)``; > 0 downslope).
    growth_rate_errors : ndarray
    eigenfunctions : dict of ndarray
        ``z`` (nodes of the fine grid) and, per k (rows), ``u`` (downslope), ``w`` (normal to
        the bed, positive away from it), ``p``, ``g`` (NGF) and the scalar ``h`` (surface
        height, the normalisation: ``h = 1``).
    """

    base: dict[str, Any]
    k: np.ndarray
    growth_rate: np.ndarray
    phase_speed: np.ndarray
    growth_rate_errors: np.ndarray
    eigenfunctions: dict[str, np.ndarray]
    t0: float
    tol: float = WAVE_TOL
    version: str = __version__
    local: bool = False
    inertia: float | None = None
    incline: Incline | None = field(default=None, repr=False)

    def _derive_report(self) -> dict[str, Any]:
        worst = float(np.max(self.error_estimate))
        ok = bool(np.all(np.asarray(self.error_estimate) <= self.tol))
        return {"converged": ok,
                "message": (f"surface mode at {self.k.size} wavenumbers, N = {self.N}, largest relative error "
                            f"{worst:.1e}" + ("" if ok else f" > tol = {self.tol:g}"))}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        scalars = {"N": self.N, "error_estimate": float(np.max(self.error_estimate)),
                   "error_estimates": self.error_estimate.tolist()}
        cols = {"k": self.k, "growth_rate": self.growth_rate, "phase_speed": self.phase_speed,
                "growth_rate_errors": self.growth_rate_errors}
        settings: dict[str, Any] = {"t0": self.t0, "local": self.local}
        if self.inertia is not None:
            settings["inertia"] = self.inertia
        return _question(dict(self.base), self.incline, **settings), scalars, cols


def _continuation_path(ks: np.ndarray, H: float) -> np.ndarray:
    """Wavenumbers from ``1e-2/H`` up to ``max(ks)`` the surface mode is continued along
    (ratio <= 1.6, steps <= 0.5/H), with every requested ``k`` on it."""
    k_max = float(np.max(ks))
    path = [1e-2 / H]
    while path[-1] < k_max:
        path.append(min(path[-1] * 1.6, path[-1] + 0.5 / H))
    return np.unique(np.concatenate([np.array(path[:-1]), ks[ks > 0]]))


def _track(pencil: Pencil, base: WaveBase, path: np.ndarray, lam1: complex, lam2: complex
           ) -> tuple[np.ndarray, list[np.ndarray]]:
    """The surface mode along ``path`` by shift-invert, predicted by the long-wave expansion,
    then by quadratic extrapolation of the last three points."""
    lams: list[complex] = []
    vecs: list[np.ndarray] = []
    q = None
    for i, k in enumerate(path):
        if i < 3:
            guess = lam1 * k + lam2 * k * k if i == 0 else lams[-1] + (lams[-1] - (lams[-2] if i > 1 else 0.0)) * (
                (k - path[i - 1]) / (path[i - 1] - (path[i - 2] if i > 1 else 0.0)))
        else:
            k0, k1, k2 = path[i - 3:i]
            l0, l1, l2 = lams[-3:]
            guess = (l0 * (k - k1) * (k - k2) / ((k0 - k1) * (k0 - k2)) + l1 * (k - k0) * (k - k2) / ((k1 - k0) * (k1 - k2))
                     + l2 * (k - k0) * (k - k1) / ((k2 - k0) * (k2 - k1)))
        lam, q = pencil.refine_mode(float(k), complex(guess), q)
        lams.append(lam)
        vecs.append(q)
    return np.array(lams), vecs


def dispersion(
    material: InclineLike | None,
    theta_deg: float,
    H_over_d: float,
    k: Any,
    *,
    rheology: str | Rheology | None = None,
    z_top: float = Z_TOP_DEFAULT,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    t0: float = T0_DEFAULT,
    local: bool = False,
    wave_base_state: WaveBase | None = None,
    inertia: float | None = None,
) -> Dispersion:
    """The dispersion relation of the surface mode at wavenumbers ``k`` (1/d, >= 0).

    ``material``: an :class:`~ngf_spectral.analysis.spec.Incline`, or the loose arguments that
    build one (:func:`wave_base`).  ``wave_base_state`` (a base state solved already) replaces
    the steady solve and ``material`` is not used: the result then records that base state
    only, and its record cannot be recomputed (nothing checks that an incline given with it
    is the one the state was solved on).  Otherwise the result carries the incline, ``t0``,
    ``local`` and ``inertia``: its record recomputes.
    """
    ks = np.atleast_1d(check.real_array("k", k))
    if ks.ndim != 1 or ks.size == 0 or np.any(ks < 0):
        bad = ks[ks < 0][0] if np.any(ks < 0) else ks
        raise ValueError(f"k = {check.show(bad)} is outside the valid range [0, inf) (wavenumbers in 1/d)")
    incline: Incline | None = None
    if wave_base_state is not None:
        wb = wave_base_state
    else:
        incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
        wb = wave_base(incline, theta_deg, H_over_d, local=local)
    T0 = _check_t0(t0, wb.kind)
    p1, p2 = _pencils(wb, T0, inertia)
    path = _continuation_path(ks, wb.H)
    results = []
    for p in (p1, p2):
        l1, l2, _ = long_wave_pencil(p)
        results.append(_track(p, wb, path, l1, l2))
    idx = np.searchsorted(path, ks)
    lam_c = np.where(ks > 0, results[0][0][np.minimum(idx, path.size - 1)], 0.0)
    lam_f = np.where(ks > 0, results[1][0][np.minimum(idx, path.size - 1)], 0.0)
    err_abs = np.abs(lam_f - lam_c)
    rel = np.where(ks > 0, relative_error(err_abs, np.abs(lam_f)), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = np.where(ks > 0, -lam_f.imag / np.where(ks > 0, ks, 1.0), 0.0)
    funcs = _eigenfunctions(p2, wb, ks, [results[1][1][int(min(i, path.size - 1))] for i in idx])
    if np.any(ks == 0):  # the long-wave limit: speed c1, rate 0
        c1 = float((1j * long_wave_pencil(p2)[0]).real)
        speed = np.where(ks == 0, c1, speed)
    return Dispersion(base=wb.describe(), k=ks, growth_rate=lam_f.real, phase_speed=speed,
                      growth_rate_errors=err_abs, error_estimate=np.asarray(rel, dtype=float), N=p2.N,
                      eigenfunctions=funcs, t0=T0, local=wb.kind == "local", inertia=inertia, incline=incline)


def _eigenfunctions(pencil: Pencil, base: WaveBase, ks: np.ndarray, vecs: list[np.ndarray]) -> dict[str, np.ndarray]:
    grid = pencil.grid
    S = grid.S
    z = np.asarray(grid.z)
    P = base.pressure(z)
    if base.kind == "ngf":
        G = base.fluidity(z)[0]
        eta_n = P / np.where(G > 0, G, np.inf)
    elif base.kind == "local":
        eta_n = base.mu * np.sqrt(P) / base.params["I"]
    else:
        eta_n = np.full_like(z, base.params["eta"])
    out: dict[str, list[np.ndarray]] = {"u": [], "w": [], "p": [], "g": [], "h": []}
    for k, q in zip(ks, vecs, strict=True):
        q = pencil.eulerian(q / q[-1])  # h = 1; the Eulerian fields (surface-following at z_top = 0)
        u, v, N = q[:S], q[S:2 * S], q[3 * S:4 * S]
        out["u"].append(u)
        out["w"].append(-v)
        out["p"].append(-N - 2j * k * eta_n * u)
        out["g"].append(q[4 * S:5 * S] if base.kind == "ngf" else np.zeros(S, dtype=complex))
        out["h"].append(np.array([1.0 + 0j]))
    res = {name: np.array(v) for name, v in out.items()}
    res["h"] = res["h"][:, 0]
    res["z"] = z
    return res


# -- all modes at one k --------------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class WaveModes(Result):
    """Every eigenvalue resolved at one ``k`` (dense QZ on both grids).

    Headline quantity: the eigenvalues; ``error_estimate`` per eigenvalue is its relative
    distance to the nearest eigenvalue of the coarse grid.  Eigenvalues that drift by more
    than ``tol`` between the grids (spurious, or unresolved) are dropped; ``dropped`` counts them.
    """

    base: dict[str, Any]
    k: float
    eigenvalues: np.ndarray
    dropped: int
    tol: float = WAVE_TOL
    version: str = __version__


    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True, "message": f"{self.eigenvalues.size} modes resolved at k = {self.k:g}, N = {self.N} ({self.dropped} dropped)"}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        return dict(self.base), {"k": self.k, "N": self.N, "dropped": self.dropped,
                                 "error_estimate": float(np.max(self.error_estimate, initial=0.0))}, {
            "growth_rate": self.eigenvalues.real, "frequency": self.eigenvalues.imag}


def resolved_modes(coarse: np.ndarray, fine: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """The eigenvalues of ``fine`` with one of ``coarse`` within ``tol`` relative (scale ``max(|lambda|, 1e-3)``)."""
    if coarse.size == 0 or fine.size == 0:
        return fine[:0], np.zeros(0)
    dist = np.min(np.abs(fine[:, None] - coarse[None, :]), axis=1)
    rel = dist / np.maximum(np.abs(fine), 1e-3)
    ok = rel <= tol
    return fine[ok], rel[ok]


def wave_modes(wb: WaveBase, k: float, *, t0: float = T0_DEFAULT, tol: float = WAVE_TOL,
               inertia: float | None = None) -> WaveModes:
    """All resolved modes at wavenumber ``k`` (module docstring)."""
    k = check.nonnegative("k", k)
    T0 = _check_t0(t0, wb.kind)
    p1, p2 = _pencils(wb, T0, inertia)
    lc, _ = p1.eigenvalues(k)
    lf, _ = p2.eigenvalues(k)
    good, rel = resolved_modes(lc, lf, tol)
    return WaveModes(base=wb.describe(), k=k, eigenvalues=good, error_estimate=rel, N=p2.N,
                     dropped=int(lf.size - good.size), tol=tol)


# -- thresholds ------------------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class NewtonianThreshold(Result):
    """Benjamin--Yih threshold of a Newtonian film found by the eigen-solver: ``c2(Re_c) = 0``.

    Headline quantity: ``Re_c`` (``Re = U_mean h / nu``); ``error_estimate`` its relative
    change between the two grids.  ``c1_over_mean_velocity`` is the long-wave speed at ``Re_c``.
    """

    theta_deg: np.ndarray
    Re_c: np.ndarray
    Fr_c_cos: np.ndarray
    c1_over_mean_velocity: np.ndarray
    version: str = __version__


    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True, "message": f"Re_c at {self.theta_deg.size} angles (Newtonian film), N = {self.N}"}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        return {}, {"N": self.N, "error_estimate": float(np.max(self.error_estimate))}, {
            "theta_deg": self.theta_deg, "Re_c": self.Re_c, "Fr_c_cos": self.Fr_c_cos,
            "c1_over_mean_velocity": self.c1_over_mean_velocity}


def _newtonian_c2(theta: float, Re: float, n: int) -> tuple[float, float]:
    # H = 1, phi = 1: U_mean = sin theta / (3 eta), Re = U_mean / eta = sin theta / (3 eta^2)
    eta = math.sqrt(math.sin(math.radians(theta)) / (3.0 * Re))
    wb = newtonian_base(theta, 1.0, eta, n=n)
    l1, l2, _ = long_wave_pencil(Pencil(wb, wb.grid))
    return float(l2.real), float((1j * l1).real) / wb.mean_velocity()


def newtonian_threshold(theta_deg: Any) -> NewtonianThreshold:
    """``Re_c(theta)`` of a Newtonian film by the wave eigen-solver (the Benjamin--Yih check).

    The root of ``c2(Re)`` is bracketed by doubling from ``Re = 1e-3`` (no closed form is
    assumed) and found by Brent's method on two grids (n = 16 and 24).
    """
    thetas = np.atleast_1d(check.real_array("theta_deg", theta_deg))
    Re_c, c1s, errs = [], [], []
    for th in thetas:
        th = check.angle_deg("theta_deg", th)
        roots = []
        for n in (16, 24):
            lo = 1e-3
            hi = 2e-3
            while _newtonian_c2(th, hi, n)[0] < 0:
                lo, hi = hi, 2.0 * hi
                if hi > 1e8:
                    raise ConvergenceError(f"no Benjamin-Yih threshold below Re = 1e8 at theta_deg = {th!r}")
            roots.append(brentq(lambda r, n=n, th=th: _newtonian_c2(th, r, n)[0], lo, hi, xtol=1e-300, rtol=1e-14))
        Re_c.append(roots[1])
        errs.append(abs(roots[1] - roots[0]) / roots[1])
        c1s.append(_newtonian_c2(th, roots[1], 24)[1])
    Re = np.array(Re_c)
    # Fr^2 = U_mean^2 / (G h cos) = Re sin / (3 cos) for the film
    Fr = np.sqrt(Re * np.tan(np.radians(thetas)) / 3.0)
    return NewtonianThreshold(theta_deg=thetas, Re_c=Re, Fr_c_cos=Fr, c1_over_mean_velocity=np.array(c1s),
                              error_estimate=np.array(errs), N=24)


@dataclass(frozen=True, repr=False, eq=False)
class WaveThreshold(Result):
    """The long-wave threshold at each angle: every neutral thickness and the critical one.

    At each angle the sign of ``c2(H)`` is scanned on ``scan_points`` thicknesses between
    ``H_stop`` (NGF; ``H_min`` for the local law) and ``H_max``, every sign change is refined
    by Brent's method on the fine grid (``neutral_H_over_d``, ascending), and ``H_c`` is the
    last one when ``c2 > 0`` from there up to ``H_max`` (NaN when the layer is stable at
    ``H_max``, ``H_low`` when unstable all through).  Headline quantity: ``H_c``;
    ``error_estimate`` its relative change between the coarse and the fine grid.

    Attributes
    ----------
    theta_deg, hstop_over_d, H_c_over_d, Fr_c, Fr_c_cos : ndarray
        ``Fr_c = U_mean/sqrt(G H_c)``, ``Fr_c_cos = U_mean/sqrt(G H_c cos theta)``.
    neutral_H_over_d : tuple of ndarray
        Per angle, every neutral thickness found (ascending).
    H_max : float
    local : bool
    t0 : float
    """

    theta_deg: np.ndarray
    hstop_over_d: np.ndarray
    H_c_over_d: np.ndarray
    Fr_c: np.ndarray
    Fr_c_cos: np.ndarray
    neutral_H_over_d: tuple[np.ndarray, ...]
    H_max: float
    local: bool
    t0: float
    version: str = __version__
    H_min: float = 1.0
    scan_points: int = 14
    incline: Incline | None = field(default=None, repr=False)

    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True, "message": (f"long-wave threshold at {self.theta_deg.size} angles ({'local mu(I)' if self.local else 'NGF'}, "
                f"t0 = {self.t0:g} sqrt(d/G)), H <= {self.H_max:g} d, N = {self.N}")}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        scalars = {"N": self.N, "error_estimate": float(np.nanmax(self.error_estimate, initial=0.0)),
                   "neutral_H_over_d": [v.tolist() for v in self.neutral_H_over_d]}
        cols = {"theta_deg": self.theta_deg, "hstop_over_d": self.hstop_over_d, "H_c_over_d": self.H_c_over_d,
                "Fr_c": self.Fr_c, "Fr_c_cos": self.Fr_c_cos}
        return _question(None, self.incline, H_max=self.H_max, local=self.local, t0=self.t0, H_min=self.H_min,
                         scan_points=self.scan_points), scalars, cols


def _c2_at(incline: Incline, theta: float, H: float, local: bool, t0: float, fine: bool) -> tuple[float, WaveBase]:
    wb = wave_base(incline, theta, H, local=local)
    grid = wb.grid if fine else _coarse_grid(wb)
    l1, l2, _ = long_wave_pencil(Pencil(wb, grid, t0=t0))
    return float(l2.real), wb


def wave_threshold(
    material: InclineLike,
    theta_deg: Any,
    *,
    rheology: str | Rheology | None = None,
    z_top: float = Z_TOP_DEFAULT,
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    t0: float = T0_DEFAULT,
    local: bool = False,
    H_max: float = 200.0,
    H_min: float = 1.0,
    scan_points: int = 14,
) -> WaveThreshold:
    """Neutral thicknesses and the critical thickness ``H_c(theta)`` of long waves (see :class:`WaveThreshold`).

    The scan is geometric in ``H - H_low`` (``H_low = H_stop`` for NGF, ``H_min`` for the local
    law), so it resolves the onset region as well as tall layers.  A neutral thickness
    between two scan points of the same sign (an unstable band narrower than the scan) is
    missed: ``scan_points`` sets that resolution.  ``material``: an
    :class:`~ngf_spectral.analysis.spec.Incline`, or the loose arguments that build one
    (:func:`wave_base`); the result carries it with ``t0``, ``local`` and the scan's settings.
    """
    thetas = np.atleast_1d(check.real_array("theta_deg", theta_deg))
    H_max = check.in_range("H_max", H_max, *check.H_OVER_D_RANGE)
    H_min = check.in_range("H_min", H_min, *check.H_OVER_D_RANGE)
    scan_points = check.integer("scan_points", scan_points, 4, 200)
    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    T0 = 0.0 if local else check.in_range("t0", t0, 0.0, 1e6)
    out_hs, out_Hc, out_Fr, out_Frc, out_err, neutral = [], [], [], [], [], []
    N = 0
    for th in thetas:
        th = check.angle_deg("theta_deg", th)
        # the incline's H_stop (Eq. 11 for the paper's BCs, bit for bit; the Robin root otherwise)
        hs = 0.0 if local else float(incline.hstop(th).hstop_over_d)
        lo_H = H_min if local else hs
        if not H_max > lo_H:
            raise ValueError(f"H_max = {H_max!r} must exceed H_stop = {lo_H:.6g} at theta_deg = {th!r}")
        span = H_max - lo_H
        Hs = lo_H + span * np.geomspace(1e-3, 1.0, scan_points)
        if local:
            Hs = np.concatenate([[lo_H], Hs])

        # each value is a steady solve and three pencil assemblies: kept per (H, grid), since
        # brentq evaluates its bracket's ends again (the scan's points, the narrow bracket's ends)
        # and H_c's base state is that of the fine root's last evaluation (issue 23)
        seen: dict[tuple[float, bool], tuple[float, WaveBase]] = {}

        def c2_at(H: float, fine: bool, th: float = th,
                  seen: dict[tuple[float, bool], tuple[float, WaveBase]] = seen) -> tuple[float, WaveBase]:
            found = seen.get((H, fine))
            if found is None:
                found = seen[(H, fine)] = _c2_at(incline, th, H, local, T0, fine)
            return found

        def c2(H: float, fine: bool = True) -> float:
            return c2_at(H, fine)[0]

        vals = np.array([c2(float(H), False) for H in Hs])
        roots, errs = [], []
        for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:])):
            a, b = float(Hs[i]), float(Hs[i + 1])
            coarse = brentq(lambda H: c2(H, False), a, b, xtol=1e-12 * b, rtol=1e-11)
            # the fine grid's root lies within the coarse one's error: a narrow bracket, widened if not
            fine = math.nan
            for width in (1e-7, 1e-4, 1e-1):
                lo_b, hi_b = max(a, coarse * (1 - width)), min(b, coarse * (1 + width))
                f_lo, f_hi = c2(lo_b), c2(hi_b)
                if f_lo * f_hi < 0:
                    fine = brentq(c2, lo_b, hi_b, xtol=1e-12 * b, rtol=1e-11)
                    break
            if math.isnan(fine):  # the fine grid moved the root far: unresolved
                fine = coarse
                errs.append(math.inf)
            else:
                errs.append(abs(fine - coarse) / fine)
            roots.append(fine)
        neutral.append(np.array(roots))
        if vals[-1] > 0:
            H_c = roots[-1] if roots else float(Hs[0])
            e = errs[-1] if roots else 0.0
            _, wb = c2_at(H_c, True) if H_c > lo_H else (0.0, None)
            ub = wb.mean_velocity() if wb is not None else 0.0
            N = max(N, int(wb.grid.N) if wb is not None else 0)
            out_Hc.append(H_c)
            out_Fr.append(ub / math.sqrt(H_c))
            out_Frc.append(ub / math.sqrt(H_c * math.cos(math.radians(th))))
            out_err.append(e)
        else:
            out_Hc.append(math.nan)
            out_Fr.append(math.nan)
            out_Frc.append(math.nan)
            out_err.append(math.nan)
        out_hs.append(hs)
    return WaveThreshold(theta_deg=thetas, hstop_over_d=np.array(out_hs), H_c_over_d=np.array(out_Hc),
                         Fr_c=np.array(out_Fr), Fr_c_cos=np.array(out_Frc), neutral_H_over_d=tuple(neutral),
                         error_estimate=np.array(out_err), N=N, H_max=H_max, local=local, t0=T0, H_min=H_min,
                         scan_points=scan_points, incline=incline)


# -- figure data ---------------------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class WaveDiagram(Result):
    """Data of the stability diagram in (theta, H/d): H_stop and the long-wave thresholds.

    Headline quantities: the critical thicknesses (``thresholds[i].H_c_over_d``);
    ``error_estimate`` the largest of their estimates.

    Attributes
    ----------
    theta_deg : ndarray
    hstop_theta_deg, hstop_over_d : ndarray
        A fine H_stop(theta) curve (Eq. 11) for the no-flow region.
    t0_values : tuple of float
    thresholds : tuple of WaveThreshold
        One per ``t0_values`` (NGF), then the local law's.
    """

    theta_deg: np.ndarray
    hstop_theta_deg: np.ndarray
    hstop_over_d: np.ndarray
    t0_values: tuple[float, ...]
    thresholds: tuple[WaveThreshold, ...]
    H_max: float
    version: str = __version__


    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True, "message": f"wave thresholds at {self.theta_deg.size} angles for t0 = {self.t0_values} and the local law"}


def wave_diagram(material: InclineLike | None = None, theta_deg: Any = None, *,
                 t0_values: tuple[float, ...] = (T0_DEFAULT, 0.0, 5.0), H_max: float = 120.0,
                 scan_points: int = 8) -> WaveDiagram:
    """The stability diagram's data: H_stop(theta) and, per t0 and for the local law, the thresholds.

    ``material``: an :class:`~ngf_spectral.analysis.spec.Incline`, a material or a rheology
    (default ``GLASS_BEADS``, Jop's law, the paper's ``z_top`` and BCs).
    """
    incline = Incline.build(material)
    rh = incline.rheology
    lo, hi = rh.theta_range_deg
    thetas = np.linspace(lo + 1.6, hi - 3.0, 5) if theta_deg is None else np.atleast_1d(
        check.real_array("theta_deg", theta_deg))
    ths = np.linspace(lo + 0.05, hi - 0.05, 120)
    hs = np.asarray(incline.hstop(ths).hstop_over_d, dtype=float)
    res = [wave_threshold(incline, thetas, t0=t0, H_max=H_max, scan_points=scan_points) for t0 in t0_values]
    res.append(wave_threshold(incline, thetas, local=True, H_max=H_max, scan_points=scan_points))
    errs = [float(np.nanmax(r.error_estimate, initial=0.0)) for r in res]
    return WaveDiagram(theta_deg=thetas, hstop_theta_deg=ths, hstop_over_d=hs, t0_values=tuple(t0_values),
                       thresholds=tuple(res), H_max=H_max, N=max(r.N for r in res), error_estimate=max(errs))


@dataclass(frozen=True, repr=False, eq=False)
class WaveDispersionSet(Result):
    """Dispersion relations at a few ``H/H_stop`` for NGF and the local law at one angle.

    Headline quantity: the growth rates; ``error_estimate`` the largest relative eigenvalue error.
    """

    theta_deg: float
    R: np.ndarray
    hstop_over_d: float
    ngf: tuple[Dispersion, ...]
    local: tuple[Dispersion, ...]
    t0: float
    version: str = __version__


    def _derive_report(self) -> dict[str, Any]:
        return {"converged": True, "message": f"dispersion relations at theta = {self.theta_deg:g} deg, H/H_stop = {self.R.tolist()}"}


def wave_dispersion_set(material: InclineLike | None = None, theta_deg: float = 25.0,
                        R: Any = (1.1, 4.0, 12.0, 30.0), *, t0: float = T0_DEFAULT, points: int = 40
                        ) -> WaveDispersionSet:
    """The dispersion figure's data: growth rate against ``k H`` in ``[0.01, 3]`` at each ``H/H_stop``.

    ``material`` as for :func:`wave_diagram`.
    """
    incline = Incline.build(material)
    Rs = np.atleast_1d(check.real_array("R", R))
    hs = float(incline.hstop(theta_deg).hstop_over_d)
    ngf, loc = [], []
    for r in Rs:
        H = float(r) * hs
        ks = np.geomspace(0.01, 3.0, points) / H
        ngf.append(dispersion(incline, theta_deg, H, ks, t0=t0))
        loc.append(dispersion(incline, theta_deg, H, ks, local=True))
    allres = ngf + loc
    return WaveDispersionSet(theta_deg=float(theta_deg), R=Rs, hstop_over_d=hs, ngf=tuple(ngf), local=tuple(loc),
                             N=max(d.N for d in allres), t0=t0,
                             error_estimate=max(float(np.max(d.error_estimate)) for d in allres))


# -- the unstable band ---------------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class UnstableBand(Result):
    """The band of growing wavenumbers ``0 < k < k_c`` of the surface mode at one ``(theta, H)``.

    Headline quantities: ``cutoff_k`` and ``most_unstable_k``; ``error_estimate`` is the largest
    relative eigenvalue error of the dispersion relation they were found on (the roots and the
    maximum are refined on the fine grid to ``1e-8`` relative in ``k``).  For a stable layer
    (``c2 <= 0`` and no growth on the scanned ``k``) every field is 0 and ``unstable`` is False.

    Attributes
    ----------
    unstable : bool
    cutoff_k, most_unstable_k : float
        1/d.
    max_growth_rate : float
        ``Re lambda`` at ``most_unstable_k`` (sqrt(G/d)).
    phase_speed : float
        ``-Im lambda / k`` there (sqrt(G d)); the frequency is ``k c / (2 pi)``.
    """

    base: dict[str, Any]
    unstable: bool
    cutoff_k: float
    most_unstable_k: float
    max_growth_rate: float
    phase_speed: float
    t0: float
    version: str = __version__
    local: bool = False
    points: int = 48
    incline: Incline | None = field(default=None, repr=False)

    def _derive_report(self) -> dict[str, Any]:
        text = (f"unstable for 0 < k < {self.cutoff_k:.6g}/d, fastest at k = {self.most_unstable_k:.6g}/d "
                f"(growth {self.max_growth_rate:.4g} sqrt(G/d))" if self.unstable else "no growing wavenumber")
        return {"converged": True, "message": text}

    def frequency(self, d: float, G: float) -> float:
        """``k c / (2 pi)`` at the most unstable ``k``, in 1/s for ``d`` in m and ``G`` in m/s^2."""
        return self.most_unstable_k * self.phase_speed / (2 * math.pi) * math.sqrt(G / d)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The base state, ``t0``, ``local``, ``points`` and the incline; the band's scalars."""
        _, scalars, cols = dataclass_parts(self)
        for setting in ("local", "points"):  # inputs: under parameters
            scalars.pop(setting, None)
        return _question(dict(self.base), self.incline, t0=self.t0, local=self.local, points=self.points), \
            scalars, cols


def unstable_band(material: InclineLike, theta_deg: float, H_over_d: float, *,
                  rheology: str | Rheology | None = None, z_top: float = Z_TOP_DEFAULT,
                  surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet", t0: float = T0_DEFAULT,
                  local: bool = False, points: int = 48) -> UnstableBand:
    """Cut-off and most unstable wavenumber of the surface mode (``k H`` scanned in [1e-3, 10]).

    ``material``: an :class:`~ngf_spectral.analysis.spec.Incline`, or the loose arguments that
    build one (:func:`wave_base`); the result carries it with ``t0``, ``local`` and ``points``.
    """
    from scipy.optimize import minimize_scalar

    incline = Incline.build(material, rheology, z_top=z_top, surface=surface, base=base)
    wb = wave_base(incline, theta_deg, H_over_d, local=local)
    T0 = _check_t0(t0, wb.kind)
    points = check.integer("points", points, 8, 1000)
    ks = np.geomspace(1e-3, 10.0, points) / wb.H
    d = dispersion(None, theta_deg, H_over_d, ks, wave_base_state=wb, t0=T0)  # type: ignore[arg-type]
    rate = np.asarray(d.growth_rate)
    pos = np.flatnonzero(rate > 0)
    if pos.size == 0:
        return UnstableBand(base=wb.describe(), unstable=False, cutoff_k=0.0, most_unstable_k=0.0,
                            max_growth_rate=0.0, phase_speed=0.0, t0=T0, N=d.N,
                            error_estimate=float(np.max(d.error_estimate)), local=local, points=points,
                            incline=incline)
    fine = _pencils(wb, T0, None)[1]
    lam_of = dict(zip(ks.tolist(), (rate - 1j * ks * np.asarray(d.phase_speed)).tolist(), strict=True))

    def lam(k: float, near: float) -> complex:
        return fine.refine_mode(k, complex(lam_of[near]))[0]

    j = int(pos[-1])
    if j + 1 < ks.size:
        a, b = float(ks[j]), float(ks[j + 1])
        cutoff = brentq(lambda k: lam(k, a if k - a < b - k else b).real, a, b, xtol=1e-12 * b, rtol=1e-8)
    else:
        cutoff = float(ks[-1])  # growing up to the end of the scan: reported as the scan's end
    i = int(np.argmax(rate))
    lo, hi = float(ks[max(i - 1, 0)]), float(ks[min(i + 1, ks.size - 1)])
    near = float(ks[i])
    opt = minimize_scalar(lambda k: -lam(k, near).real, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-8 * hi})
    k_max = float(opt.x)
    lm = lam(k_max, near)
    return UnstableBand(base=wb.describe(), unstable=True, cutoff_k=float(cutoff), most_unstable_k=k_max,
                        max_growth_rate=float(lm.real), phase_speed=float(-lm.imag / k_max), t0=T0, N=d.N,
                        error_estimate=float(np.max(d.error_estimate)), local=local, points=points,
                        incline=incline)
