"""Records that recompute: the result a record describes, solved again from the record alone.

A record of :func:`~ngf_spectral.io.export.to_record` holds, under ``parameters``,
everything its result was computed from -- for an incline the rheology (its name,
or its ``module:Class`` and constants), every material constant, ``z_top``, the
fluidity BCs, the angle, the thickness and ``tol``; for a wave result also ``t0``
(in ``sqrt(d/G)``: the inertial problem depends on it), ``local`` and the scan's
settings; for a spectrum the state, ``modes`` and ``kx``.  The CLI's records of
``growth`` and ``waves`` hold the same keys, so they recompute too.  :func:`recompute` rebuilds the
question from those and asks it again; :func:`headline` reads the one number a
record is about, so that ``headline(recompute(rec))`` can be held against
``headline(rec)``.

A rheology whose constants a record cannot hold is refused when the record is made
(:func:`~ngf_spectral.model.rheology.rheology_constants`), and a record that names a
user's class without its constants is refused here: neither is ever rebuilt with the
class's defaults.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ngf_spectral.analysis import surface_waves
from ngf_spectral.analysis.froude import froude_curve
from ngf_spectral.analysis.incline import solve_incline
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.analysis.stability import growth_spectrum, stability_exchange

__all__ = ["recompute", "headline", "RECOMPUTABLE"]

#: Record kinds :func:`recompute` can solve again, and the headline quantity of each.
RECOMPUTABLE: dict[str, str] = {
    "InclineFlow": "Fr", "Hstop": "hstop_over_d", "FroudeCurve": "Fr", "Spectrum": "growth_rates",
    "StabilityTable": "static_growth_rate", "Dispersion": "growth_rate", "LongWave": "c2",
    "WaveThreshold": "H_c_over_d", "UnstableBand": "most_unstable_k", "NewtonianThreshold": "Re_c",
}


def recompute(record: Mapping[str, Any]) -> Any:
    """The result ``record`` describes, computed again from its ``parameters`` (and, for curves, its
    abscissae): one of the kinds of :data:`RECOMPUTABLE`, or a list of them.

    Raises
    ------
    ValueError
        A record of another kind, or one whose parameters do not say enough (a missing
        material constant, a user's rheology class without its constants, a spectrum of a
        bare problem or a dispersion relation on a base state given by hand: no incline).
    """
    if not isinstance(record, Mapping) or "kind" not in record:
        raise ValueError("recompute takes a record of to_record (a mapping with 'kind' and 'parameters')")
    kind = str(record["kind"])
    if kind == "list":
        return [recompute(item) for item in record.get("items", [])]
    if kind not in RECOMPUTABLE:
        raise ValueError(f"a record of kind {kind!r} cannot be recomputed (kinds: {', '.join(RECOMPUTABLE)})")
    params = record.get("parameters")
    if not isinstance(params, Mapping):
        raise ValueError(f"the {kind} record has no parameters")
    if kind == "FroudeCurve":
        R = _column(record, "R")
        return froude_curve(R, beta=float(params["beta"]), tol=float(params.get("tol", 1e-10)))
    if kind == "NewtonianThreshold":
        return surface_waves.newtonian_threshold(_column(record, "theta_deg"))
    if kind == "Spectrum" and "state" not in params:
        raise ValueError("the Spectrum record holds no 'state': it is the spectrum of a bare problem (no incline "
                         "question), which cannot be recomputed; ask growth_spectrum(incline, ...)")
    if kind in _WAVES and "rheology" not in params:
        raise ValueError(f"the {kind} record does not describe an incline (a result on a wave base state given "
                         "by hand): it cannot be recomputed")
    incline = Incline.from_description(params)
    if kind == "Hstop":
        theta = params["theta_deg"] if "theta_deg" in params else _column(record, "theta_deg")
        return incline.hstop(theta)
    if kind in _WAVES:
        return _WAVES[kind](incline, params, record)
    theta = float(params["theta_deg"])
    tol = float(params.get("tol", 1e-10))
    if kind == "Spectrum":
        return growth_spectrum(incline, theta, float(params["H_over_d"]), state=str(params["state"]),
                               modes=int(params["modes"]), kx=float(params["kx"]), tol=tol)
    if kind == "StabilityTable":
        return stability_exchange(incline, theta, _column(record, "H_over_d"), tol=tol)
    return solve_incline(incline, theta, float(params["H_over_d"]), tol=tol)


def _wave_settings(params: Mapping[str, Any]) -> dict[str, Any]:
    return {"t0": float(params.get("t0", surface_waves.T0_DEFAULT)), "local": bool(params.get("local", False))}


def _dispersion(incline: Incline, params: Mapping[str, Any], record: Mapping[str, Any]) -> Any:
    inertia = params.get("inertia")
    return surface_waves.dispersion(incline, float(params["theta_deg"]), float(params["H_over_d"]),
                                    _column(record, "k"), inertia=None if inertia is None else float(inertia),
                                    **_wave_settings(params))


def _long_wave(incline: Incline, params: Mapping[str, Any], record: Mapping[str, Any]) -> Any:
    return surface_waves.long_wave(incline, float(params["theta_deg"]), float(params["H_over_d"]),
                                   **_wave_settings(params))


def _unstable_band(incline: Incline, params: Mapping[str, Any], record: Mapping[str, Any]) -> Any:
    return surface_waves.unstable_band(incline, float(params["theta_deg"]), float(params["H_over_d"]),
                                       points=int(params.get("points", 48)), **_wave_settings(params))


def _wave_threshold(incline: Incline, params: Mapping[str, Any], record: Mapping[str, Any]) -> Any:
    return surface_waves.wave_threshold(incline, _column(record, "theta_deg"), H_max=float(params["H_max"]),
                                        H_min=float(params.get("H_min", 1.0)),
                                        scan_points=int(params.get("scan_points", 14)), **_wave_settings(params))


#: The wave kinds: each asked again of the record's incline, angle(s), thickness and settings.
_WAVES = {"Dispersion": _dispersion, "LongWave": _long_wave, "UnstableBand": _unstable_band,
          "WaveThreshold": _wave_threshold}


def headline(result_or_record: Any) -> Any:
    """The headline quantity of a result or of its record (:data:`RECOMPUTABLE`), as floats
    (``"inf"`` of a JSON record read back as ``inf``)."""
    if isinstance(result_or_record, list):
        return [headline(r) for r in result_or_record]
    if isinstance(result_or_record, Mapping):
        kind = str(result_or_record["kind"])
        key = RECOMPUTABLE[kind]
        if key in result_or_record:
            value = result_or_record[key]
            if isinstance(value, list):
                return np.array([_number(v) for v in value], dtype=float)
            return _number(value)
        return _column(result_or_record, key)
    key = RECOMPUTABLE[type(result_or_record).__name__]
    value = getattr(result_or_record, key)
    return float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float)


def _column(record: Mapping[str, Any], key: str) -> np.ndarray:
    cols = record.get("profiles")
    if not isinstance(cols, Mapping) or key not in cols:
        raise ValueError(f"the {record.get('kind')} record holds no {key!r} column (export it with profiles=True)")
    return np.array([_number(v) for v in cols[key]], dtype=float)


def _number(v: Any) -> float:
    return float("nan") if v is None else float(v)  # JSON's "inf" strings read back as inf
