"""Errors and physical outcomes: what the toolkit raises, and what it reports as an answer."""
import numpy as np

from ngf_spectral import (
    GLASS_BEADS,
    ConvergenceError,
    FluidityProblem,
    NoSteadyStateError,
    solve_incline,
)
from ngf_spectral.solvers.bvp import solve_steady

# Bad input: a ValueError naming the parameter, its value and the valid range.
try:
    solve_incline(GLASS_BEADS, 95.0, 10.0)
except ValueError as exc:
    print(exc)  # theta_deg = 95.0 is outside the valid range (0, 90)

# Physical outcomes are answers, not errors.
flow = solve_incline(GLASS_BEADS, 20.0, 50.0)  # below theta_1 = 20.9 deg: static at every H
assert not flow.flowing and flow.hstop_over_d == float("inf")
flow = solve_incline(GLASS_BEADS, 24.0, 2.0)  # H <= H_stop = 2.61 d: static
assert not flow.flowing and flow.Fr == 0.0

# No steady state at theta >= theta_2 (Jop, consistent): the layer accelerates.
try:
    solve_incline(GLASS_BEADS, 34.0, 10.0)
except NoSteadyStateError as exc:
    print(exc)

# Beyond the solver's range (H/H_stop <= 1e5): a ValueError, at once.
try:
    solve_incline(GLASS_BEADS, 24.0, 1e7)
except ValueError as exc:
    print(exc)

# A solver that cannot meet its tolerance raises ConvergenceError with what it knew.
problem = FluidityProblem(a=10.0, b=1.0, H=1.0)
try:
    solve_steady(problem, lambda z: np.zeros_like(z))  # Newton from g = 0 stays on g = 0
except ConvergenceError as exc:
    d = exc.diagnostics
    print(exc)
    print(d["N"], d["newton"].iterations, d["best_iterate"].shape, d["resolution_history"])
