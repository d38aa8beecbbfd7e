"""The mathematical problem, kept apart from every solver.

All steady incline problems of the paper -- the dimensional Eqs. (6), (7),
(17) with the stresses (9), and the scaled Eq. (18) -- have the form ::

    g_zz + a g - b g^2 / sqrt(z + z_top) = 0,    0 <= z <= H,

with Robin conditions ``g + ell dg/dn = 0`` at each end (n the outward normal:
``-z`` at the free surface z = 0, ``+z`` at the base z = H), and the dynamics
``dg/dt = kappa (g_zz + a g - b g^2/sqrt(z + z_top))``.  A
:class:`FluidityProblem` holds exactly these numbers; rheologies build it
(``Rheology.steady_coefficients``) and solvers take it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.local_term import LocalTerm, QuadraticLocalTerm

__all__ = ["RobinBC", "FluidityProblem", "NEUMANN", "DIRICHLET", "parse_bc", "scaled_problem"]


@dataclass(frozen=True)
class RobinBC:
    """Fluidity condition ``g + ell * dg/dn = 0`` at one end of the layer.

    ``ell`` is a length (grain diameters for dimensional problems, units of H
    for the scaled one); ``ell = 0`` is Dirichlet (g = 0), ``ell = inf``
    Neumann (dg/dn = 0).
    """

    ell: float

    def __post_init__(self) -> None:
        ell = check.scalar_of(self.ell)  # a 0-d array is its scalar, as everywhere
        if isinstance(ell, bool | np.bool_) or not isinstance(ell, numbers.Real | np.floating | np.integer):
            raise ValueError(f"ell must be a number in [0, inf], got {check.show(ell)}")
        try:
            value = float(ell)  # numpy scalars (np.float32(24)) are numbers too
        except OverflowError:
            value = math.inf if ell > 0 else -math.inf  # type: ignore[operator]
        if math.isnan(value):
            raise ValueError(f"ell must be a number in [0, inf], got {check.show(ell)}")
        if value < 0:
            raise ValueError(f"ell = {check.show(ell)} is outside the valid range [0, inf]")
        object.__setattr__(self, "ell", value)

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(c_g, c_n)`` with ``c_g g + c_n dg/dn = 0``, normalised so ``c_g + c_n = 1``."""
        if math.isinf(self.ell):
            return (0.0, 1.0)
        return (1.0 / (1.0 + self.ell), self.ell / (1.0 + self.ell))

    @property
    def name(self) -> str:
        if self.ell == 0:
            return "dirichlet"
        if math.isinf(self.ell):
            return "neumann"
        return f"robin:{self.ell:g}"

    def scaled(self, length: float) -> RobinBC:
        """The same condition with ``ell`` measured in units of ``length``."""
        return RobinBC(self.ell / length)


NEUMANN = RobinBC(math.inf)
DIRICHLET = RobinBC(0.0)


def parse_bc(text: str | RobinBC) -> RobinBC:
    """``"neumann"``, ``"dirichlet"`` or ``"robin:ELL"`` (ELL >= 0) -> :class:`RobinBC`."""
    if isinstance(text, RobinBC):
        return text
    if not isinstance(text, str):
        raise ValueError(f"boundary condition must be a string, got {text!r}")
    t = text.strip().lower()
    if t == "neumann":
        return NEUMANN
    if t == "dirichlet":
        return DIRICHLET
    if t.startswith("robin:"):
        try:
            ell = float(t.split(":", 1)[1])
        except ValueError:
            raise ValueError(f"boundary condition {text!r}: ELL in robin:ELL must be a number >= 0") from None
        if not ell >= 0:
            raise ValueError(f"boundary condition {text!r}: ell = {ell!r} is outside the valid range [0, inf]")
        return RobinBC(ell)
    raise ValueError(f"boundary condition {text!r} is not one of neumann, dirichlet, robin:ELL")


