"""ngf_spectral: spectral analysis of the nonlocal granular fluidity model on inclines.

Implements Kamrin & Henann, "Modeling the nonlocal behavior of granular flows
down inclines", Soft Matter 11, 179 (2015).  Lengths are in grain diameters d,
fluidity in sqrt(G/d), velocities in sqrt(G d), growth rates in 1/t0.
"""

from ngf_spectral._version import __version__
from ngf_spectral.analysis.flow_rule import flow_rule, flow_rule_inverse
from ngf_spectral.analysis.incline import (
    FroudeCurve,
    InclineFlow,
    froude_curve,
    incline_curve,
    incline_problem,
    solve_incline,
)
from ngf_spectral.errors import ConvergenceError, NgfError, NoSteadyStateError
from ngf_spectral.model.problem import (
    DIRICHLET,
    NEUMANN,
    FluidityProblem,
    RobinBC,
    parse_bc,
    scaled_problem,
)
from ngf_spectral.model.rheology import (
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
from ngf_spectral.solvers.eigen import Spectrum, growth_rate, hstop_general, spectrum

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
    "flow_rule",
    "flow_rule_inverse",
]
