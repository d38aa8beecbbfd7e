"""``ngf-spectral waves``: inertial free-surface stability of the steady flow (long surface waves)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ngf_spectral.cli.common import (
    add_bc_arguments,
    add_command,
    add_material_arguments,
    add_output_arguments,
    add_z_top_argument,
    check_degrees,
    check_outputs,
    describe_inputs,
    emit_table,
    incline_from_args,
    record,
)
from ngf_spectral.errors import ConvergenceError


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "waves",
        help="inertial stability of the steady flow: long surface waves (roll-wave threshold)",
        description="Linear stability of the uniform steady flow to perturbations ~ exp(i k x + lambda t) "
        "of velocity, pressure, fluidity and the free surface (full 2D inertial problem, NGF with dynamic "
        "mu and p and advected fluidity). Four modes: the dispersion relation of the surface mode at "
        "wavenumbers --k; the long-wave expansion lambda = -i c1 k + c2 k^2 (--long-wave; c2 > 0: long "
        "waves grow); the threshold (--threshold: every neutral thickness between H_stop and --H-max, the "
        "critical thickness H_c and Froude number); the Newtonian check (--newtonian: Benjamin-Yih Re_c). "
        "--local replaces NGF by the local mu(I) law on its Bagnold flow. Phase speed c = -Im lambda / k "
        "(> 0: downslope).",
        examples=["ngf-spectral waves --theta 25 --H 20 --k 0.01 0.05 0.1 --json",
                  "ngf-spectral waves --theta 25 --H 20 --long-wave",
                  "ngf-spectral waves --theta 22 25 28 --threshold --json",
                  "ngf-spectral waves --theta 25 --threshold --local --z-top 0",
                  "ngf-spectral waves --newtonian --theta 5 10 30 --json"],
        units="lengths (H, H_c) in d, k in 1/d, growth_rate in sqrt(G/d), phase_speed and c1 in sqrt(G d), "
              "c2 in d sqrt(G d), t0 in sqrt(d/G); with --d-m and --G the frequency f = k c / 2 pi in Hz "
              "(--k: per k; --long-wave: of the most unstable wave, with the cut-off k_c, when c2 > 0)",
    )
    p.add_argument("--theta", type=float, nargs="+", required=True, metavar="DEG", help="inclination(s) in degrees")
    p.add_argument("--H", type=float, default=None, metavar="H_OVER_D", help="layer thickness in d")
    p.add_argument("--k", type=float, nargs="+", default=None, metavar="K", help="wavenumbers in 1/d (>= 0)")
    p.add_argument("--long-wave", action="store_true", dest="long_wave", help="the long-wave coefficients c1, c2")
    p.add_argument("--threshold", action="store_true", help="neutral thicknesses and H_c at each --theta")
    p.add_argument("--newtonian", action="store_true", help="Benjamin-Yih check: Re_c of a Newtonian film")
    p.add_argument("--local", action="store_true", help="the local mu(I) law instead of NGF")
    p.add_argument("--t0", type=float, default=None, metavar="T0",
                   help="fluidity time scale in sqrt(d/G) (default 1; 0 = the slaved limit)")
    p.add_argument("--H-max", type=float, default=200.0, dest="H_max", metavar="H",
                   help="--threshold: largest thickness scanned, in d (default 200)")
    p.add_argument("--d-m", type=float, default=None, dest="d_m", metavar="D",
                   help="grain diameter in m (with --G: frequencies f = k c / 2 pi in Hz)")
    p.add_argument("--G", type=float, default=None, metavar="G", help="gravity in m/s^2 (with --d-m)")
    add_material_arguments(p)
    add_bc_arguments(p)
    add_z_top_argument(p)
    add_output_arguments(p, json_help="print one JSON record instead of the table",
                         csv_help="also write the table's rows (with all parameters) to FILE")
    p.set_defaults(func=run)


def _t0(args: argparse.Namespace) -> float:
    from ngf_spectral.analysis.surface_waves import T0_DEFAULT

    if args.t0 is None:
        return T0_DEFAULT
    if not (math.isfinite(args.t0) and args.t0 >= 0.0):
        raise ValueError(f"--t0 {args.t0!r} is outside the valid range [0, 1e6] (0 = the slaved limit)")
    return float(args.t0)


#: Units of the outputs (lengths in d, velocities in sqrt(G d), time in sqrt(d/G)).
WAVE_UNITS = {"k": "1/d", "growth_rate": "sqrt(G/d)", "growth_rate_errors": "sqrt(G/d)", "phase_speed": "sqrt(G d)",
              "c1": "sqrt(G d)", "mean_velocity": "sqrt(G d)", "c2": "d sqrt(G d)", "H_c_over_d": "d",
              "neutral_H_over_d": "d", "hstop_over_d": "d", "t0": "sqrt(d/G)", "frequency_hz": "Hz",
              "theta_deg": "deg", "H_over_d": "d", "H_max": "d", "z_top": "d", "cutoff_k": "1/d",
              "most_unstable_k": "1/d", "max_growth_rate": "sqrt(G/d)", "most_unstable_phase_speed": "sqrt(G d)",
              "most_unstable_frequency_hz": "Hz"}


def _emit(args: argparse.Namespace, kind: str, result: Any, columns: dict[str, Any], inputs: dict[str, Any],
          shown: list[str], title: str) -> None:
    """The one shape of a tabular command (:func:`~ngf_spectral.cli.common.emit_table`): ``N`` and
    the headline ``error_estimate`` (the largest of the rows') at the top, the inputs under
    ``parameters``, the table as ``columns`` under ``profiles`` (one row per k / angle; the
    long wave is one row)."""
    import numpy as np

    errors = [e for e in columns["error_estimate"] if e == e]  # a NaN row (no H_c found) has no estimate
    scalars = {"N": result.N, "error_estimate": float(max(errors or [0.0]))}
    units = {k: v for k, v in WAVE_UNITS.items() if k in columns or k in inputs}
    profiles = {}
    for name, col in columns.items():
        if col and isinstance(col[0], list):  # a list per row (neutral_H_over_d): an object column
            cells = np.empty(len(col), dtype=object)
            cells[:] = col
            col = cells
        profiles[name] = col
    if not args.json and args.csv != "-":
        print(title)
    emit_table(args, record(kind, scalars, inputs, units, result=result, profiles=profiles), shown)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis import surface_waves as aw

    check_outputs(args, {"--csv": args.csv})
    modes = [bool(args.k), args.long_wave, args.threshold, args.newtonian]
    if sum(modes) != 1:
        raise ValueError("give exactly one of --k K [K ...], --long-wave, --threshold, --newtonian")
    check_degrees("--theta", args.theta)
    if args.newtonian:
        nt = aw.newtonian_threshold(args.theta)
        cols = {"theta_deg": nt.theta_deg.tolist(), "Re_c": nt.Re_c.tolist(), "Fr_c_cos": nt.Fr_c_cos.tolist(),
                "c1_over_mean_velocity": nt.c1_over_mean_velocity.tolist(),
                "error_estimate": nt.error_estimate.tolist()}
        _emit(args, "NewtonianThreshold", nt, cols, {"rheology": "newtonian"},
              ["theta_deg", "Re_c", "Fr_c_cos", "c1_over_mean_velocity"],
              "Newtonian film (Benjamin-Yih): Re_c = U_mean h / nu, Fr = U_mean / sqrt(G h cos theta)")
        return 0
    incline = incline_from_args(args)  # the rheology, --z-top and the BCs: the one value every mode takes
    t0 = _t0(args)
    common = {"rheology": incline.rheology.name, "local": args.local, "t0": 0.0 if args.local else t0,
              "z_top": incline.z_top, "surface": incline.surface.name, "base": incline.base.name,
              **describe_inputs(args)}
    if args.threshold:
        res = aw.wave_threshold(incline, args.theta, t0=t0, local=args.local, H_max=args.H_max)
        cols = {"theta_deg": res.theta_deg.tolist(), "hstop_over_d": res.hstop_over_d.tolist(),
                "H_c_over_d": res.H_c_over_d.tolist(), "Fr_c": res.Fr_c.tolist(), "Fr_c_cos": res.Fr_c_cos.tolist(),
                "neutral_H_over_d": [v.tolist() for v in res.neutral_H_over_d],
                "error_estimate": [float(e) for e in res.error_estimate]}
        _emit(args, "WaveThreshold", res, cols, {"H_max": args.H_max, **common},
              ["theta_deg", "hstop_over_d", "H_c_over_d", "Fr_c", "Fr_c_cos"],
              f"long-wave threshold ({'local mu(I)' if args.local else 'NGF'}); H_c = nan means stable up to "
              f"H_max = {args.H_max:g} d; neutral thicknesses: "
              + "; ".join(f"{th:g} deg: {', '.join(f'{h:.6g}' for h in v) or 'none'}"
                          for th, v in zip(res.theta_deg, res.neutral_H_over_d, strict=True)))
        return 0
    if len(args.theta) != 1:
        raise ValueError(f"--theta takes one angle with --k or --long-wave, got {len(args.theta)}")
    if args.H is None:
        raise ValueError("--H is required with --k or --long-wave")
    theta = float(args.theta[0])
    inputs = {"theta_deg": theta, "H_over_d": args.H, **common}
    if (args.d_m is None) != (args.G is None):
        raise ValueError("--d-m and --G go together (frequencies in Hz need both)")
    if args.d_m is not None and not (args.d_m > 0 and args.G > 0 and math.isfinite(args.d_m) and math.isfinite(args.G)):
        raise ValueError(f"--d-m {args.d_m!r} and --G {args.G!r} must be positive and finite")
    if args.long_wave:
        lw = aw.long_wave(incline, theta, args.H, t0=t0, local=args.local)
        row: dict[str, Any] = {
            "c1_over_mean_velocity": lw.c1 / lw.mean_velocity, "c2": lw.c2,
            "kinematic_speed_over_mean_velocity": lw.kinematic_speed / lw.mean_velocity,
            "kinematic_error": lw.kinematic_error, "unstable": lw.unstable, "c1": lw.c1,
            "mean_velocity": lw.mean_velocity, "Fr": lw.Fr, "Fr_cos": lw.Fr_cos, "error_estimate": lw.error_estimate}
        if lw.unstable:  # the band 0 < k < k_c and its fastest wave
            band = aw.unstable_band(incline, theta, args.H, t0=t0, local=args.local)
            row.update(cutoff_k=band.cutoff_k, most_unstable_k=band.most_unstable_k,
                       max_growth_rate=band.max_growth_rate, most_unstable_phase_speed=band.phase_speed)
            if args.d_m is not None and args.G is not None:
                row["most_unstable_frequency_hz"] = band.frequency(args.d_m, args.G)
        _emit(args, "LongWave", lw, {k: [v] for k, v in row.items()}, inputs,
              ["c1_over_mean_velocity", "kinematic_speed_over_mean_velocity", "c2", "unstable", "Fr"],
              f"long waves at theta = {theta:g} deg, H = {args.H:g} d: lambda = -i c1 k + c2 k^2"
              + (f"; unstable for 0 < k < {row['cutoff_k']:.6g}/d, fastest k = {row['most_unstable_k']:.6g}/d"
                 if "cutoff_k" in row else "")
              + (f" (f = {row['most_unstable_frequency_hz']:.4g} Hz)" if "most_unstable_frequency_hz" in row else ""))
        if not lw.converged:  # shown (its record says converged = false), but not an answer: status 2
            raise ConvergenceError(f"--long-wave at --theta {theta:g} --H {args.H:g}: c1, c2 change by "
                                   f"{lw.error_estimate:.1e} between the two grids, above {aw.WAVE_TOL:g}")
        return 0
    for kv in args.k:
        if not (math.isfinite(kv) and kv >= 0):
            raise ValueError(f"--k {kv!r} is outside the valid range [0, inf) (wavenumbers in 1/d)")
    d = aw.dispersion(incline, theta, args.H, args.k, t0=t0, local=args.local)
    cols = {"k": d.k.tolist(), "growth_rate": d.growth_rate.tolist(), "phase_speed": d.phase_speed.tolist(),
            "growth_rate_errors": d.growth_rate_errors.tolist(), "error_estimate": d.error_estimate.tolist()}
    shown = ["k", "growth_rate", "phase_speed", "error_estimate"]
    if args.d_m is not None:
        scale = math.sqrt(args.G / args.d_m)  # k c / 2 pi in sqrt(G/d) -> Hz
        cols["frequency_hz"] = [k * c / (2 * math.pi) * scale for k, c in zip(cols["k"], cols["phase_speed"], strict=True)]
        shown.append("frequency_hz")
    _emit(args, "Dispersion", d, cols, inputs, shown,
          f"surface mode at theta = {theta:g} deg, H = {args.H:g} d, N = {d.N} (growth rate in sqrt(G/d), "
          "phase speed in sqrt(G d))")
    return 0
