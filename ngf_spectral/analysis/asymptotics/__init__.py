"""Asymptotics of the incline problem: onset, tall layers, profile shape, one Froude function.

The derivations are in ``derivations/03_asymptotics.py``; this package
implements their results and the high-precision evaluation of every constant.

Scaled problem (paper Eq. 18), ``k = 2/(5 beta)``, ``omega = pi/2``::

    g'' + omega^2 R^2 (g - k z^(-1/2) g^2) = 0,  g'(0) = 0,  g(1) = 0,
    Fr = R int_0^1 z g dz                                     (Eq. 20)

Two exact facts organise everything:

* ``g = G/k`` removes beta: ``Fr(R; beta) = beta F(R)`` with F universal, so
  every coefficient below is proportional to beta and every normalised profile
  is independent of it.
* With ``zeta = Lambda z``, ``Lambda = omega R`` and ``h = k Lambda^(1/2) g``,
  Eq. 18 becomes the parameter-free ``h'' + h - zeta^(-1/2) h^2 = 0`` on
  ``[0, Lambda]``: the free-surface inner problem is the whole problem.

Onset (R -> 1+, transcritical): solvability of the second-order problem on
``phi = cos(omega z)`` gives ``g ~ (R - 1) cos(omega z)/(k J3)`` and
``dFr/dR(1) = (2/pi - 4/pi^2)/(k J3)``, ``J3 = int_0^1 z^(-1/2) cos^3(omega z) dz
= (3/2) C(1) + C(sqrt 3)/(2 sqrt 3)`` (Fresnel C); the next coefficient from
the third-order solvability (Fresnel integrals and one quadrature).  For the
dimensional problem with Robin conditions and ``z_top`` the same argument
(with the boundary terms of the H-dependent Robin conditions) gives
:func:`onset_slope`.

Tall layers (R -> infinity): the outer solution is local (Bagnold, Eq. 12),
the base layer ``X = Lambda (1 - z)`` solves ``Y'' = Y^2 - Y`` with the first
integral ``Y'^2 = (1 - Y)^2 (2 Y + 1)/3``, i.e. ``1 - Y = (3/2) sech^2(X/2 + c)``,
``tanh c = 1/sqrt 3``; the surface layer ``zeta = Lambda z`` enters Fr only
once, at ``R^(-3/2)``.  The expansion::

    Fr = beta R - c0 + c1/R + c_{3/2}/R^(3/2) + c2/R^2 + c3/R^3 + ... + c6/R^6 + O(R^-7)

has ``c0 = 5 beta (3 - sqrt 3)/pi`` and ``c1 = beta (78 ln(3 - sqrt 3) - 6 sqrt 3 - 1)/pi^2``
in closed form; ``c_{3/2}`` is set by the surface inner problem and ``c2 .. c6``
by the linear base-layer problems of orders 2-6 (computed spectrally here) and
the outer series.

Units: as in the rest of the toolkit (lengths in d, g in sqrt(G/d)).
"""

from typing import TYPE_CHECKING, Any

# Submodules load on first use: froude_curve needs only the onset constants, and the whole
# package (the comparison with the numerics, the tall-layer problems) cost ~0.1 s to import.
_LAZY = {
    "AsymptoticsComparison": "ngf_spectral.analysis.asymptotics.comparison",
    "compare_with_numerics": "ngf_spectral.analysis.asymptotics.comparison",
    "OnsetExpansion": "ngf_spectral.analysis.asymptotics.onset",
    "OnsetSlope": "ngf_spectral.analysis.asymptotics.onset",
    "fr_onset": "ngf_spectral.analysis.asymptotics.onset",
    "onset_expansion": "ngf_spectral.analysis.asymptotics.onset",
    "onset_slope": "ngf_spectral.analysis.asymptotics.onset",
    "onset_slope_jop": "ngf_spectral.analysis.asymptotics.onset",
    "CurvatureChange": "ngf_spectral.analysis.asymptotics.profile_shape",
    "ProfileDeviation": "ngf_spectral.analysis.asymptotics.profile_shape",
    "bagnold_deviation_prediction": "ngf_spectral.analysis.asymptotics.profile_shape",
    "cosine_profile_deviation": "ngf_spectral.analysis.asymptotics.profile_shape",
    "curvature_sign_change_R": "ngf_spectral.analysis.asymptotics.profile_shape",
    "profile_deviation": "ngf_spectral.analysis.asymptotics.profile_shape",
    "shape_measures": "ngf_spectral.analysis.asymptotics.profile_shape",
    "BaseLayer": "ngf_spectral.analysis.asymptotics.tall_layer",
    "SurfaceLayer": "ngf_spectral.analysis.asymptotics.tall_layer",
    "TallLayerExpansion": "ngf_spectral.analysis.asymptotics.tall_layer",
    "base_layer": "ngf_spectral.analysis.asymptotics.tall_layer",
    "fr_tall": "ngf_spectral.analysis.asymptotics.tall_layer",
    "surface_layer": "ngf_spectral.analysis.asymptotics.tall_layer",
    "tall_layer_expansion": "ngf_spectral.analysis.asymptotics.tall_layer",
    "beta_eff": "ngf_spectral.analysis.asymptotics.universal",
    "eq18_branch": "ngf_spectral.analysis.asymptotics.universal",
    "surface_shear_rate_limit": "ngf_spectral.analysis.asymptotics.universal",
    "universal_froude": "ngf_spectral.analysis.asymptotics.universal",
}

if TYPE_CHECKING:
    from ngf_spectral.analysis.asymptotics.comparison import (
        AsymptoticsComparison,
        compare_with_numerics,
    )
    from ngf_spectral.analysis.asymptotics.onset import (
        OnsetExpansion,
        OnsetSlope,
        fr_onset,
        onset_expansion,
        onset_slope,
        onset_slope_jop,
    )
    from ngf_spectral.analysis.asymptotics.profile_shape import (
        CurvatureChange,
        ProfileDeviation,
        bagnold_deviation_prediction,
        cosine_profile_deviation,
        curvature_sign_change_R,
        profile_deviation,
        shape_measures,
    )
    from ngf_spectral.analysis.asymptotics.tall_layer import (
        BaseLayer,
        SurfaceLayer,
        TallLayerExpansion,
        base_layer,
        fr_tall,
        surface_layer,
        tall_layer_expansion,
    )
    from ngf_spectral.analysis.asymptotics.universal import (
        beta_eff,
        eq18_branch,
        surface_shear_rate_limit,
        universal_froude,
    )


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["OnsetExpansion", "onset_expansion", "OnsetSlope", "onset_slope", "onset_slope_jop", "SurfaceLayer", "surface_layer", "BaseLayer", "base_layer", "TallLayerExpansion", "tall_layer_expansion", "fr_onset", "fr_tall", "eq18_branch", "beta_eff", "universal_froude", "surface_shear_rate_limit", "bagnold_deviation_prediction", "profile_deviation", "ProfileDeviation", "cosine_profile_deviation", "shape_measures", "CurvatureChange", "curvature_sign_change_R", "AsymptoticsComparison", "compare_with_numerics"]
