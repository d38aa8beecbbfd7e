"""The incline a question is asked about, as one object: :class:`Incline`.

An incline is a rheology (which carries its material) on a rough slope with a
surface pressure regularisation ``z_top`` and two fluidity conditions.  It is
what every analysis of a layer needs besides the angle and the thickness, so
it is passed as one frozen value instead of the loose bundle ``(material,
rheology=, beta=, B=, z_top, surface, base)``, and it owns the questions that
depend on nothing else:

* :meth:`Incline.problem` -- the :class:`~ngf_spectral.model.problem.FluidityProblem`
  of a layer (Eq. 7 with the stresses of Eq. 9);
* :meth:`Incline.hstop` -- H_stop(theta), vectorised, any Robin BCs, one result
  type (:class:`Hstop`) and the one policy below;
* :meth:`Incline.theta_stop` -- its inverse, the angle at which a layer of
  thickness H starts to flow;
* :meth:`Incline.static_rate` -- the leading growth rate of rest ``g = 0``.

The H_stop policy (which formula, which limits, which error bound):

* ``theta <= theta_1`` (``mu <= mu_s``, including an angle a few ulps above
  ``arctan mu_s``: :meth:`Rheology.flow_masks <ngf_spectral.model.rheology.Rheology.flow_masks>`):
  ``inf`` -- the static layer is stable at every thickness;
* ``theta >= theta_2`` (Jop and consistent rheologies): ``0`` -- every layer
  flows (and accelerates: there is no steady state);
* the paper's BCs (Neumann surface, Dirichlet base): the closed form Eq. (11),
  ``H_stop = (pi A/2)/sqrt(k I_loc)`` (:meth:`Rheology.hstop`);
* any other Robin BCs: the closed-form root of the static layer's scalar
  equation (:func:`ngf_spectral.solvers.static_layer.static_hstop`),
  ``H_stop = (arctan(1/(ell_s sqrt a)) + arctan(1/(ell_b sqrt a)))/sqrt a``,
  ``a = k I_loc / A^2``.

Error estimate: the rounding of the formula (``HSTOP_RTOL = 4 eps``
relative) plus the rounding of the coefficient ``a`` from the angle, which
the map ``mu -> k I_loc`` amplifies near the ends of the flowing range by
``mu/(mu - mu_s)`` and ``mu/(mu2 - mu)`` (the factors ``mu - mu_s`` and ``mu2
- mu`` of every built-in rheology), carried through ``|d ln H/d ln a|``.  The
Chebyshev eigen solver (:func:`ngf_spectral.solvers.eigen.hstop_chebyshev`)
is the independent check in the tests.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.errors import NoSteadyStateError
from ngf_spectral.model.local_term import LocalTerm
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC, parse_bc
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    ConsistentRheology,
    JopRheology,
    LinearRheology,
    Material,
    Rheology,
    describe_rheology,
    resolve_rheology,
    rheology_constants,
    rheology_from_description,
)
from ngf_spectral.results import Result
from ngf_spectral.solvers.static_layer import (
    HSTOP_RTOL,
    hstop_log_slope,
    lowest_static_eigenvalue,
    static_hstop,
)

__all__ = ["Incline", "Hstop", "METHOD_EQ11", "METHOD_ROBIN", "METHOD_STATIC", "METHOD_RUNAWAY", "Z_TOP_DEFAULT"]

METHOD_EQ11 = "closed form (Eq. 11)"
METHOD_ROBIN = "eigenproblem (Robin BCs), closed-form root of its transcendental equation"
METHOD_STATIC = "theta <= theta_1 (stable at every H)"
METHOD_RUNAWAY = "theta >= theta_2 (every layer flows)"

#: The paper's surface pressure regularisation, in d (Eq. 9 with P ~ z + d/2).
Z_TOP_DEFAULT = 0.5

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Incline:
    """A rheology on a rough incline: everything about a layer except its angle and thickness.

    Parameters
    ----------
    rheology : Rheology
        The local law; it carries its :class:`~ngf_spectral.model.rheology.Material`.
    z_top : float
        Surface pressure regularisation in d (default 0.5, the paper's; 0 is the exact problem).
    surface, base : RobinBC or str
        Fluidity conditions (``"neumann"``, ``"dirichlet"``, ``"robin:ELL"``, ELL in d);
        the paper's are Neumann at the surface and Dirichlet at the base.
    constants : mapping or None
        The rheology's own constants *as given* (the CLI's ``--rheology-param``), for a
        user's class whose ``parameters()`` does not return them: checked here to
        rebuild the rheology, and recorded instead of ``parameters()``.  None: the
        rheology's ``parameters()``.

    Build one from the loose arguments of the older entry points with :meth:`build`;
    record it with :meth:`describe` and rebuild it with :meth:`from_description`.
    """

    rheology: Rheology
    z_top: float = Z_TOP_DEFAULT
    surface: RobinBC = NEUMANN
    base: RobinBC = DIRICHLET
    constants: tuple[tuple[str, float], ...] | Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.rheology, Rheology):
            raise ValueError(f"rheology must be a Rheology (e.g. make_rheology('jop', material)), "
                             f"got {self.rheology!r}")
        object.__setattr__(self, "z_top", check.in_range("z_top", self.z_top, 0.0, check.Z_TOP_MAX))
        object.__setattr__(self, "surface", parse_bc(self.surface))
        object.__setattr__(self, "base", parse_bc(self.base))
        if self.constants is not None:
            given = dict(self.constants.items() if isinstance(self.constants, Mapping) else self.constants)
            rheology_constants(self.rheology, given)  # refuse constants that do not rebuild it, now
            object.__setattr__(self, "constants", tuple(sorted((str(k), float(v)) for k, v in given.items())))

    @classmethod
    def build(cls, material: Material | Rheology | Incline | None, rheology: str | Rheology | None = None, *,
              beta: float | None = None, B: float | None = None, z_top: float = Z_TOP_DEFAULT,
              surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet") -> Incline:
        """The incline of the loose arguments ``(material | rheology, rheology=, beta=, B=, z_top, surface,
        base)`` (the rule of :func:`~ngf_spectral.model.rheology.resolve_rheology`).

        An :class:`Incline` given as ``material`` is returned as it is; any other argument
        given with it beside its defaults is an error (it would be ignored otherwise).
        ``material=None`` (the default of entry points whose material is optional) is the
        material of a rheology object given, else ``GLASS_BEADS``.
        """
        if material is None:
            material = rheology if isinstance(rheology, Rheology) else GLASS_BEADS
        if isinstance(material, Incline):
            given = {"rheology": (rheology, None), "beta": (beta, None), "B": (B, None),
                     "z_top": (z_top, Z_TOP_DEFAULT), "surface": (parse_bc(surface), NEUMANN),
                     "base": (parse_bc(base), DIRICHLET)}
            extra = [(name, v) for name, (v, default) in given.items() if v != default]
            if extra:
                raise ValueError(f"{extra[0][0]} = {extra[0][1]!r} conflicts with the Incline given (it carries "
                                 f"its own rheology, z_top and BCs): use dataclasses.replace(incline, ...)")
            return material
        if _keepable(material, rheology, beta, B, z_top, surface, base):
            sign = math.copysign(1.0, z_top) if type(z_top) is float else None
            return _built(cls, material, rheology, beta, B, z_top, surface, base, sign)  # type: ignore[arg-type]  # a class is hashable
        return _build_new(cls, material, rheology, beta, B, z_top, surface, base)

    # -- what it is ----------------------------------------------------------------------
    @property
    def material(self) -> Material:
        return self.rheology.material

    @property
    def paper_bcs(self) -> bool:
        """Neumann at the surface and Dirichlet at the base."""
        return self.surface == NEUMANN and self.base == DIRICHLET

    def describe(self) -> dict[str, Any]:
        """What a record holds of the incline: the rheology (name, material, constants), ``z_top`` and the BCs.

        A rheology whose constants cannot be captured (a user's class whose
        ``parameters()`` misses one, with no ``constants`` given) is refused: ValueError
        saying what to add.
        """
        given = dict(self.constants) if self.constants is not None else None
        return {**describe_rheology(self.rheology, given), "z_top": self.z_top,
                "surface": self.surface.name, "base": self.base.name}

    @classmethod
    def from_description(cls, params: Mapping[str, Any]) -> Incline:
        """The incline a :meth:`describe` mapping (a record's ``parameters``) names."""
        for key in ("z_top", "surface", "base"):
            if key not in params:
                raise ValueError(f"the record's parameters lack {key!r}: it does not describe an incline")
        return cls(rheology_from_description(params), float(params["z_top"]), parse_bc(str(params["surface"])),
                   parse_bc(str(params["base"])))

    # -- the questions ---------------------------------------------------------------------
    def problem(self, theta_deg: float, H_over_d: float) -> FluidityProblem:
        """The :class:`FluidityProblem` of a layer of thickness ``H_over_d`` at ``theta_deg``.

        ``a = k I_loc / A^2`` and ``b = k mu / (A^2 sqrt(phi cos theta))`` (Eq. 7 with
        Eq. 9), ``kappa = A^2`` so that growth rates are in 1/t0.  Below ``theta_1`` the
        static-state coefficient ``a`` is not positive and ``b`` is irrelevant (set to 0).

        Raises
        ------
        NoSteadyStateError
            At or above ``theta_2`` for the Jop and consistent rheologies.
        """
        theta = check.angle_deg("theta_deg", theta_deg)
        H = check.in_range("H_over_d", H_over_d, *check.H_OVER_D_RANGE)
        return self.problem_checked(theta, H)

    def problem_checked(self, theta_deg: float, H_over_d: float) -> FluidityProblem:
        """:meth:`problem` of an angle and a thickness checked already (``check.angle_deg``,
        ``check.in_range`` with ``H_OVER_D_RANGE``): for an entry point that checked them in the
        order of its own arguments (checked twice, a small angle warned twice)."""
        rh = self.rheology
        a, b, local = _coefficients(rh, theta_deg)
        return FluidityProblem(a=a, b=b, H=H_over_d, z_top=self.z_top, surface=self.surface, base=self.base,
                               kappa=rh.material.A ** 2, local=local)

    def hstop(self, theta_deg: Any) -> Hstop:
        """H_stop/d at ``theta_deg`` (a number or an array of angles in degrees), by the one policy.

        A scalar angle gives scalar fields; an array gives arrays of its shape (``method``
        then a tuple, one per angle, flattened).
        """
        th = check.real_array("theta_deg", theta_deg)
        if th.ndim == 0:
            h, err, method, message = self._hstop_one(float(th))
            return Hstop(h, method, error_estimate=err, message=message, theta_deg=float(th), incline=self)
        points = [self._hstop_one(float(t)) for t in th.ravel()]
        hs = np.array([p[0] for p in points], dtype=float).reshape(th.shape)
        errs = np.array([p[1] for p in points], dtype=float).reshape(th.shape)
        return Hstop(hs, tuple(p[2] for p in points), error_estimate=errs, message=f"{th.size} angles, closed forms",
                     theta_deg=np.array(th, dtype=float), incline=self)

    def _hstop_one(self, theta_deg: float) -> tuple[float, float, str, str]:
        rh, sb, bb = self.rheology, self.surface, self.base
        theta = check.angle_deg("theta_deg", theta_deg)
        mu = math.tan(math.radians(theta))
        static, runaway = rh.flow_masks(mu)
        if static:
            return (math.inf, 0.0, METHOD_STATIC, f"theta = {theta:g} deg is at or below theta_1 = "
                    f"{rh.theta_range_deg[0]:.6g} deg: no flow at any thickness")
        if runaway:
            return (0.0, 0.0, METHOD_RUNAWAY, f"theta = {theta:g} deg is at or above theta_2 = "
                    f"{rh.theta_range_deg[1]:.6g} deg: every layer flows (no steady state)")
        rel_a = _input_rounding(mu, rh)
        if self.paper_bcs:
            # H ~ a^(-1/2): half the coefficient's relative error, plus the formula's rounding
            return float(rh.hstop(theta)), HSTOP_RTOL + 0.5 * rel_a, METHOD_EQ11, "H_stop = (pi A/2)/sqrt(k I_loc)"
        a = float(rh.source(mu)) / rh.material.A ** 2  # as Rheology.steady_coefficients
        res = static_hstop(FluidityProblem(a=a, b=0.0, H=1.0, surface=sb, base=bb))
        if res.hstop == 0.0:  # Neumann at both ends
            return 0.0, 0.0, METHOD_ROBIN, res.message
        slope = hstop_log_slope(a, sb, bb)
        return res.hstop, res.error_estimate + abs(slope) * rel_a, METHOD_ROBIN, res.message

    def theta_stop(self, H_over_d: Any) -> float | np.ndarray:
        """The angle (degrees) at which a layer of thickness ``H_over_d`` starts to flow: H_stop's inverse.

        Where rest loses stability, ``k I_loc(tan theta)/A^2 = lambda_1(H)`` (Eqs. 10-11),
        ``lambda_1`` the lowest eigenvalue of ``-d^2/dz^2`` on ``[0, H]`` with the BCs
        (``(pi/2H)^2`` for the paper's), solved by the rheology's own
        :meth:`~ngf_spectral.model.rheology.Rheology.source_inverse` (closed form for the
        built-in laws).  ``theta_1 < theta_stop(H) < theta_2``; ``-> theta_1`` as H grows.
        Any rheology, any BCs; a scalar gives a float, an array an array of its shape.
        """
        H = check.real_array("H_over_d", H_over_d)
        if np.any(~(H > 0)):
            raise ValueError(f"H_over_d = {float(H[~(H > 0)].ravel()[0])!r} is outside the valid range (0, inf)")
        lam = self.static_eigenvalue(H)
        s = self.material.A ** 2 * lam
        mu = np.asarray(self.rheology.source_inverse(s), dtype=float)
        out = np.degrees(np.arctan(mu))
        return float(out) if out.ndim == 0 else out

    def static_eigenvalue(self, H_over_d: Any) -> np.ndarray:
        """``lambda_1(H)``, the lowest eigenvalue of ``-d^2/dz^2`` on ``[0, H]`` with the incline's BCs.

        Closed forms for Dirichlet/Neumann ends (``(pi/2H)^2`` for the paper's BCs,
        ``(pi/H)^2`` for Dirichlet at both, 0 for Neumann at both), the static layer's
        scalar equation otherwise.
        """
        return lowest_static_eigenvalue(np.asarray(H_over_d, dtype=float), self.surface, self.base)[0]

    def static_rate(self, theta_deg: float, H_over_d: float) -> float:
        """Leading growth rate (1/t0) of rest ``g = 0`` in a layer of thickness ``H_over_d``.

        ``kappa (a - (pi/2H)^2)`` in closed form for the paper's BCs
        (:attr:`FluidityProblem.paper_static_rate`), the Chebyshev eigenproblem otherwise.
        Positive: rest is unstable, the layer flows.
        """
        p = self.problem(theta_deg, H_over_d)
        if p.paper_bcs:
            return p.paper_static_rate
        from ngf_spectral.solvers.eigen import spectrum  # scipy: only when an eigen-solve is needed

        return float(spectrum(p, modes=1).leading)


def _build_new(cls: type, material: Any, rheology: Any, beta: Any, B: Any, z_top: Any, surface: Any,
               base: Any, z_sign: float | None = None) -> Incline:
    """The incline of :meth:`Incline.build`'s loose arguments, built (``z_sign`` only keys :func:`_built`)."""
    return cls(resolve_rheology(material, rheology, beta=beta, B=B), z_top, parse_bc(surface), parse_bc(base))


#: Inclines built from loose arguments (:meth:`Incline.build`), kept by those arguments: an
#: incline is an immutable value, and a single solve spent ~8 us building the same one again
#: (issue 23).  ``typed``: every argument enters with its type (``True == 1 == 1.0`` as plain
#: keys, but a bool z_top is refused), and z_top with its sign (``-0.0 == 0.0``).
_built = functools.lru_cache(maxsize=256, typed=True)(_build_new)
_BUILT_LAWS = (None, "jop", "linear", "consistent")


def _keepable(material: Any, rheology: Any, beta: Any, B: Any, z_top: Any, surface: Any, base: Any) -> bool:
    """Whether :func:`_built` may keep these arguments: a plain Material with a built-in law by name
    (a user's class named ``module:Class`` is imported and built every time), hashable values."""
    if type(material) is not Material or not (rheology is None or type(rheology) is str) \
            or rheology not in _BUILT_LAWS:
        return False
    values = (beta, B, z_top, surface, base)
    if any(v is not None and type(v) not in (float, int, str, RobinBC) for v in values):
        return False
    try:
        hash((material, *values))
    except TypeError:
        return False
    return True


#: The built-in rheologies whose steady coefficients :func:`_coefficients` keeps: their
#: values depend on the class and the attributes alone (what ``==`` and ``hash`` compare).
#: A user's class may read anything else (a global, a class attribute changed later), so
#: its coefficients are computed on every call.
_CACHED_LAWS = (JopRheology, LinearRheology, ConsistentRheology)


def _coefficients(rheology: Rheology, theta_deg: float) -> tuple[float, float, LocalTerm | None]:
    """``(a, b, local)`` of the steady problem at a checked angle (Eq. 7 with Eq. 9; module notes of
    :meth:`Incline.problem`), kept per (rheology, angle) for the built-in laws: a single solve
    spent ~25 us here, in the rheology's own checks of the same angle (issue 23).

    NoSteadyStateError at or above theta_2 (never kept).
    """
    if type(rheology) in _CACHED_LAWS:
        return _kept_coefficients(rheology, theta_deg)
    return _coefficients_of(rheology, theta_deg)


def _coefficients_of(rh: Rheology, theta_deg: float) -> tuple[float, float, LocalTerm | None]:
    """:func:`_coefficients`, computed."""
    mu = math.tan(math.radians(theta_deg))
    static, runaway = (bool(x) for x in rh.flow_masks(mu))
    if runaway:
        raise NoSteadyStateError(
            f"theta = {theta_deg:g} deg is at or above theta_2 = {rh.theta_range_deg[1]:.6g} deg: "
            f"the {rh.name} rheology has no steady state there (every layer accelerates)"
        )
    if static:
        # at or below theta_1 (an angle a few ulps above arctan(mu_s) *is* theta_1, the one
        # rule of Rheology.flow_masks): the static state is stable at every H, so the source
        # must not be positive
        a, b = min(float(rh.source(mu)) / rh.material.A ** 2, 0.0), 0.0
    else:
        a, b = rh.steady_coefficients(theta_deg)
    return a, b, rh.local_term(theta_deg)


#: ``(rheology, theta) -> (a, b, local)`` of the built-in laws, at most 512 (an exception is not kept).
_kept_coefficients = functools.lru_cache(maxsize=512)(_coefficients_of)


def _input_rounding(mu: float, rheology: Rheology) -> float:
    """Relative rounding of ``a(theta)``: tan, then the factors (mu - mu_s) and (mu2 - mu)."""
    rel = 4.0 * _EPS * (1.0 + abs(mu) / abs(mu - rheology.mu_min))
    if math.isfinite(rheology.mu_max):
        rel += 4.0 * _EPS * abs(mu) / abs(rheology.mu_max - mu)
    return rel


@dataclass(frozen=True, repr=False, eq=False)
class Hstop(Result):
    """A stopping height (or one per angle) with its report: the one H_stop result type.

    Attributes
    ----------
    hstop_over_d : float or ndarray
        ``H_stop`` in the problem's length unit (grain diameters d for the
        incline); ``inf`` or ``0`` for the limits.  An array for an array of angles.
    error_estimate : float or ndarray
        Relative error bound of ``hstop_over_d`` (rounding of the formula and of its
        coefficient; 0 for the exact limits).
    method : str or tuple of str
        One of ``METHOD_EQ11``, ``METHOD_ROBIN``, ``METHOD_STATIC``, ``METHOD_RUNAWAY``
        (one per angle for an array).
    N : int
        0: closed forms, no discretisation.
    converged : bool
        True (closed forms); kept for the common report.
    message : str
    theta_deg : float, ndarray or None
        The angle(s) asked about (None for an H_stop of a bare problem).
    incline : Incline or None
        The incline asked about: with it the record recomputes the result.
    """

    record_report = {"error_estimate": "hstop_over_d", "N": "method", "converged": "N", "message": "converged"}

    report_defaults = {"N": 0, "converged": True, "message": ""}

    hstop_over_d: Any
    method: Any
    theta_deg: Any = None
    incline: Incline | None = dataclasses.field(default=None, repr=False)

    def as_dict(self) -> dict[str, object]:
        return {"hstop_over_d": self.hstop_over_d, "error_estimate": self.error_estimate, "method": self.method,
                "N": self.N, "converged": self.converged, "message": self.message}

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """The incline and the angle(s); H_stop, its estimate and method (columns for an array)."""
        params: dict[str, Any] = self.incline.describe() if self.incline is not None else {}
        if np.ndim(self.hstop_over_d) == 0:
            if self.theta_deg is not None:
                params["theta_deg"] = self.theta_deg
            return params, {"hstop_over_d": self.hstop_over_d, "error_estimate": self.error_estimate,
                            "method": self.method, "N": self.N}, {}
        cols = {"theta_deg": np.ravel(self.theta_deg), "hstop_over_d": np.ravel(self.hstop_over_d),
                "error_estimate": np.ravel(self.error_estimate)}
        return params, {"N": self.N}, cols
