"""Materials and the three local rheologies of the NGF incline problem.

Every dynamical form in the paper -- Eqs. (6), (7) and (17) -- is one equation
(docs/design.md, section 1)::

    t0 dg/dt = A^2 d^2 g_zz + k(mu) g (I_loc(mu) - I_g),   I_g = mu g sqrt(rho_s d^2 / P)

with ``I_loc`` the inverse local rheology and ``k > 0`` a rate.  A rheology is
therefore a small object exposing ``I_loc``, ``k``, their product
``source = k * I_loc`` (the coefficient of ``g`` in the linearised dynamics), the
validity range and the closed-form stopping height -- and, for calibration, the
source's inverse and derivatives (closed forms for the built-in rheologies).

Units used throughout the toolkit: lengths in grain diameters ``d``, fluidity
``g`` in ``sqrt(G/d)``, shear rate and velocity in ``sqrt(G/d)`` and
``sqrt(G d)``, growth rates in ``1/t0``.
"""

from __future__ import annotations

import math
from abc import ABCMeta, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from ngf_spectral import validation as check
from ngf_spectral.model.local_term import LocalTerm

__all__ = [
    "Material",
    "GLASS_BEADS",
    "BETA_GLASS_BEADS",
    "B_JOP",
    "L0_OVER_D_GLASS_BEADS",
    "Rheology",
    "LinearRheology",
    "JopRheology",
    "ConsistentRheology",
    "make_rheology",
    "resolve_rheology",
    "rheology_or_jop",
    "rheology_class_path",
    "load_rheology_class",
    "RHEOLOGY_NAMES",
    "hstop_empirical",
]

ArrayLike = npt.ArrayLike

#: Froude-collapse slope for glass beads, Fr ~ beta H/H_stop (paper Eq. 13);
#: Pouliquen, Phys. Fluids 11, 542 (1999).
BETA_GLASS_BEADS: float = 0.136

#: Constant replacing 2 sqrt(phi cos theta)/(5 beta) in the consistent
#: rheology (paper Eq. 15); Jop, Forterre & Pouliquen, J. Fluid Mech. 541, 167
#: (2005), Appendix A.
B_JOP: float = 2.17

#: Length L0/d of the empirical stopping-height fit (paper Eq. 14);
#: Forterre & Pouliquen, J. Fluid Mech. 486, 21 (2003), caption of Fig. 8,
#: fitted to the glass-bead data of Pouliquen (1999).
L0_OVER_D_GLASS_BEADS: float = 1.65


#: Smallest relative gap (mu2 - mu_s)/mu_s of a material (see Material).
_MIN_FRICTION_GAP = 1e-9


