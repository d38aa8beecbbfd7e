"""The Bagnold profile (paper Eq. 12): the local, inertial-rheology solution of a tall layer."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ngf_spectral.model.problem import FluidityProblem

__all__ = ["bagnold_fluidity", "bagnold_velocity"]


def bagnold_fluidity(problem: FluidityProblem) -> Callable[[np.ndarray], np.ndarray]:
    """The local (inertial-rheology) fluidity ``g_loc = (a/b) sqrt(z + z_top)``.

    It solves ``a g = b g^2/sqrt(z + z_top)``, the steady equation without the
    nonlocal term; its velocity ``mu int_z^H g`` is the Bagnold profile
    (Eq. 12), ``v ~ (H + z_top)^(3/2) - (z + z_top)^(3/2)``.  It is the paper's
    initial guess for the evolution ("the Bagnold profile as the initial
    guess").  It does not vanish at the base; the evolution imposes the BCs.
    """
    if not (problem.a > 0 and problem.b > 0):
        raise ValueError(f"the Bagnold profile needs a > 0 and b > 0, got a = {problem.a!r}, b = {problem.b!r}")
    ratio, zt = problem.a / problem.b, problem.z_top
    return lambda z: ratio * np.sqrt(np.asarray(z, dtype=float) + zt)


def bagnold_velocity(z_over_H: np.ndarray) -> np.ndarray:
    """Normalised Bagnold profile ``v/v_surface = 1 - (z/H)^(3/2)`` (Eq. 12, z from the surface)."""
    s = np.clip(np.asarray(z_over_H, dtype=float), 0.0, 1.0)
    return 1.0 - s**1.5
