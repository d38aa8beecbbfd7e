"""``ngf-spectral wellposed``: is local mu(I), regularised mu(I) or NGF well-posed at given I?"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any

from ngf_spectral.cli.common import (
    add_command,
    add_material_arguments,
    add_output_arguments,
    check_outputs,
    describe_inputs,
    emit_table,
    rheology_from_args,
)

if TYPE_CHECKING:
    from ngf_spectral.analysis.wellposedness import WellPosedness

#: ``--rheology regularised`` is Barker & Gray's law, a Rheology class of the model layer.
REGULARISED_CLASS = "ngf_spectral.model.barker_gray:RegularisedRheology"

#: The relative tolerance of each supremum (well_posedness's default), recorded so that the record recomputes.
TOL = 1e-9

#: The columns of the table (one row per I) taken from each :class:`WellPosedness`; its report's
#: N, converged, error_estimate and message follow them.
ROW_FIELDS = ("I", "C", "well_posed_local", "sup_growth_rate", "k_at_sup", "bounded", "phi_at_sup_deg",
              "hadamard_rate", "long_wave_rate", "peak_growth_rate", "k_at_peak", "nonlocal_bound", "mu", "nu")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub, "wellposed",
        help="well-posedness window of the local mu(I) law and the supremum of the growth rate "
             "(local mu(I), regularised mu(I), NGF) in simple shear",
        description="Linear stability of homogeneous simple shear at inertial number I, with frozen "
        "coefficients (Barker et al. 2015): the growth rate Re lambda(k, phi) of plane waves of wavenumber k "
        "and direction phi. I_min, I_max: the window where the local law is well-posed, the roots of Barker & "
        "Gray's C(I) = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2, nu = I mu'/mu (their Eq. 3.9). Per I: C, "
        "well_posed_local (C <= 0), and for the model chosen by --A and --t0 (--A 0 --t0 0: the local law; "
        "--A > 0: NGF, default A of the material; --t0 > 0: the fluidity relaxes in time t0) the supremum of "
        "Re lambda over k and phi, where it is attained, and whether it is bounded (growth unbounded like k^2 "
        "= ill-posed). --rheology regularised is Barker & Gray's partially regularised law (alpha: "
        "--rheology-param alpha=1.9). Every state has Re lambda -> about 1/2 as k -> 0 (the frozen base shear; "
        "long_wave_rate); peak_growth_rate is the finite-wavelength instability where it exists, and "
        "nonlocal_bound its leading-order value (mu kappa/(phi I^2 nu A^2)) max (sqrt Q - sqrt D)^2/D1, "
        "proportional to A^-2 (A > 0, t0 = 0).",
        examples=["ngf-spectral wellposed --I 0.005 0.1 2 --A 0",
                  "ngf-spectral wellposed --I 0.005 0.1 2",
                  "ngf-spectral wellposed --I 0.005 --A 0.2 --t0 1 --json",
                  "ngf-spectral wellposed --I 0.005 --rheology regularised --A 0",
                  "ngf-spectral wellposed --I 0.01 --mu-s 0.38 --mu2 0.64 --I0 0.279 --csv -"],
        units="I, C, nu, mu dimensionless; sup_growth_rate, long_wave_rate, peak_growth_rate in units of the base "
              "shear rate gamma0; k_at_sup, k_at_peak in 1/d; phi_at_sup_deg in degrees from the flow direction; "
              "hadamard_rate in gamma0 d^2; t0 in d sqrt(rho_s/p0) (t0 gamma0 = t0 I)",
    )
    p.add_argument("--I", type=float, nargs="+", required=True, dest="I_values", metavar="I",
                   help="inertial numbers of the base shear, > 0")
    p.add_argument("--t0", type=float, default=0.0,
                   help="fluidity time t0 in d sqrt(rho_s/p0) (default 0: the fluidity slaved)")
    add_material_arguments(p)
    add_output_arguments(p, json_help="print one JSON record (the inertial numbers as columns under profiles) "
                         "instead of a table", csv_help="also write the columns (parameters and units as # comments) to FILE")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ngf_spectral.analysis.wellposedness import well_posedness
    from ngf_spectral.io.export import make_record
    from ngf_spectral.model.wellposedness import well_posed_window
    from ngf_spectral.results import report_of

    check_outputs(args, {"--csv": args.csv})
    if args.rheology == "regularised":
        args.rheology = REGULARISED_CLASS
    # --A 0 is the local law here; the material itself keeps a positive A (it is not used then)
    A = args.A
    if A is not None and A == 0.0:
        args.A = None
    elif A is not None and not (math.isfinite(A) and A > 0):
        raise ValueError(f"--A {A!r} is outside the valid range [0, 1e100] (0: the local mu(I) law)")
    if not (math.isfinite(args.t0) and args.t0 >= 0):
        raise ValueError(f"--t0 {args.t0!r} is outside the valid range [0, inf) (in d sqrt(rho_s/p0))")
    for i in args.I_values:
        if not (math.isfinite(i) and i > 0):
            raise ValueError(f"--I {i!r} is outside the valid range (0, inf) of the inertial number")
    rheology = rheology_from_args(args)
    amplitude = rheology.material.A if A is None else A
    window = well_posed_window(rheology)
    # A: the model's; the material's is material_A (as in the Python records: they recompute alike)
    params = {"A": amplitude, "t0": args.t0,
              **{k: v for k, v in describe_inputs(args).items() if k != "A"},
              "material_A": rheology.material.A, "tol": TOL}
    if amplitude == 0.0:
        model = "local mu(I)" if args.t0 == 0.0 else "local mu(I), relaxing fluidity (A = 0, t0 > 0)"
    else:
        model = "NGF"
    results: list[WellPosedness] = []
    for i in args.I_values:
        try:
            results.append(well_posedness(rheology, i, A=amplitude, t0=args.t0, tol=TOL))
        except ValueError as exc:
            raise ValueError(f"--I {i:g}: {exc}") from None
    # one shape for every tabular command: one row per I, as columns under profiles
    columns: dict[str, list[Any]] = {name: [getattr(w, name) for w in results] for name in ROW_FIELDS}
    reports = [w.report() for w in results]
    for name in ("N", "converged", "error_estimate", "message"):
        columns[name] = [getattr(r, name) for r in reports]
    report = report_of({"N": columns["N"], "converged": all(columns["converged"]),
                        "error_estimate": columns["error_estimate"],
                        "message": "; ".join(f"I = {w.I:g}: {r.message}" for w, r in zip(results, reports, strict=True))})
    scalars = {"I_min": window.I_min, "I_max": window.I_max, "model": model}
    units = {"sup_growth_rate": "gamma0", "long_wave_rate": "gamma0", "peak_growth_rate": "gamma0",
             "nonlocal_bound": "gamma0",
             "k_at_sup": "1/d", "k_at_peak": "1/d", "phi_at_sup_deg": "degrees",
             "hadamard_rate": "gamma0 d^2", "t0": "d sqrt(rho_s/p0)", "I": "1", "I_min": "1", "I_max": "1",
             "material_A": "1"}
    rec = make_record("WellPosedness", scalars, params, units=units, report=report, profiles=columns)
    if not args.json and args.csv != "-":
        lo = "none" if window.I_min is None else f"{window.I_min:.6g}"
        hi = "none" if window.I_max is None else f"{window.I_max:.6g}"
        print(f"{rheology.name}: local law well-posed for {lo} <= I <= {hi} (C(I) <= 0); model: {model}, "
              f"A = {amplitude:g}, t0 = {args.t0:g} d sqrt(rho_s/p0); rates in gamma0, k in 1/d")
    emit_table(args, rec, ["I", "C", "well_posed_local", "bounded", "sup_growth_rate", "k_at_sup",
                           "phi_at_sup_deg", "peak_growth_rate", "k_at_peak"])
    return 0