@dataclass(frozen=True)
class Material:
    """Parameters of a granular material for the NGF model (validated, frozen).

    Parameters
    ----------
    mu_s : float
        Static friction coefficient, ``mu_loc(I -> 0)`` (Eq. 2/3); ``theta_1 = arctan mu_s``.
    mu2 : float
        Limiting friction coefficient of the Jop rheology (Eq. 3); must exceed ``mu_s``.
    b : float
        Slope ``d mu_loc / dI`` at ``I = 0`` (Eq. 2); ``I0 = (mu2 - mu_s)/b``.
    A : float
        Dimensionless nonlocal amplitude (Eq. 5).
    phi : float
        Solid volume fraction, in (0, 1].
    rho_s : float
        Grain density in kg/m^3 (drops out of every dimensionless result).
    d : float
        Grain diameter in metres (only used to convert results to SI).
    """

    mu_s: float
    mu2: float
    b: float
    A: float
    phi: float = 0.6
    rho_s: float = 2450.0
    d: float = 0.5e-3

    def __post_init__(self) -> None:
        mu_s = check.positive("mu_s", self.mu_s)
        mu2 = check.positive("mu2", self.mu2)
        if mu2 <= mu_s * (1.0 + _MIN_FRICTION_GAP):
            # closer values leave no resolvable flowing range: theta_1 and theta_2
            # would be the same angle to within the round-off rule below
            raise ValueError(f"mu2 = {mu2!r} must exceed mu_s = {mu_s!r} by more than {_MIN_FRICTION_GAP:g} "
                             "relative (valid range: mu2 > mu_s (1 + 1e-9))")
        check.positive("b", self.b)
        # A^2 sets the diffusion rate (kappa = A^2): keep it a normal float
        check.in_range("A", self.A, 1e-100, 1e100)
        check.in_range("phi", self.phi, 0.0, 1.0, lo_open=True)
        check.positive("rho_s", self.rho_s)
        check.positive("d", self.d)
        for name in ("mu_s", "mu2", "b", "A", "phi", "rho_s", "d"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_I0(cls, mu_s: float, mu2: float, I0: float, A: float, phi: float = 0.6,
                rho_s: float = 2450.0, d: float = 0.5e-3) -> Material:
        """A material given Jop's ``I0`` (Eq. 3) instead of the slope ``b = (mu2 - mu_s)/I0``.

        Jop et al. (2005) quote ``mu_s``, ``mu2`` and ``I0``; the toolkit stores ``b`` (the slope
        of ``mu_loc`` at ``I = 0``, Eq. 2), so ``b = (mu2 - mu_s)/I0`` here, validated like
        every other field (``I0 > 0``; ``mu2 > mu_s`` first, so that the message names them).
        """
        i0 = check.positive("I0", I0)
        mu_s_value = check.positive("mu_s", mu_s)
        mu2_value = check.positive("mu2", mu2)
        if mu2_value <= mu_s_value * (1.0 + _MIN_FRICTION_GAP):
            raise ValueError(f"mu2 = {mu2_value!r} must exceed mu_s = {mu_s_value!r} by more than "
                             f"{_MIN_FRICTION_GAP:g} relative (valid range: mu2 > mu_s (1 + 1e-9))")
        return cls(mu_s=mu_s_value, mu2=mu2_value, b=(mu2_value - mu_s_value) / i0, A=A, phi=phi, rho_s=rho_s, d=d)

    @property
    def delta_mu(self) -> float:
        """``mu2 - mu_s`` (the paper's Delta mu)."""
        return self.mu2 - self.mu_s

    @property
    def I0(self) -> float:
        """``I0 = Delta mu / b`` of the Jop rheology (Eq. 3)."""
        return self.delta_mu / self.b

    @property
    def theta1_deg(self) -> float:
        """``theta_1 = arctan(mu_s)`` in degrees: no flow at any H below it."""
        return math.degrees(math.atan(self.mu_s))

    @property
    def theta2_deg(self) -> float:
        """``theta_2 = arctan(mu2)`` in degrees."""
        return math.degrees(math.atan(self.mu2))

    def replace(self, **changes: float) -> Material:
        """A copy with some parameters changed (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = sorted(set(changes) - set(values))
        if unknown:
            raise ValueError(f"{unknown[0]} is not a Material parameter (valid: {', '.join(values)})")
        values.update(changes)
        return Material(**values)


#: Glass beads.  Local parameters mu_s = 0.382, mu2 = 0.643, b = 0.938 and
#: rho_s = 2450 kg/m^3 from Jop, Forterre & Pouliquen, J. Fluid Mech. 541, 167
#: (2005); nonlocal amplitude A = 0.48 from Henann & Kamrin, PNAS 110, 6730
#: (2013).  The packing fraction is not given in the paper: phi = 0.6 is
#: *assumed* (the usual value for dense flows; it is consistent with B = 2.17
#: and beta = 0.136, since 2 sqrt(0.6 cos 25 deg)/(5 * 0.136) = 2.17).
#: d = 0.5 mm is the bead size of Jop et al. and only matters for SI output.
GLASS_BEADS = Material(mu_s=0.382, mu2=0.643, b=0.938, A=0.48, phi=0.6, rho_s=2450.0, d=0.5e-3)


def _as_mu(theta_deg: ArrayLike) -> np.ndarray:
    theta = check.real_array("theta_deg", theta_deg)
    if not np.all(np.isfinite(theta)) or np.any((theta <= 0) | (theta >= 90)):
        bad = float(theta[~(np.isfinite(theta) & (theta > 0) & (theta < 90))].ravel()[0])
        raise ValueError(f"theta_deg = {bad!r} is outside the valid range (0, 90)")
    return np.tan(np.radians(theta))


#: Largest |mu| accepted: above tan(theta) for every double theta < 90 deg (3.5e15); beyond,
#: k I_loc and friends overflow for no physical purpose.
_MU_LIMIT = 1e16

# An angle given in degrees and converted by tan(radians(.)) lands a few ulps
# off arctan(mu_s); such an angle *is* theta_1 and must give the limiting answer.
_ANGLE_ROUNDOFF = 8 * np.finfo(float).eps
_EPS = float(np.finfo(float).eps)


def _outside_flowing_range(mu: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks (at or below lo, at or above hi), with a relative tolerance of a few ulps."""
    return mu <= lo * (1 + _ANGLE_ROUNDOFF), mu >= hi * (1 - _ANGLE_ROUNDOFF)


def _scalar_or_array(x: np.ndarray) -> float | np.ndarray:
    return float(x) if x.ndim == 0 else x


class _ReadOnlyOnceBuilt(ABCMeta):
    """The metaclass of :class:`Rheology`: an instance becomes read-only once its construction,
    the outermost ``__init__`` (a user's subclass included), has returned.

    A rheology is a value: inclines, problems and results hold it, records describe it and
    ``==``/``hash`` compare its attributes, so a constant changed after the fact would change
    every result that holds it and the hash of a dictionary key.  Sealing here, after
    ``__init__``, keeps the subclassing contract (``self.c = c`` in ``__init__``, as a user
    writes it) that a frozen dataclass would break.  Copies and unpickled instances carry the
    seal with their ``__dict__``; ``functools.cached_property`` (which writes ``__dict__``
    directly) still caches.
    """

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        obj = super().__call__(*args, **kwargs)
        object.__setattr__(obj, "_built", True)
        return obj


class Rheology(metaclass=_ReadOnlyOnceBuilt):
    """A local rheology in the unified NGF form (docs/design.md, section 1).

    Every dynamical form of the paper (Eqs. 6, 7, 17) is
    ``t0 dg/dt = A^2 d^2 g_zz + k(mu) g (I_loc(mu) - I_g)``; a rheology is the
    pair ``(I_loc, k)`` with its validity range.  To pose your own, subclass
    and define :meth:`I_loc` and :meth:`k` for ``mu`` inside
    ``(mu_min, mu_max)`` and the property :attr:`mu_max`; every solver and
    analysis of the toolkit then accepts it.  Optional:

    * :meth:`source` -- ``k I_loc``, the coefficient of ``g`` in the
      linearised dynamics about ``g = 0``; the default is that product inside
      the flowing range.  Override it to analyse layers *below* ``theta_1``
      (where it is negative and ``I_loc`` is not defined).
    * parameters of its own (e.g. ``c`` and ``n`` of a power law): take them
      as keyword arguments of ``__init__(material, **parameters)`` and return
      them from :meth:`parameters`; :meth:`with_parameters` then rebuilds the
      rheology with changed values (calibration fits them, exports record
      them, so a result can be recomputed from its record alone).
    * :attr:`name` -- a short name for results and tables (default: the class
      name in lower case).
    * :meth:`source_inverse`, :meth:`source_gradient`,
      :meth:`source_inverse_gradient` -- the inverse of the source and the
      derivatives in the parameters that calibration and ``theta_stop`` use;
      the defaults (bisection, differences) need only an increasing source,
      closed forms are faster and exact.

    A rheology must be picklable (parallel sweeps send it to worker
    processes): define it at module level, not inside a function.

    A rheology is read-only once built (its ``__init__`` has returned): assigning or
    deleting an attribute then raises ``AttributeError``; :meth:`with_parameters` builds a
    changed copy.
    """

    #: short name used by the CLI and in results (subclasses: default the class name in lower case)
    name: str = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if not cls.__dict__.get("name"):
            cls.name = cls.__name__.lower()

    def __init__(self, material: Material) -> None:
        if not isinstance(material, Material):
            raise ValueError(f"material must be a Material, got {material!r}")
        self.material = material

    def __repr__(self) -> str:
        own = "".join(f", {k}={v!r}" for k, v in self.parameters().items())
        return f"{type(self).__name__}({self.material!r}{own})"

    # -- parameters -----------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        """The rheology's own parameters (beyond the :class:`Material`), by keyword name.

        ``type(self)(self.material, **self.parameters())`` rebuilds an equal
        rheology.  The built-in Jop and linear rheologies have none.
        """
        return {}

    def with_parameters(self, **changes: float) -> Rheology:
        """A copy with changed parameters: material fields (``A``, ``mu_s``, ...) or the rheology's own.

        Raises ``ValueError`` naming a parameter that is neither.
        """
        own = self.parameters()
        material_fields = {f.name for f in fields(Material)}
        unknown = sorted(set(changes) - material_fields - set(own))
        if unknown:
            raise ValueError(
                f"{unknown[0]} is not a parameter of the {self.name} rheology "
                f"(material: {', '.join(sorted(material_fields))}; own: {', '.join(own) or 'none'})"
            )
        mat = {k: v for k, v in changes.items() if k in material_fields}
        material = self.material.replace(**mat) if mat else self.material
        return type(self)(material, **{**own, **{k: v for k, v in changes.items() if k in own}})

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.__dict__ == other.__dict__

    def __setattr__(self, name: str, value: Any) -> None:
        if self.__dict__.get("_built"):
            raise AttributeError(f"cannot set {name!r}: a {type(self).__name__} is read-only once built (results and "
                                 "inclines hold it); build a changed one with rheology.with_parameters(...)")
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        if self.__dict__.get("_built"):
            raise AttributeError(f"cannot delete {name!r}: a {type(self).__name__} is read-only once built")
        object.__delattr__(self, name)

    # -- branch behaviour the solvers ask the model about --------------------------------
    @property
    def subcritical_onset(self) -> bool:
        """Rest loses stability at H_start to a branch that runs *backwards* (subcritical).

        False (the default, every built-in law of the paper): the flowing branch leaves
        rest at H_stop towards thicker layers, and the steady solver continues it from
        there.  A law that returns True must give :meth:`upper_branch_start`: its flowing
        state is then found by Newton from that profile, since a continuation from the
        onset would start on the unstable lower branch.
        """
        return False

    def upper_branch_start(self, theta_deg: float, z_top: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """A first guess ``g(z)`` on the stable upper branch (laws with :attr:`subcritical_onset`).

        The local profile of the upper branch, without the base boundary layer (the solver
        adds it); None for laws whose flowing state is continued from the onset.
        """
        return None

    def __hash__(self) -> int:
        return hash((type(self), tuple(sorted(self.__dict__.items()))))

    # -- validity -----------------------------------------------------------
    @property
    def mu_min(self) -> float:
        """Lower end of the flowing range: ``mu_s``."""
        return self.material.mu_s

    @property
    @abstractmethod
    def mu_max(self) -> float:
        """Upper end of the range with steady flow (``mu2``, or inf)."""

    @property
    def theta_range_deg(self) -> tuple[float, float]:
        """``(theta_1, theta_2)`` in degrees, the angles with steady flow for some H."""
        return (math.degrees(math.atan(self.mu_min)), math.degrees(math.atan(self.mu_max)))

    def flow_masks(self, mu: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The one angle rule: masks ``(static, runaway)`` of ``mu = tan theta``.

        ``static``: at or below ``theta_1`` (H_stop = inf), ``runaway``: at or
        above ``theta_2`` (H_stop = 0), each with a relative tolerance of
        ``8 eps`` in ``mu`` -- an angle given in degrees lands a few ulps off
        ``arctan(mu_s)`` after ``tan(radians(.))``, and such an angle *is*
        ``theta_1``.  Used by :meth:`hstop`, the incline problem and the H_stop
        policy (:mod:`ngf_spectral.analysis.hstop`) alike.
        """
        return _outside_flowing_range(np.asarray(mu, dtype=float), self.mu_min, self.mu_max)

    def _check_mu(self, mu: ArrayLike) -> np.ndarray:
        m = check.real_array("mu", mu)
        if m.ndim == 0 and self.mu_min < float(m) < self.mu_max and float(m) <= _MU_LIMIT:
            return m  # one angle (every solve checks it several times): no array reductions
        ok = np.isfinite(m) & (m > self.mu_min) & (m < self.mu_max) & (m <= _MU_LIMIT)
        if not np.all(ok):
            bad = float(m[~ok].ravel()[0])
            hi = f"{self.mu_max:g})" if self.mu_max <= _MU_LIMIT else f"{_MU_LIMIT:g}]"
            raise ValueError(
                f"mu = {bad!r} is outside the valid range ({self.mu_min:g}, {hi} of the {self.name} rheology"
            )
        return m

    def _check_source_mu(self, mu: ArrayLike) -> np.ndarray:
        """``mu`` where :meth:`source` is defined: finite and below ``mu_max``."""
        m = check.real_array("mu", mu)
        bad_mask = (m >= self.mu_max) | (np.abs(m) > _MU_LIMIT)
        if np.any(bad_mask):
            bad = float(m[bad_mask].ravel()[0])
            hi = f"{self.mu_max:g})" if self.mu_max <= _MU_LIMIT else f"{_MU_LIMIT:g}]"
            raise ValueError(
                f"mu = {bad!r} is outside the valid range [-{_MU_LIMIT:g}, {hi} where the {self.name} "
                "source is defined" + (" (at or above mu2 there is no steady state)" if hi.endswith(")") else "")
            )
        return m

    def _finite(self, what: str, mu: np.ndarray, out: ArrayLike) -> float | np.ndarray:
        """``out`` if finite, else a ValueError (the material's parameters make it overflow)."""
        if isinstance(out, float) and math.isfinite(out):  # (np.float64 is a float)
            return float(out)
        o = np.asarray(out, dtype=float)
        if not np.all(np.isfinite(o)):
            bad = float(np.broadcast_to(mu, o.shape)[~np.isfinite(o)].ravel()[0])
            raise ValueError(f"{what}(mu = {bad!r}) of the {self.name} rheology overflows for {self.material!r}")
        return _scalar_or_array(o)

    # -- the rheology -------------------------------------------------------
    @abstractmethod
    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        """Inverse local rheology ``I = mu_loc^{-1}(mu)``."""

    @abstractmethod
    def k(self, mu: ArrayLike) -> float | np.ndarray:
        """Rate ``k(mu) > 0`` multiplying ``g (I_loc - I_g)`` in the dynamics."""

    def I_loc_derivative(self, mu: ArrayLike) -> float | np.ndarray:
        """``d I_loc/d mu = 1/mu_loc'(I)``, which the well-posedness criterion needs.

        Optional: the local criterion (:mod:`ngf_spectral.model.wellposedness`) uses
        ``nu = I mu_loc'(I)/mu = I_loc/(mu dI_loc/dmu)``.  The built-in rheologies give it in
        closed form; this default refuses (a difference quotient would make the roots of the
        criterion, where ``nu`` is a small difference of large terms, only as good as the step).
        """
        raise ValueError(f"the {self.name} rheology defines no derivative I_loc_derivative(mu) = 1/mu_loc'(I), "
                         "which the well-posedness criterion needs: define it in the class")

    def mu_loc(self, I: ArrayLike) -> float | np.ndarray:
        """The local rheology ``mu_loc(I)``, the inverse of :meth:`I_loc`, for ``I > 0``.

        The default bisects ``I_loc(mu) - I`` in ``(mu_min, mu_max)`` (every value at once, to
        adjacent doubles); it assumes ``I_loc`` increases.  An ``I`` beyond what ``I_loc``
        reaches below ``mu_max`` is refused.  The built-in rheologies have closed forms.
        """
        i = self._check_inertial_number(I)
        flat = i.ravel()
        lo = np.full(flat.shape, self.mu_min + 4.0 * _EPS * max(abs(self.mu_min), 1.0))
        if math.isfinite(self.mu_max):
            top = self.mu_max - 4.0 * _EPS * max(abs(self.mu_max), 1.0)
        else:
            top = lo[0] + 1.0
            while float(self.I_loc(top)) < float(np.max(flat)) and top < _MU_LIMIT:
                top = min(lo[0] + 2.0 * (top - lo[0]), _MU_LIMIT)
        hi = np.full(flat.shape, top)
        beyond = np.asarray(self.I_loc(hi), dtype=float) < flat
        if np.any(beyond):
            raise ValueError(f"I = {float(flat[beyond][0])!r} is beyond the largest inertial number "
                             f"{float(self.I_loc(top)):.6g} of the {self.name} rheology (reached as mu -> {self.mu_max:g})")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            active = np.flatnonzero((mid > lo) & (mid < hi))
            if active.size == 0:
                break
            up = np.asarray(self.I_loc(mid[active]), dtype=float) >= flat[active]
            hi[active[up]] = mid[active[up]]
            lo[active[~up]] = mid[active[~up]]
        return _scalar_or_array((0.5 * (lo + hi)).reshape(i.shape))

    def _check_inertial_number(self, I: ArrayLike) -> np.ndarray:
        i = check.real_array("I", I)
        bad = ~np.isfinite(i) | (i <= 0)
        if np.any(bad):
            raise ValueError(f"I = {float(i[bad].ravel()[0])!r} is outside the valid range (0, inf) of the "
                             f"inertial number")
        return i

    def source(self, mu: ArrayLike) -> float | np.ndarray:
        """``k(mu) I_loc(mu)``, the coefficient of ``g`` in the linearised dynamics (Eq. 10).

        The built-in rheologies define it for every ``mu`` below ``mu_max``
        (negative for ``mu < mu_s``).  This default is the product inside the
        flowing range ``(mu_min, mu_max)`` and raises below it: override it to
        analyse layers at or below ``theta_1``.
        """
        m = check.real_array("mu", mu)
        if np.any(m <= self.mu_min):
            bad = float(m[m <= self.mu_min].ravel()[0])
            raise ValueError(
                f"mu = {bad!r} is at or below mu_min = {self.mu_min:g}, where the {self.name} rheology "
                "defines no source k I_loc (override Rheology.source to analyse layers below theta_1)"
            )
        m = self._check_mu(m)
        k = self._user_output("k", m, self.k(m), strict=True)
        return self._finite("source", m, k * self._user_output("I_loc", m, self.I_loc(m), strict=False))

    def _user_output(self, what: str, m: np.ndarray, out: Any, *, strict: bool) -> np.ndarray:
        """``out = self.<what>(m)`` checked against the contract: real, finite, ``m``'s shape, and
        ``> 0`` (k) or ``>= 0`` (I_loc) in the flowing range.  A user rheology breaking it gave
        NaN from hstop (sqrt of a negative source), numpy's TypeError (a list) or "b = -2.6 is
        outside the valid range" (k < 0) -- now one message naming the method."""
        try:
            raw = np.asarray(out)
            if raw.dtype.kind not in "fiu":  # complex (its imaginary part would be dropped), str, object
                raise TypeError
            o = raw.astype(float)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}.{what}(mu) must return real numbers, got {check.show(out)}") from None
        if o.shape != m.shape:
            if o.size != 1:
                raise ValueError(f"{self.name}.{what}(mu) returned shape {o.shape} for mu of shape {m.shape}")
            o = np.full(m.shape, float(o.ravel()[0]))
        bad = ~np.isfinite(o) | ((o <= 0) if strict else (o < 0))
        if np.any(bad):
            i = np.flatnonzero(bad.ravel())[0]
            need = "> 0" if strict else ">= 0"
            raise ValueError(f"{self.name}.{what}(mu = {float(m.ravel()[i])!r}) = {float(o.ravel()[i])!r}: it must "
                             f"be finite and {need} inside the flowing range ({self.mu_min:g}, {self.mu_max:g})")
        return o

    def xi(self, mu: ArrayLike) -> float | np.ndarray:
        """Cooperativity length ``xi(mu)/d = A / sqrt(|k I_loc|)`` (Eqs. 5 and 8)."""
        s = np.abs(np.asarray(self.source(mu), dtype=float))
        with np.errstate(divide="ignore"):
            out = self.material.A / np.sqrt(s)
        return _scalar_or_array(out)

    def hstop(self, theta_deg: ArrayLike) -> float | np.ndarray:
        """Closed-form stopping height ``H_stop/d`` for the paper's BCs (Eq. 11).

        The growth rate of the mode ``cos(pi z / 2H)`` of the linearised dynamics
        is ``-pi^2 A^2/(4 H^2) + k I_loc``, so ``H_stop = (pi A/2)/sqrt(k I_loc)
        = (pi/2) xi``.  At or below ``theta_1`` the result is ``inf`` (no flow at
        any thickness); at or above ``theta_2`` it is ``0`` (every layer flows --
        for the Jop and consistent rheologies there is then no steady state, the
        layer accelerates).
        """
        mu = _as_mu(theta_deg)
        out = np.empty_like(mu)
        static, runaway = self.flow_masks(mu)
        inside = ~(static | runaway)
        out[static] = np.inf
        out[runaway] = 0.0
        if np.any(inside):
            src = np.asarray(self.source(mu[inside]), dtype=float)
            with np.errstate(divide="ignore"):  # a user law with I_loc = 0 there: no growth, H_stop = inf
                out[inside] = 0.5 * math.pi * self.material.A / np.sqrt(src)
        return _scalar_or_array(out)

    # -- the stability condition, inverted (calibration, theta_stop) ----------------
    # The static layer of thickness H flows when k I_loc(tan theta)/A^2 exceeds the
    # leading eigenvalue lambda_1(H) of -d^2/dz^2 (Eqs. 10-11): the calibration fits
    # that condition, so it needs the source, its inverse and their derivatives in the
    # parameters.  These defaults work for any rheology whose source increases through
    # the flowing range; the built-in rheologies override them with closed forms.
    def parameter_values(self) -> dict[str, float]:
        """Every parameter by name: the material's fields, then the rheology's own (:meth:`parameters`)."""
        return {**{f.name: float(getattr(self.material, f.name)) for f in fields(Material)}, **self.parameters()}

    def _check_parameter_names(self, names: Sequence[str]) -> None:
        values = self.parameter_values()
        unknown = [k for k in names if k not in values]
        if unknown:
            raise ValueError(f"{unknown[0]} is not a parameter of the {self.name} rheology (material: "
                             f"{', '.join(f.name for f in fields(Material))}; own: {', '.join(self.parameters()) or 'none'})")

    def _check_source_value(self, s: ArrayLike) -> np.ndarray:
        """``s`` where :meth:`source_inverse` is defined: >= 0, ``+inf`` included (H -> 0, the
        limit theta_stop -> theta_2)."""
        v = check.real_array("s", s, allow_inf=True)
        bad = v < 0
        if np.any(bad):
            raise ValueError(f"s = {float(v[bad].ravel()[0])!r} is outside the valid range [0, inf) of the "
                             f"{self.name} source's inverse")
        return v

    def source_inverse(self, s: ArrayLike) -> float | np.ndarray:
        """The friction ``mu`` in the flowing range where ``source(mu) = s``, for ``s >= 0``.

        ``theta_stop(H) = arctan(source_inverse(A^2 lambda_1(H)))``: the angle at which a
        layer of thickness H starts to flow (the inverse of Eq. 11, for any BCs through
        ``lambda_1``).  ``s = 0`` gives ``mu_min``; an ``s`` the source does not reach
        below ``mu_max`` gives (a few ulps below) ``mu_max``, or ``1e16`` without an
        upper limit.

        The default bisects ``source(mu) - s`` in ``(mu_min, mu_max)``, every value at
        once, down to adjacent doubles (about 55 evaluations of :meth:`source`).  The
        source is sampled on a grid first (385 points, geometric from ``mu_min``): if it is
        not increasing, the bracket is the grid's first crossing -- the lowest flowing
        angle, the physical root -- and a UserWarning says so.
        """
        sv = self._check_source_value(s)
        flat = sv.ravel()
        lo0 = self.mu_min + 4.0 * _EPS * max(abs(self.mu_min), 1.0)  # source raises at mu_min itself
        lo = np.full(flat.shape, lo0)
        if math.isfinite(self.mu_max):
            hi = np.full(flat.shape, self.mu_max - 4.0 * _EPS * max(abs(self.mu_max), 1.0))
        else:  # no upper limit: double the bracket until the source exceeds s
            hi = np.full(flat.shape, lo0 + 1.0)
            short = np.asarray(self.source(hi), dtype=float) < flat
            while np.any(short) and np.max(hi) < _MU_LIMIT:
                hi[short] = np.minimum(lo0 + 2.0 * (hi[short] - lo0), _MU_LIMIT)
                short = np.asarray(self.source(hi), dtype=float) < flat
        beyond = np.asarray(self.source(hi), dtype=float) < flat
        # The lowest flowing angle is the physical root: a layer tilted up from rest starts at
        # the first mu where the source reaches s.  Bisection of a non-monotone source on the
        # whole range picked an arbitrary crossing (25.65 deg where a 3 d layer already flows
        # from 22.60), so the first crossing is bracketed on a grid first.
        top = float(np.max(hi)) if hi.size else lo0
        grid = lo0 + (top - lo0) * np.concatenate([[0.0], np.logspace(-12.0, 0.0, 384)])
        values = np.asarray(self.source(grid), dtype=float)
        if np.any(np.diff(values) < 0):
            import warnings

            warnings.warn(f"the source of the {self.name} rheology is not increasing in its flowing range: "
                          "source_inverse (theta_stop) takes the lowest mu at which it reaches s",
                          UserWarning, stacklevel=check.user_stacklevel())
            reach = values[None, :] >= flat[:, None]
            j = np.argmax(reach, axis=1)
            found = reach[np.arange(flat.size), j] & ~beyond & (flat > 0)
            lo = np.where(found & (j > 0), grid[np.maximum(j - 1, 0)], lo)
            hi = np.where(found, np.minimum(grid[j], hi), hi)
        for _ in range(200):  # 1e16 to an ulp of 1e-16 is ~110 halvings
            mid = 0.5 * (lo + hi)
            active = np.flatnonzero((mid > lo) & (mid < hi) & ~beyond & (flat > 0))
            if active.size == 0:
                break
            up = np.asarray(self.source(mid[active]), dtype=float) >= flat[active]
            hi[active[up]] = mid[active[up]]
            lo[active[~up]] = mid[active[~up]]
        out = np.where(beyond, hi, np.where(flat > 0, 0.5 * (lo + hi), self.mu_min))
        return _scalar_or_array(out.reshape(sv.shape))

    def source_gradient(self, mu: ArrayLike, names: Sequence[str]) -> np.ndarray:
        """``d source / d p`` at fixed ``mu`` for each parameter in ``names`` (material
        fields or the rheology's own): shape ``(mu.size, len(names))``.

        The default differences :meth:`source` of :meth:`with_parameters` (central, step
        1e-5 relative; one-sided where a neighbour is not a valid rheology).
        """
        self._check_parameter_names(names)
        m = np.atleast_1d(np.asarray(mu, dtype=float)).ravel()
        values = self.parameter_values()
        out = np.empty((m.size, len(names)))
        for j, k in enumerate(names):
            v = values[k]
            h = 1e-5 * abs(v) if v != 0.0 else 1e-8
            side: dict[float, np.ndarray] = {}
            for sgn in (1.0, -1.0):
                try:
                    side[sgn] = np.asarray(self.with_parameters(**{k: v + sgn * h}).source(m), dtype=float)
                except ValueError:  # outside the material's or the rheology's valid range
                    pass
            if len(side) == 2:
                out[:, j] = (side[1.0] - side[-1.0]) / (2.0 * h)
            elif side:
                sgn, f = next(iter(side.items()))
                out[:, j] = sgn * (f - np.asarray(self.source(m), dtype=float)) / h
            else:
                raise ValueError(f"cannot vary {k} = {v!r} of the {self.name} rheology by {h:.3g} either way")
        return out

    def source_inverse_gradient(self, s: ArrayLike, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Derivatives of :meth:`source_inverse`: ``(d mu/d s, d mu/d p at fixed s)``, shapes
        ``(s.size,)`` and ``(s.size, len(names))``.

        The default is the implicit function theorem at ``mu = source_inverse(s)``:
        ``d mu/d s = 1/source'(mu)``, ``d mu/d p = -(d source/d p)/source'(mu)``, with
        ``source'`` by central differences inside the flowing range.
        """
        mu = np.atleast_1d(np.asarray(self.source_inverse(s), dtype=float)).ravel()
        h = 1e-6 * np.maximum(np.abs(mu), 1e-3)
        h = np.minimum(h, 0.5 * (mu - self.mu_min))
        if math.isfinite(self.mu_max):
            h = np.minimum(h, 0.5 * (self.mu_max - mu))
        slope = (np.asarray(self.source(mu + h), dtype=float) - np.asarray(self.source(mu - h), dtype=float)) / (2 * h)
        return 1.0 / slope, -self.source_gradient(mu, names) / slope[:, None]

    def local_term(self, theta_deg: float) -> LocalTerm | None:
        """The steady nonlinearity ``f(g, s)`` at ``theta_deg`` when it is not ``a g - b g^2/s``.

        Default None: the quadratic of Eqs. 7/17 with :meth:`steady_coefficients`.
        A rheology whose dynamics has another local term (e.g.
        :class:`~ngf_spectral.model.velocity_weakening.VelocityWeakeningRheology`)
        returns a :class:`~ngf_spectral.model.local_term.LocalTerm`;
        the incline problem then carries it to every solver.
        """
        return None

    def steady_coefficients(self, theta_deg: float) -> tuple[float, float]:
        """Coefficients ``(a, b)`` of the steady problem ``g'' + a g - b g^2/sqrt(z + z_top) = 0``.

        With lengths in ``d`` and ``g`` in ``sqrt(G/d)``: ``a = k I_loc / A^2`` and
        ``b = k mu / (A^2 sqrt(phi cos theta))`` (from Eq. 7 with the stresses Eq. 9).
        """
        theta = check.angle_deg("theta_deg", theta_deg)
        mu = math.tan(math.radians(theta))
        self._check_mu(mu)
        A2 = self.material.A**2
        a = float(self.source(mu)) / A2
        k = float(self._user_output("k", np.asarray(mu), self.k(mu), strict=True))
        b = k * mu / (A2 * math.sqrt(self.material.phi * math.cos(math.radians(theta))))
        if not (math.isfinite(a) and math.isfinite(b)):
            # in the user's parameters: a and b are internal names (issue 12, "Messages")
            m = self.material
            raise ValueError(f"theta_deg = {theta!r} with b = {m.b!r}, A = {m.A!r}, phi = {m.phi!r}: the "
                             f"fluidity scale sqrt(phi)/b (or the rate k/A^2) leaves the doubles here "
                             f"(source {a:.3g}, g^2 coefficient {b:.3g}); valid range: b/sqrt(phi) and 1/A^2 "
                             "up to about 1e300")
        return a, b


class LinearRheology(Rheology):
    """Linear rheology ``mu = mu_s + b I`` (Eq. 2) and its dynamics (Eq. 6).

    ``I_loc = (mu - mu_s)/b``, ``k = b``; steady flow for every ``mu > mu_s``.
    Its stopping height, mentioned but not printed in the paper, is
    ``H_stop/d = (pi A / 2) / sqrt(tan theta - mu_s)``.
    """

    name = "linear"

    @property
    def mu_max(self) -> float:
        return math.inf

    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        return self._finite("I_loc", m, (m - self.material.mu_s) / self.material.b)

    def k(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        return self._finite("k", m, np.full_like(m, self.material.b))

    def source(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_source_mu(mu)
        return self._finite("source", m, m - self.material.mu_s)

    def I_loc_derivative(self, mu: ArrayLike) -> float | np.ndarray:
        """``d I_loc/d mu = 1/b``."""
        m = self._check_mu(mu)
        return self._finite("I_loc_derivative", m, np.full_like(m, 1.0 / self.material.b))

    def mu_loc(self, I: ArrayLike) -> float | np.ndarray:
        """``mu_s + b I`` (Eq. 2)."""
        i = self._check_inertial_number(I)
        return self._finite("mu_loc", i, self.material.mu_s + self.material.b * i)

    # closed forms of the source ``mu - mu_s`` (a subclass with another source gets the defaults)
    def _own_source(self) -> bool:
        return type(self).source is LinearRheology.source

    def source_inverse(self, s: ArrayLike) -> float | np.ndarray:
        """``mu = mu_s + s``."""
        if not self._own_source():
            return super().source_inverse(s)
        return _scalar_or_array(self.material.mu_s + self._check_source_value(s))

    def source_gradient(self, mu: ArrayLike, names: Sequence[str]) -> np.ndarray:
        """``d source/d mu_s = -1``; no other parameter enters."""
        if not self._own_source():
            return super().source_gradient(mu, names)
        m = np.atleast_1d(check.real_array("mu", mu)).ravel()
        return _gradient_columns(self, names, m.size, {"mu_s": -np.ones_like(m)})

    def source_inverse_gradient(self, s: ArrayLike, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """``d mu/d s = 1``, ``d mu/d mu_s = 1``."""
        if not self._own_source():
            return super().source_inverse_gradient(s, names)
        sv = np.atleast_1d(self._check_source_value(s)).ravel()
        return np.ones_like(sv), _gradient_columns(self, names, sv.size, {"mu_s": np.ones_like(sv)})


def _gradient_columns(rheology: Rheology, names: Sequence[str], size: int, columns: Mapping[str, np.ndarray]
                      ) -> np.ndarray:
    """``(size, len(names))``: the given columns by name, zeros for the parameters that do not enter."""
    rheology._check_parameter_names(names)
    out = np.zeros((size, len(names)))
    for j, k in enumerate(names):
        if k in columns:
            out[:, j] = columns[k]
    return out


class _JopSource(Rheology):
    """The source ``k I_loc = Delta mu (mu - mu_s)/(mu2 - mu)`` of the Jop dynamics (Eq. 7),
    which the consistent rheology shares (Eq. 17: ``(pi^2 A^2/4)/H_stop^2``, with H_stop
    from Eq. 11), in closed form with its inverse and their derivatives.

    For ``mu <= mu_s`` it is the same analytic continuation (negative: rest is stable;
    the paper's footnote allows any monotone extension).
    """

    def source(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_source_mu(mu)
        mat = self.material
        return self._finite("source", m, mat.delta_mu * (m - mat.mu_s) / (mat.mu2 - m))

    def _own_source(self) -> bool:
        return type(self).source is _JopSource.source  # a subclass with another source gets the defaults

    def source_inverse(self, s: ArrayLike) -> float | np.ndarray:
        """``mu = (mu2 s + Delta mu mu_s)/(s + Delta mu)``, in ``[mu_s, mu2)``."""
        if not self._own_source():
            return super().source_inverse(s)
        sv = self._check_source_value(s)
        mat = self.material
        dm = mat.delta_mu
        # written as mu2 - dm q, q = dm/(s + dm): finite (mu2) at s = inf, where the quotient is inf/inf
        return _scalar_or_array(mat.mu2 - dm * (dm / (sv + dm)))

    def source_gradient(self, mu: ArrayLike, names: Sequence[str]) -> np.ndarray:
        """``d/d mu_s = -(mu + mu2 - 2 mu_s)/(mu2 - mu)``, ``d/d mu2 = -((mu - mu_s)/(mu2 - mu))^2``."""
        if not self._own_source():
            return super().source_gradient(mu, names)
        m = np.atleast_1d(self._check_source_mu(mu)).ravel()
        mu_s, mu2 = self.material.mu_s, self.material.mu2
        return _gradient_columns(self, names, m.size, {"mu_s": -(m + mu2 - 2 * mu_s) / (mu2 - m),
                                                       "mu2": -((m - mu_s) / (mu2 - m)) ** 2})

    def source_inverse_gradient(self, s: ArrayLike, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """With ``D = s + Delta mu``: ``d mu/d s = Delta mu^2/D^2``, ``d mu/d mu_s = Delta mu (Delta mu + 2 s)/D^2``,
        ``d mu/d mu2 = s^2/D^2``."""
        if not self._own_source():
            return super().source_inverse_gradient(s, names)
        sv = np.atleast_1d(self._check_source_value(s)).ravel()
        dm = self.material.delta_mu
        q = dm / (sv + dm)  # 0 at s = inf
        r = 1.0 - q  # s/D
        return q * q, _gradient_columns(self, names, sv.size, {"mu_s": q * (q + 2 * r), "mu2": r * r})


class JopRheology(_JopSource):
    """Jop et al. rheology ``mu = mu_s + Delta mu/(I0/I + 1)`` (Eq. 3), dynamics Eq. 7.

    ``I_loc = I0 (mu - mu_s)/(mu2 - mu)``, ``k = b``; steady flow for
    ``mu_s < mu < mu2``.
    """

    name = "jop"

    @property
    def mu_max(self) -> float:
        return self.material.mu2

    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        mat = self.material
        return self._finite("I_loc", m, mat.I0 * (m - mat.mu_s) / (mat.mu2 - m))

    def k(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        return self._finite("k", m, np.full_like(m, self.material.b))

    def I_loc_derivative(self, mu: ArrayLike) -> float | np.ndarray:
        """``d I_loc/d mu = I0 Delta mu/(mu2 - mu)^2``."""
        m = self._check_mu(mu)
        mat = self.material
        return self._finite("I_loc_derivative", m, mat.I0 * mat.delta_mu / (mat.mu2 - m) ** 2)

    def mu_loc(self, I: ArrayLike) -> float | np.ndarray:
        """``mu_s + Delta mu I/(I0 + I)`` (Eq. 3)."""
        i = self._check_inertial_number(I)
        mat = self.material
        return self._finite("mu_loc", i, mat.mu_s + mat.delta_mu / (mat.I0 / i + 1.0))


@dataclass(frozen=True)
class _BChoice:
    beta: float | None = None
    B: float | None = None


class ConsistentRheology(_JopSource):
    """Local rheology consistent with the theory's own H_stop (Eqs. 15-17).

    ``I_loc(mu) = d / (B H_stop(arctan mu))`` with ``H_stop`` from Eq. 11, i.e.
    ``I_loc = (2 sqrt(Delta mu) / (pi A B)) sqrt((mu - mu_s)/(mu2 - mu))`` (Eq. 16),
    and ``k(mu) = (pi^2 A^2 B / 4) d / H_stop`` so that the dynamics is Eq. 17.

    Parameters
    ----------
    material : Material
    beta : float, optional
        Froude slope; with it ``B = 2 sqrt(phi cos theta)/(5 beta)`` *exactly*
        (first line of Eq. 15), which makes the collapse Eq. 18 exact.  Default
        ``BETA_GLASS_BEADS`` unless ``B`` is given.
    B : float, optional
        A constant ``B`` instead (second line of Eq. 15; ``B_JOP = 2.17``).
    """

    name = "consistent"

    def __init__(self, material: Material, beta: float | None = None, B: float | None = None) -> None:
        super().__init__(material)
        if beta is not None and B is not None:
            raise ValueError("give either beta (exact B) or a constant B, not both")
        if B is not None:
            self._choice = _BChoice(B=check.positive("B", B))
        else:
            self._choice = _BChoice(beta=check.froude_slope("beta", BETA_GLASS_BEADS if beta is None else beta))

    @property
    def beta(self) -> float | None:
        """The Froude slope defining the exact B, or None for a constant B."""
        return self._choice.beta

    def parameters(self) -> dict[str, float]:
        """``{"beta": beta}`` (exact B, Eq. 15 first line) or ``{"B": B}`` (constant B)."""
        return {"beta": self._choice.beta} if self._choice.beta is not None else {"B": float(self._choice.B)}  # type: ignore[arg-type]

    def with_parameters(self, **changes: float) -> Rheology:
        """As :meth:`Rheology.with_parameters`; giving ``B`` switches to a constant B, ``beta`` to the exact one."""
        if "beta" in changes and "B" in changes:
            raise ValueError("give either beta (exact B) or a constant B, not both")
        own = dict(changes)
        choice = {k: own.pop(k) for k in ("beta", "B") if k in own}
        base = super().with_parameters(**own) if own else self
        if not choice:
            return base
        return ConsistentRheology(base.material, **choice)

    @property
    def mu_max(self) -> float:
        return self.material.mu2

    def B(self, mu: ArrayLike) -> float | np.ndarray:
        """``B(mu)``: exact ``2 sqrt(phi cos(arctan mu))/(5 beta)`` or the constant (Eq. 15)."""
        m = check.real_array("mu", mu)
        if np.any(np.abs(m) > _MU_LIMIT):
            raise ValueError(f"mu = {float(m[np.abs(m) > _MU_LIMIT].ravel()[0])!r} is outside the valid range "
                             f"[-{_MU_LIMIT:g}, {_MU_LIMIT:g}]")
        if self._choice.B is not None:
            return _scalar_or_array(np.full_like(m, self._choice.B))
        assert self._choice.beta is not None
        cos_theta = 1.0 / np.sqrt(1.0 + m * m)
        return _scalar_or_array(2.0 * np.sqrt(self.material.phi * cos_theta) / (5.0 * self._choice.beta))

    def _hstop_mu(self, m: np.ndarray) -> np.ndarray:
        mat = self.material
        return 0.5 * math.pi * mat.A * np.sqrt((mat.mu2 - m) / (mat.delta_mu * (m - mat.mu_s)))

    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        return self._finite("I_loc", m, 1.0 / (np.asarray(self.B(m)) * self._hstop_mu(m)))

    def k(self, mu: ArrayLike) -> float | np.ndarray:
        m = self._check_mu(mu)
        A = self.material.A
        return self._finite("k", m, 0.25 * math.pi**2 * A**2 * np.asarray(self.B(m)) / self._hstop_mu(m))

    def I_loc_derivative(self, mu: ArrayLike) -> float | np.ndarray:
        """``d I_loc/d mu``: with ``q = (mu - mu_s)/(mu2 - mu)``, ``I_loc = c sqrt(q)/B(mu)``, so
        ``dI_loc/dmu = I_loc (q'/(2 q) - B'/B)``, ``q'/q = Delta mu/((mu - mu_s)(mu2 - mu))`` and
        ``B'/B = -mu/(2 (1 + mu^2))`` for the exact B (``cos theta = (1 + mu^2)^(-1/2)``), 0 for a constant."""
        m = self._check_mu(mu)
        mat = self.material
        dlog_q = mat.delta_mu / ((m - mat.mu_s) * (mat.mu2 - m))
        dlog_B = 0.0 if self._choice.B is not None else -m / (2.0 * (1.0 + m * m))
        return self._finite("I_loc_derivative", m, np.asarray(self.I_loc(m)) * (0.5 * dlog_q - dlog_B))

    # source: k I_loc = (pi^2 A^2/4)/H_stop^2, which equals the Jop source (_JopSource)


RHEOLOGY_NAMES: tuple[str, ...] = ("jop", "linear", "consistent")


def make_rheology(
    name: str, material: Material, *, beta: float | None = None, B: float | None = None,
    parameters: Mapping[str, float] | None = None,
) -> Rheology:
    """Build a rheology by name: ``"jop"``, ``"linear"``, ``"consistent"``, or a user's class.

    ``name = "package.module:ClassName"`` imports a :class:`Rheology` subclass and
    builds ``ClassName(material, **parameters)`` (the convention of
    :meth:`Rheology.parameters`); ``parameters`` apply to such classes only.
    """
    if not isinstance(name, str):
        raise ValueError(f"rheology must be one of {', '.join(RHEOLOGY_NAMES)} or 'module:Class', got {name!r}")
    if ":" in name:
        if beta is not None or B is not None:
            raise ValueError(f"beta/B apply to the consistent rheology, not to rheology = {name!r} "
                             "(pass its own parameters instead)")
        cls = load_rheology_class(name)
        try:
            return cls(material, **dict(parameters or {}))
        except TypeError as exc:
            raise ValueError(f"rheology = {name!r}: cannot build it with parameters {dict(parameters or {})}: "
                             f"{exc}") from None
    if parameters:
        raise ValueError(f"parameters {sorted(parameters)} apply to a user's rheology class "
                         f"('module:Class'), not to rheology = {name!r}")
    if name == "jop":
        return JopRheology(material)
    if name == "linear":
        return LinearRheology(material)
    if name == "consistent":
        return ConsistentRheology(material, beta=beta, B=B)
    raise ValueError(f"rheology = {name!r} is not one of {', '.join(RHEOLOGY_NAMES)} or 'module:Class'")


def rheology_or_jop(material: Material, rheology: Rheology | None) -> Rheology:
    """For functions whose ``material`` defaults to ``GLASS_BEADS``: the Jop law of
    ``material``, or the ``rheology`` object given -- which carries its material, so a
    ``material`` left at its default defers to it and any other one must equal it
    (:func:`resolve_rheology`)."""
    if rheology is None:
        return JopRheology(material)
    return resolve_rheology(rheology if material is GLASS_BEADS else material, rheology)


def rheology_class_path(rheology: Rheology) -> str:
    """``"module:QualName"`` of a rheology's class (what :func:`make_rheology` takes back)."""
    cls = type(rheology)
    return f"{cls.__module__}:{cls.__qualname__}"


def rheology_constants(rheology: Rheology, given: Mapping[str, float] | None = None) -> dict[str, float]:
    """The rheology's own constants, checked to rebuild it: ``type(r)(r.material, **constants) == r``.

    ``given`` (e.g. the CLI's ``--rheology-param`` values) are taken instead of
    :meth:`Rheology.parameters` when given.  A record holds these constants so that the
    result can be recomputed; a class whose constants do not rebuild it (its
    ``parameters()`` misses one, typically) is refused here -- never recorded without
    them and later rebuilt with its defaults.

    Raises
    ------
    ValueError
        The constants do not rebuild an equal rheology; the message names the
        attributes that differ and what to add.
    """
    own = dict(rheology.parameters()) if given is None else {str(k): float(v) for k, v in given.items()}
    cls = type(rheology)
    try:
        same = cls(rheology.material, **own) == rheology  # type: ignore[call-arg]
        rebuilt = cls(rheology.material, **own) if not same else rheology  # type: ignore[call-arg]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"the {rheology.name} rheology ({rheology_class_path(rheology)}) cannot be rebuilt from "
                         f"its constants {own}: {exc}; define parameters() returning every keyword of "
                         "__init__ besides the material") from None
    if not same:
        differ = sorted(k for k, v in vars(rheology).items() if vars(rebuilt).get(k, object()) is not v
                        and _differs(v, vars(rebuilt).get(k)))
        shown = ", ".join(f"{k}={vars(rheology)[k]!r}" for k in differ)
        raise ValueError(f"the {rheology.name} rheology ({rheology_class_path(rheology)}) is not captured by its "
                         f"constants {own}: rebuilt from them it differs in {shown or 'its attributes'}; define "
                         f"{cls.__name__}.parameters() returning them (e.g. {{{', '.join(repr(k) + ': self.' + k for k in differ)}}}) "
                         "so that a record can recompute the result")
    return own


def _differs(a: Any, b: Any) -> bool:
    try:
        return bool(np.any(a != b))
    except (TypeError, ValueError):
        return True


def describe_rheology(rheology: Rheology, given: Mapping[str, float] | None = None) -> dict[str, Any]:
    """What a record holds of a rheology: its name, every material constant and its own constants.

    Built-in laws by name (the consistent law with its ``beta`` or constant ``B``); any
    other class by ``rheology_class`` (``module:Class``) and ``rheology_parameters``
    (:func:`rheology_constants`, which refuses a class whose constants it cannot capture).
    """
    out: dict[str, Any] = {"rheology": rheology.name}
    out.update({f.name: getattr(rheology.material, f.name) for f in fields(rheology.material)})
    if isinstance(rheology, ConsistentRheology):
        out["beta"] = rheology.beta
        out["B"] = None if rheology.beta is not None else float(np.asarray(rheology.B(1.0)))
    elif type(rheology) not in (JopRheology, LinearRheology):
        out["rheology_class"] = rheology_class_path(rheology)
        out["rheology_parameters"] = rheology_constants(rheology, given)
    return out


def rheology_from_description(params: Mapping[str, Any]) -> Rheology:
    """The rheology a :func:`describe_rheology` mapping names (the inverse)."""
    if not isinstance(params, Mapping) or "rheology" not in params:
        raise ValueError("the record has no rheology (its parameters hold no 'rheology' key)")
    names = [f.name for f in fields(Material)]
    missing = [n for n in names if n not in params]
    if missing:
        raise ValueError(f"the record lacks the material parameters {missing}")
    material = Material(**{n: float(params[n]) for n in names})
    if "rheology_class" in params:
        own = params.get("rheology_parameters")
        if own is None:
            raise ValueError(f"the record names the rheology class {params['rheology_class']!r} but not its constants "
                             "(rheology_parameters): it cannot be rebuilt without guessing its defaults")
        return make_rheology(str(params["rheology_class"]), material, parameters=dict(own))
    name = str(params["rheology"])
    if name == "consistent":
        beta, B = params.get("beta"), params.get("B")
        return make_rheology(name, material, beta=None if beta is None else float(beta),
                             B=None if B is None or beta is not None else float(B))
    return make_rheology(name, material)


def load_rheology_class(path: str) -> type[Rheology]:
    """The :class:`Rheology` subclass named ``"package.module:ClassName"`` (imported).

    Raises ``ValueError`` with the reason when the module cannot be imported,
    has no such name, or the object is not a Rheology subclass.
    """
    import importlib

    module_name, _, qualname = path.partition(":")
    if not module_name or not qualname:
        raise ValueError(f"rheology = {path!r} must be 'package.module:ClassName'")
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"rheology = {path!r}: cannot import module {module_name!r} ({exc})") from None
    for part in qualname.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"rheology = {path!r}: module {module_name!r} has no {qualname!r}")
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, Rheology)):
        raise ValueError(f"rheology = {path!r} is not a Rheology subclass (got {obj!r})")
    return obj


