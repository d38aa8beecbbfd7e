"""ngf_spectral: spectral analysis of the nonlocal granular fluidity model on inclines.

Implements Kamrin & Henann, "Modeling the nonlocal behavior of granular flows
down inclines", Soft Matter 11, 179 (2015).  Lengths are in grain diameters d,
fluidity in sqrt(G/d), velocities in sqrt(G d), growth rates in 1/t0.
"""

from ._version import __version__
from .eigen import Spectrum, growth_rate, hstop_general, spectrum
from .errors import ConvergenceError, NgfError, NoSteadyStateError
from .incline import (
    FroudeCurve,
    InclineFlow,
    froude_curve,
    incline_curve,
    incline_problem,
    solve_incline,
)
from .problem import DIRICHLET, NEUMANN, FluidityProblem, RobinBC, parse_bc, scaled_problem
from .rheology import (
    B_JOP,
    BETA_GLASS_BEADS,
    GLASS_BEADS,
    L0_OVER_D_GLASS_BEADS,
    ConsistentRheology,
    JopRheology,
    LinearRheology,
    Material,
    Rheology,
    hstop_empirical,
    make_rheology,
)

__all__ = [
    "__version__",
    "Spectrum",
    "growth_rate",
    "hstop_general",
    "spectrum",
    "FroudeCurve",
    "InclineFlow",
    "froude_curve",
    "incline_curve",
    "incline_problem",
    "solve_incline",
    "DIRICHLET",
    "NEUMANN",
    "FluidityProblem",
    "RobinBC",
    "parse_bc",
    "scaled_problem",
    "ConvergenceError",
    "NgfError",
    "NoSteadyStateError",
    "B_JOP",
    "BETA_GLASS_BEADS",
    "GLASS_BEADS",
    "L0_OVER_D_GLASS_BEADS",
    "ConsistentRheology",
    "JopRheology",
    "LinearRheology",
    "Material",
    "Rheology",
    "hstop_empirical",
    "make_rheology",
]
