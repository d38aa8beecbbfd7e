"""Barker & Gray's partially regularised mu(I) law (J. Fluid Mech. 828, 5 (2017), Eqs. 6.3-6.4).

Jop's law (Eq. 3) is ill-posed below the window's lower end ``I_1`` (Barker & Gray's Eq. 3.9;
:mod:`ngf_spectral.model.wellposedness`).  Barker & Gray replace it there by ::

    mu(I) = sqrt(alpha / ln(A_r / I))   for I < I_1,      A_r = I_1 exp(alpha / mu_J(I_1)^2),

continuous at ``I_1``, and keep Jop's law above.  For this branch ``nu = I mu'/mu = mu^2/(2 alpha)``
and ``C = mu^2 (1 - 2/alpha) + O(mu^4)``: well-posed as ``I -> 0`` for ``alpha < 2``
(``alpha = 1.9``, theirs).  "Partial": the high-I ill-posedness above ``I_2`` is left as it is.

As a rheology of the toolkit (``I_loc``, ``k``):

* ``I_loc(mu) = A_r exp(-alpha/mu^2)`` below ``mu_1 = mu_J(I_1)``, Jop's inverse above;
  ``k = b`` throughout, so the NGF dynamics is the unified equation (docs/design.md, section 1)
  with only ``I_loc`` changed.
* **No yield stress.**  ``mu -> 0`` as ``I -> 0``: every ``mu > 0`` has a positive ``I_loc``, so
  ``mu_min = 0`` and ``theta_1 = 0``.  Below Jop's ``arctan mu_s`` the regularised law creeps
  (at ``I`` exponentially small in ``1/mu^2``, ``I = 1.8e-3`` at 20 deg for glass beads).
  H_stop of Eq. 11, ``(pi A/2)/sqrt(b I_loc)``, is finite at every angle: about 18 d at 20 deg and
  8e3 d at 15 deg for glass beads, growing like ``exp(alpha/(2 tan^2 theta))`` -- the
  regularisation's creep, not a measured stopping height.  Below ``mu_1`` the source is no longer
  Jop's, so the closed-form H_stop (and ``theta_stop``) of Jop's law do not apply there; the
  generic :meth:`~ngf_spectral.model.rheology.Rheology.source_inverse` (bisection) does.
"""

from __future__ import annotations

import math

import numpy as np

from ngf_spectral import validation as check
from ngf_spectral.model.rheology import ArrayLike, JopRheology, Material, Rheology
from ngf_spectral.model.wellposedness import well_posed_window

__all__ = ["RegularisedRheology", "ALPHA_BARKER_GRAY"]

#: Barker & Gray (2017)'s choice of alpha (Section 6): below 2, so the branch is well-posed at I -> 0.
ALPHA_BARKER_GRAY: float = 1.9


class RegularisedRheology(Rheology):
    """Jop's law regularised below ``I_1`` by Barker & Gray (2017), Eqs. 6.3-6.4.

    Parameters
    ----------
    material : Material
        Jop's constants; ``I_1`` is the lower end of their well-posed window (Eq. 3.9), found
        from the roots of ``C``.
    alpha : float
        The branch's constant, in ``(0, 2)`` (default 1.9, Barker & Gray's); ``alpha >= 2`` leaves
        the branch ill-posed at small I.

    ``name = "regularised"``; ``mu_min = 0`` (no yield stress: see the module notes).
    """

    name = "regularised"

    def __init__(self, material: Material, alpha: float = ALPHA_BARKER_GRAY) -> None:
        super().__init__(material)
        self.alpha = check.in_range("alpha", alpha, 0.0, 2.0, lo_open=True, hi_open=True)
        jop = JopRheology(material)
        window = well_posed_window(jop)
        if window.I_min is None or window.I_min == 0.0:
            raise ValueError(f"Jop's law of {material!r} has no lower end I_1 of a well-posed window "
                             f"({window.message}): there is nothing to regularise")
        self.I1 = float(window.I_min)
        self.mu1 = float(jop.mu_loc(self.I1))
        self.log_A_r = math.log(self.I1) + self.alpha / self.mu1**2  # ln A_r (A_r itself may overflow)

    def parameters(self) -> dict[str, float]:
        """``{"alpha": alpha}`` (``I_1`` and ``A_r`` follow from the material)."""
        return {"alpha": self.alpha}

    @property
    def A_r(self) -> float:
        """``A_r = I_1 exp(alpha/mu_1^2)`` (Eq. 6.4)."""
        return math.exp(self.log_A_r)

    @property
    def mu_min(self) -> float:
        """0: the regularised law has no yield stress (it flows at every ``mu > 0``)."""
        return 0.0

    @property
    def mu_max(self) -> float:
        return self.material.mu2

    def _jop(self) -> JopRheology:
        return JopRheology(self.material)

    def I_loc(self, mu: ArrayLike) -> float | np.ndarray:
        """``A_r exp(-alpha/mu^2)`` below ``mu_1``, Jop's ``I0 (mu - mu_s)/(mu2 - mu)`` above."""
        m = self._check_mu(mu)
        mat = self.material
        low = m < self.mu1
        with np.errstate(divide="ignore", over="ignore"):
            jop = mat.I0 * (m - mat.mu_s) / (mat.mu2 - m)
            branch = np.exp(self.log_A_r - self.alpha / np.where(low, m, 1.0) ** 2)
        return self._finite("I_loc", m, np.where(low, branch, jop))

    def I_loc_derivative(self, mu: ArrayLike) -> float | np.ndarray:
        """``2 alpha I_loc/mu^3`` below ``mu_1``; Jop's ``I0 Delta mu/(mu2 - mu)^2`` above."""
        m = self._check_mu(mu)
        mat = self.material
        low = m < self.mu1
        return self._finite("I_loc_derivative", m, np.where(
            low, 2.0 * self.alpha * np.asarray(self.I_loc(m)) / m**3, mat.I0 * mat.delta_mu / (mat.mu2 - m) ** 2))

    def mu_loc(self, I: ArrayLike) -> float | np.ndarray:
        """``sqrt(alpha/ln(A_r/I))`` below ``I_1`` (Eq. 6.3), Jop's law (Eq. 3) above."""
        i = self._check_inertial_number(I)
        mat = self.material
        low = i < self.I1
        with np.errstate(divide="ignore", invalid="ignore"):
            branch = np.sqrt(self.alpha / (self.log_A_r - np.log(np.where(low, i, self.I1))))
        return self._finite("mu_loc", i, np.where(low, branch, mat.mu_s + mat.delta_mu / (mat.I0 / i + 1.0)))

    def k(self, mu: ArrayLike) -> float | np.ndarray:
        """``k = b``, as for Jop's law (Eq. 7)."""
        m = self._check_mu(mu)
        return self._finite("k", m, np.full_like(m, self.material.b))