def resolve_rheology(
    material: Material | Rheology,
    rheology: str | Rheology | None = None,
    *,
    beta: float | None = None,
    B: float | None = None,
) -> Rheology:
    """The one rule by which every entry point turns its arguments into a :class:`Rheology`.

    * ``(material, "jop" | "linear" | "consistent")``: built by :func:`make_rheology`;
      ``beta`` / ``B`` apply to the consistent rheology only and are an error otherwise.
    * ``(rheology_object)`` or ``(material, rheology_object)``: the object, which carries
      its own material and parameters; a ``material`` that differs from
      ``rheology_object.material``, or a ``beta`` / ``B``, is an error (never silently ignored).
    * ``rheology=None`` means ``"jop"`` for a material.
    """
    if isinstance(rheology, Rheology) or isinstance(material, Rheology):
        obj = rheology if isinstance(rheology, Rheology) else material
        assert isinstance(obj, Rheology)
        if isinstance(rheology, str):
            raise ValueError(f"rheology = {rheology!r} conflicts with the rheology object {obj!r} given as "
                             "the material argument: give one of them")
        if material is not obj and material != obj.material:
            raise ValueError(f"material = {material!r} conflicts with rheology.material = {obj.material!r}: "
                             "give the rheology object alone (it carries its material)")
        if beta is not None or B is not None:
            raise ValueError(f"beta/B apply to the consistent rheology by name; the rheology object {obj!r} "
                             "carries its own parameters (use rheology.with_parameters(...))")
        return obj
    if not isinstance(material, Material):
        raise ValueError(f"material must be a Material or a Rheology, got {material!r}")
    name = "jop" if rheology is None else rheology
    if not isinstance(name, str):
        raise ValueError(f"rheology must be one of {', '.join(RHEOLOGY_NAMES)} or a Rheology, got {name!r}")
    if name != "consistent" and (beta is not None or B is not None):
        which = "beta" if beta is not None else "B"
        raise ValueError(f"{which} = {beta if beta is not None else B!r} applies only to the consistent rheology, "
                         f"not to rheology = {name!r}")
    return make_rheology(name, material, beta=beta, B=B)


def hstop_empirical(
    theta_deg: ArrayLike, material: Material = GLASS_BEADS, L0_over_d: float = L0_OVER_D_GLASS_BEADS
) -> float | np.ndarray:
    """Empirical stopping height ``H_stop/d = L0 ((mu2 - mu_s)/(tan theta - mu_s) - 1)`` (Eq. 14).

    Forterre & Pouliquen (2003), fitted to Pouliquen (1999); ``inf`` at or below
    ``theta_1``, ``0`` at or above ``theta_2`` (where the formula reaches zero).
    """
    L0 = check.positive("L0_over_d", L0_over_d)
    if not isinstance(material, Material):
        raise ValueError(f"material must be a Material, got {material!r}")
    mu = _as_mu(theta_deg)
    out = np.empty_like(mu)
    static, runaway = _outside_flowing_range(mu, material.mu_s, material.mu2)
    inside = ~(static | runaway)
    out[static] = np.inf
    out[runaway] = 0.0
    m = mu[inside]
    out[inside] = np.maximum(L0 * (material.delta_mu / (m - material.mu_s) - 1.0), 0.0)
    return _scalar_or_array(out)