@dataclass(frozen=True)
class FluidityProblem:
    """``g_zz + a g - b g^2/sqrt(z + z_top) = 0`` on ``[0, H]`` with Robin BCs.

    Parameters
    ----------
    a : float
        Coefficient of ``g`` (``k I_loc / A^2``); positive for flowing angles.
    b : float
        Coefficient of the ``g^2`` term (``k mu / (A^2 sqrt(phi cos theta))``), > 0.
    H : float
        Layer thickness (> 0).
    z_top : float
        Surface regularisation of the pressure, ``P ~ z + z_top`` (>= 0; the
        paper uses 1/2 grain diameter, 0 is the exact problem).
    surface, base : RobinBC
        Fluidity conditions; the paper's are Neumann at the surface and
        Dirichlet at the base.
    kappa : float
        Time scale factor of the dynamics ``g_t = kappa (...)`` (``A^2`` for
        the dimensional problem with t in t0; 1 for the scaled problem).
    local : LocalTerm, optional
        A general local term ``f(g, s)``, ``s = sqrt(z + z_top)``, replacing
        ``a g - b g^2/s`` in the steady solver, the spectrum of a flowing
        state, continuation and the dynamics (None: the quadratic
        :class:`~ngf_spectral.model.local_term.QuadraticLocalTerm` of ``a`` and
        ``b``; the solvers read either through :attr:`local_term`).  ``a``
        must then be ``df/dg`` at ``g = 0`` (the static layer's coefficient,
        used by the H_stop/H_start eigenproblem) and ``b`` a positive scale
        of the nonlinearity (used only for the natural magnitude ``a/b`` of
        the flowing state in solver heuristics).
    """

    a: float
    b: float
    H: float
    z_top: float = 0.0
    surface: RobinBC = NEUMANN
    base: RobinBC = DIRICHLET
    kappa: float = 1.0
    local: LocalTerm | None = None

    def __post_init__(self) -> None:
        d = self.__dict__
        a, b, H, z_top, kappa = d["a"], d["b"], d["H"], d["z_top"], d["kappa"]
        if (type(a) is float and type(b) is float and type(H) is float and type(z_top) is float
                and type(kappa) is float and math.isfinite(a) and 0.0 <= b < math.inf and 0.0 < H < math.inf
                and 0.0 <= z_top < math.inf and 0.0 < kappa < math.inf and type(d["surface"]) is RobinBC
                and type(d["base"]) is RobinBC and (d["local"] is None or isinstance(d["local"], LocalTerm))):
            return  # (the checks below would pass and convert nothing: a solve builds ~4 problems, issue 23)
        check.real_number("a", self.a)
        check.nonnegative("b", self.b)
        check.positive("H", self.H)
        check.nonnegative("z_top", self.z_top)
        check.positive("kappa", self.kappa)
        for name in ("surface", "base"):
            if not isinstance(getattr(self, name), RobinBC):
                raise ValueError(f"{name} must be a RobinBC, got {getattr(self, name)!r}")
        if self.local is not None and not isinstance(self.local, LocalTerm):
            raise ValueError(f"local must be a LocalTerm or None, got {self.local!r}")
        for name in ("a", "b", "H", "z_top", "kappa"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def local_term(self) -> LocalTerm:
        """The local term ``f(g, s)`` the solvers evaluate: :attr:`local`, or the quadratic
        ``a g - b g^2/s`` of this problem's ``a`` and ``b`` when ``local`` is None (built once
        per problem, kept in the instance dict: ``functools.cached_property`` took a lock on
        every first read, and a single solve builds its problems afresh, issue 23)."""
        term = self.__dict__.get("_local_term")
        if term is None:
            term = self.local if self.local is not None else QuadraticLocalTerm(self.a, self.b)
            object.__setattr__(self, "_local_term", term)  # (not a field: eq, hash and repr ignore it)
        return term

    @property
    def paper_bcs(self) -> bool:
        """Neumann at the surface and Dirichlet at the base."""
        s, b = self.surface, self.base  # (the shared constants themselves, most often: no __eq__ call)
        return (s is NEUMANN or s == NEUMANN) and (b is DIRICHLET or b == DIRICHLET)

    @property
    def hstop_default(self) -> float:
        """``pi / (2 sqrt(a))``: the stopping height for the paper's BCs (Eq. 11), inf if a <= 0."""
        return math.inf if self.a <= 0 else 0.5 * math.pi / math.sqrt(self.a)

    @property
    def paper_static_rate(self) -> float:
        """Leading growth rate of ``g = 0`` for the paper's BCs, ``kappa (a - (pi/2H)^2)`` (Eq. 10).

        The lowest mode ``cos(pi z/2H)`` of ``-d^2/dz^2`` with Neumann at the surface and
        Dirichlet at the base, in closed form: the one place this exponent is written.
        ValueError for other BCs (their rate is an eigenproblem: ``solvers.eigen.spectrum``).
        """
        if not self.paper_bcs:
            raise ValueError(f"paper_static_rate needs the paper's BCs (neumann/dirichlet), got "
                             f"{self.surface.name}/{self.base.name}")
        return self.kappa * (self.a - (0.5 * math.pi / self.H) ** 2)

    @property
    def R(self) -> float:
        """``H / H_stop`` for the paper's BCs (the natural measure of layer height)."""
        return 0.0 if self.a <= 0 else self.H / self.hstop_default

    def describe(self) -> dict[str, float | str]:
        """The problem's parameters as a plain mapping (what an exported record holds of it)."""
        return {"a": self.a, "b": self.b, "H": self.H, "z_top": self.z_top,
                "surface": self.surface.name, "base": self.base.name, "kappa": self.kappa}

    def with_H(self, H: float) -> FluidityProblem:
        return FluidityProblem(self.a, self.b, H, self.z_top, self.surface, self.base, self.kappa, self.local)


def scaled_problem(R: float, beta: float = 0.136) -> FluidityProblem:
    """The scaled consistent problem, paper Eq. (18), as a :class:`FluidityProblem`.

    ``0 = g'' + (pi^2/4) R^2 (g - (2/(5 beta)) z^(-1/2) g^2)`` on ``[0, 1]`` with
    ``g'(0) = 0``, ``g(1) = 0``; R = H/H_stop.  Time is in units of
    ``t0 H^2 / (A^2 d^2)``.
    """
    R = check.in_range("R", R, 0.0, 1e100, lo_open=True)
    beta = check.froude_slope("beta", beta)
    a = 0.25 * math.pi**2 * R**2
    b = a * 2.0 / (5.0 * beta)
    if not math.isfinite(b):
        raise ValueError(f"R = {R!r} with beta = {beta!r}: the g^2 coefficient of Eq. 18 overflows "
                         "(valid range: R^2/beta < 1e300)")
    return FluidityProblem(a=a, b=b, H=1.0, z_top=0.0)
