"""ngf_spectral: spectral analysis of the nonlocal granular fluidity model on inclines.

Implements Kamrin & Henann, "Modeling the nonlocal behavior of granular flows
down inclines", Soft Matter 11, 179 (2015).  Lengths are in grain diameters d,
fluidity in sqrt(G/d), velocities in sqrt(G d), growth rates in 1/t0.
"""

from typing import TYPE_CHECKING, Any

from ngf_spectral._version import __version__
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

# The solvers pull in scipy (about half a second of imports); they load on first use so that
# ``import ngf_spectral`` -- and with it ``ngf-spectral --help`` and ``hstop`` -- stays fast.
_LAZY = {
    "flow_rule": "ngf_spectral.analysis.flow_rule",
    "flow_rule_inverse": "ngf_spectral.analysis.flow_rule",
    "FroudeCurve": "ngf_spectral.analysis.froude",
    "Incline": "ngf_spectral.analysis.spec",
    "InclineFlow": "ngf_spectral.analysis.incline",
    "recompute": "ngf_spectral.io.recompute",
    "froude_curve": "ngf_spectral.analysis.froude",
    "incline_curve": "ngf_spectral.analysis.incline",
    "incline_problem": "ngf_spectral.analysis.incline",
    "solve_incline": "ngf_spectral.analysis.incline",
    "Spectrum": "ngf_spectral.solvers.eigen",
    "growth_rate": "ngf_spectral.solvers.eigen",
    "hstop_general": "ngf_spectral.solvers.eigen",
    "spectrum": "ngf_spectral.solvers.eigen",
    "LocalTerm": "ngf_spectral.model.local_term",
    "VelocityWeakeningRheology": "ngf_spectral.model.velocity_weakening",
    "hstop_fold": "ngf_spectral.analysis.hysteresis",
    "hysteresis_curves": "ngf_spectral.analysis.hysteresis",
    "RegularisedRheology": "ngf_spectral.model.barker_gray",
    "well_posed_window": "ngf_spectral.model.wellposedness",
    "well_posedness": "ngf_spectral.analysis.wellposedness",
    "dispersion_map": "ngf_spectral.analysis.wellposedness",
}

if TYPE_CHECKING:
    from ngf_spectral.analysis.flow_rule import flow_rule, flow_rule_inverse
    from ngf_spectral.analysis.froude import FroudeCurve, froude_curve
    from ngf_spectral.analysis.hysteresis import hstop_fold, hysteresis_curves
    from ngf_spectral.analysis.incline import (
        InclineFlow,
        incline_curve,
        incline_problem,
        solve_incline,
    )
    from ngf_spectral.analysis.spec import Incline
    from ngf_spectral.analysis.wellposedness import dispersion_map, well_posedness
    from ngf_spectral.io.recompute import recompute
    from ngf_spectral.model.barker_gray import RegularisedRheology
    from ngf_spectral.model.local_term import LocalTerm
    from ngf_spectral.model.velocity_weakening import VelocityWeakeningRheology
    from ngf_spectral.model.wellposedness import well_posed_window
    from ngf_spectral.solvers.eigen import Spectrum, growth_rate, hstop_general, spectrum


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups bypass __getattr__
        return value
    raise AttributeError(f"module 'ngf_spectral' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "__version__",
    "LocalTerm",
    "VelocityWeakeningRheology",
    "hstop_fold",
    "hysteresis_curves",
    "RegularisedRheology",
    "well_posed_window",
    "well_posedness",
    "dispersion_map",
    "Spectrum",
    "growth_rate",
    "hstop_general",
    "spectrum",
    "FroudeCurve",
    "Incline",
    "InclineFlow",
    "recompute",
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
