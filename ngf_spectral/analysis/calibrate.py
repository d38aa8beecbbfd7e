"""Calibration: fit the nonlocal amplitude A (and optionally mu_s, mu2) to H_stop(theta) data.

The model is the linear stability of the static layer (Eqs. 10-11): a layer of
thickness H at angle theta flows when ``k I_loc(tan theta) / A^2 > lambda_1(H)``,
with ``lambda_1(H)`` the leading eigenvalue of ``-d^2/dz^2`` on ``[0, H]`` with
the fluidity BCs -- ``(pi/2H)^2`` for the paper's (Neumann surface, Dirichlet
base), so ``H_stop = (pi A/2)/sqrt(k I_loc)`` (Eq. 11); any Robin BCs through
the static layer's scalar equation (:mod:`ngf_spectral.solvers.static_layer`:
``lambda_1(H)`` by monotone Newton, ``H_stop(a)`` and its derivative in closed
form -- no eigen-solve, one evaluation per distinct H).  Only ``k I_loc`` enters: for the
Jop and consistent rheologies it is ``Delta mu (mu - mu_s)/(mu2 - mu)`` (``b``
and ``B`` drop out), for the linear one ``mu - mu_s`` (``mu2`` drops out and
cannot be fitted).

Every rheology, built-in or a user's, is fitted the same way: the model asks the
rheology object for its source ``k I_loc``, the source's inverse and their
derivatives in the parameters (:meth:`Rheology.source_inverse
<ngf_spectral.model.rheology.Rheology.source_inverse>`, ``source_gradient``,
``source_inverse_gradient``) -- closed forms for the built-in rheologies, bisection
and differences for others -- so no formula of a rheology is written out here.  The
material's ``A``, ``mu_s``, ``mu2`` are fitted in the bounded variables below, any
other parameter (a rheology's own, e.g. a power law's exponent) in log.

Residuals: in theta at given H (default), or in log H at given theta
----------------------------------------------------------------------
``space="theta"`` (default) fits ``theta_stop(H_i) - theta_i`` in degrees,
with ``theta_stop(H)`` the exact inverse of the stability condition::

    s = A^2 lambda_1(H),   tan theta_stop = (mu2 s + Delta mu mu_s)/(s + Delta mu)   (Jop, consistent)
                           tan theta_stop = mu_s + s                                  (linear)

This is the better-posed choice: ``H_stop`` diverges at ``theta_1``, so near
it a tiny error in the angle is a huge error in H (and the H residual is
undefined when a trial ``theta_1`` passes a data angle), while
``theta_stop(H)`` is smooth, bounded in ``(theta_1, theta_2)`` and defined for
*every* trial parameter -- the fit needs no constraints tied to the data and
the residuals have uniform scale.  It is also how the data are taken (a
layer of known thickness is tilted until it flows).  ``space="H"`` fits
``ln H_stop(theta_i) - ln H_i`` (relative errors in H, for data whose error is
in the measured deposit thickness); it constrains ``mu_s < tan theta_min``
and ``mu2 > tan theta_max``.

Standard errors are from the Jacobian ``J`` of the residuals at the optimum
(analytic, not differenced): ``cov = s^2 (J^T J)^{-1}``, ``s^2 = sum r^2 /
(n - p)`` (or ``sigma^2`` when the measurement error is known).

What ``success`` means
----------------------
The optimiser stopped on a tolerance *and* the fit is sensible: (i) the
residual is orthogonal to the Jacobian's columns (first-order optimality,
``|J_j . r| <= 1e-4 |J_j| |r|`` with J by differences of the residuals,
independent of the analytic Jacobian the optimiser used -- its ``xtol`` stop
also fires when a wrong derivative keeps it from moving); (ii) no
parameter ended on a bound; (iii) the residual std is at most
``MAX_RESIDUAL_STD`` (2 degrees, or ln 2 -- a factor 2 -- in ln H), or with a
known ``sigma`` the reduced chi^2 is below its 99.9% quantile.  Otherwise
``success`` is False and ``message`` says which test failed.

Data files
----------
CSV with a header naming the columns ``theta_deg`` (degrees) and
``hstop_over_d`` (H_stop in grain diameters); other columns are ignored unless one is named
as the per-point measurement error (``read_hstop_csv(path, sigma_column="sigma_deg")``: degrees,
or relative in H for ``space="H"``; each finite and in ``SIGMA_RANGE``);
``#`` starts a comment (whole line or end of line); blank lines are skipped.
Every error names the file and the line (:class:`DataError`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2

from ngf_spectral import validation as check
from ngf_spectral._version import __version__
from ngf_spectral.analysis.spec import Incline
from ngf_spectral.errors import ConvergenceError
from ngf_spectral.model.problem import DIRICHLET, NEUMANN, RobinBC, parse_bc
from ngf_spectral.model.rheology import (
    GLASS_BEADS,
    RHEOLOGY_NAMES,
    Material,
    Rheology,
    make_rheology,
    rheology_or_jop,
)
from ngf_spectral.results import FrozenResult, Result
from ngf_spectral.solvers.static_layer import (
    HSTOP_RTOL,
    lowest_static_eigenvalue,
    static_hstop_values,
)

__all__ = ["DataError", "HstopData", "hstop_data", "read_hstop_csv", "CalibrationResult", "calibrate",
           "theta_stop", "theta_stop_of", "FITTABLE", "CSV_COLUMNS", "MAX_RESIDUAL_STD"]

log = logging.getLogger(__name__)

#: Parameters that H_stop data can constrain.
FITTABLE: tuple[str, ...] = ("A", "mu_s", "mu2")
#: Required CSV columns.
CSV_COLUMNS: tuple[str, str] = ("theta_deg", "hstop_over_d")
#: Known measurement errors accepted: the covariance sigma^2 (J^T J)^-1 and chi^2 = (s/sigma)^2 must be
#: doubles (sigma = 1e300 and 1e-300 overflowed them: "the computation failed (OverflowError)").
SIGMA_RANGE: tuple[float, float] = (1e-100, 1e100)

#: Largest residual std of a sensible fit without a known sigma: degrees (space "theta"), ln H (space "H").
MAX_RESIDUAL_STD: dict[str, float] = {"theta": 2.0, "H": math.log(2.0)}
#: First-order optimality: largest |cos| between the residual and a Jacobian column at a success.
_OPTIMALITY_COS = 1e-4
_DEG = 180.0 / math.pi


class DataError(ValueError):
    """Malformed H_stop data; ``line`` is the 1-based line number in ``source`` (None if not from a file)."""

    def __init__(self, message: str, *, source: str = "<data>", line: int | None = None) -> None:
        where = source if line is None else f"{source}, line {line}"
        super().__init__(f"{where}: {message}")
        self.source, self.line = source, line


# -- data ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class HstopData(FrozenResult):
    """Validated H_stop(theta) measurements.

    Attributes
    ----------
    theta_deg, hstop_over_d : ndarray
        Angles in degrees, in (0, 90); stopping heights in d, finite and > 0.
    lines : ndarray of int
        Line of each point in ``source`` (0 when given as arrays).
    source : str
    sigma : ndarray or None
        Per-point measurement errors read with the data (:func:`read_hstop_csv`'s
        ``sigma_column``); :func:`calibrate` uses them when its ``sigma`` is not given.
    """

    theta_deg: np.ndarray
    hstop_over_d: np.ndarray
    lines: np.ndarray
    source: str = "<arrays>"
    sigma: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.theta_deg.size)

    def where(self, i: int) -> str:
        return f"line {int(self.lines[i])}" if self.lines[i] > 0 else f"point {i}"


def hstop_data(theta_deg: Any, hstop_over_d: Any, *, source: str = "<arrays>") -> HstopData:
    """:class:`HstopData` from two equal-length sequences (validated; errors name the point)."""
    th = check.real_array("theta_deg", theta_deg).ravel()
    hs = check.real_array("hstop_over_d", hstop_over_d).ravel()
    if th.size != hs.size:
        raise DataError(f"theta_deg has {th.size} values but hstop_over_d has {hs.size}", source=source)
    if th.size == 0:
        raise DataError("no data points", source=source)
    for i in range(th.size):
        _check_point(th[i], hs[i], source, None, f"point {i}: ")
    return HstopData(th, hs, np.zeros(th.size, dtype=int), source)


def _check_point(theta: float, h: float, source: str, line: int | None, prefix: str = "") -> None:
    theta, h = float(theta), float(h)
    if not 0.0 < theta < 90.0:
        raise DataError(f"{prefix}theta_deg = {theta!r} is outside the valid range (0, 90)", source=source, line=line)
    if not (math.isfinite(h) and h > 0.0):
        raise DataError(f"{prefix}hstop_over_d = {h!r} is outside the valid range (0, inf)", source=source, line=line)


def read_hstop_csv(path_or_buffer: str | os.PathLike[str] | IO[str], *,
                   sigma_column: str | None = None) -> HstopData:
    """Read ``theta_deg, hstop_over_d`` data from a CSV file (see the module docstring).

    ``sigma_column`` names a column of per-point measurement errors (in :func:`calibrate`'s
    units: degrees, or relative in H for ``space="H"``), read into ``HstopData.sigma``.

    Raises
    ------
    DataError (a ValueError)
        Unreadable file, missing header or columns, a row with the wrong
        number of fields, text where a number goes, NaN/inf, an angle outside
        (0, 90), a height <= 0 or a sigma outside ``SIGMA_RANGE`` -- always with the line number.
    """
    if hasattr(path_or_buffer, "read"):
        source = str(getattr(path_or_buffer, "name", "<buffer>"))
        try:
            text = path_or_buffer.read()  # type: ignore[union-attr]
        except (OSError, UnicodeDecodeError) as exc:
            raise DataError(f"cannot read: {exc}", source=source) from None
    else:
        if isinstance(path_or_buffer, bool) or not isinstance(path_or_buffer, str | os.PathLike):
            raise ValueError(f"path_or_buffer must be a path or a text stream, got {path_or_buffer!r}")
        source = os.fspath(path_or_buffer)
        try:
            with open(path_or_buffer, encoding="utf-8-sig") as fh:
                text = fh.read()
        except UnicodeDecodeError:
            raise DataError("not a UTF-8 text file", source=source) from None
        except OSError as exc:
            raise DataError(f"cannot read the file ({exc.strerror or exc})", source=source) from None
    if not isinstance(text, str):
        raise DataError("expected text, got bytes (open the file in text mode)", source=source)
    header: list[str] | None = None
    names: tuple[str, ...] = CSV_COLUMNS
    if sigma_column is not None:
        if not isinstance(sigma_column, str) or not sigma_column.strip():
            raise ValueError(f"sigma_column must be a column name, got {sigma_column!r}")
        sigma_column = sigma_column.strip().lower()
        if sigma_column in CSV_COLUMNS:
            raise ValueError(f"sigma_column = {sigma_column!r} is one of the data columns {', '.join(CSV_COLUMNS)}")
        names = (*CSV_COLUMNS, sigma_column)
    cols: tuple[int, ...] = (0, 1)
    thetas, heights, sigmas, lines = [], [], [], []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        body = raw.split("#", 1)[0].strip()
        if not body:
            continue
        fields = [f.strip() for f in next(csv.reader(io.StringIO(body)))]
        if header is None:
            header = [f.lower() for f in fields]
            if sigma_column is not None and sigma_column not in header:
                raise DataError(f"the header {', '.join(fields)!s} has no column {sigma_column!r} for the per-point "
                                "sigma", source=source, line=lineno)
            missing = [c for c in CSV_COLUMNS if c not in header]
            if missing:
                raise DataError(f"the header {', '.join(fields)!s} lacks the column(s) {', '.join(missing)} "
                                f"(need {', '.join(CSV_COLUMNS)})", source=source, line=lineno)
            dup = sorted({c for c in header if header.count(c) > 1 and c in names})
            if dup:
                raise DataError(f"column(s) {', '.join(dup)} appear twice in the header", source=source, line=lineno)
            cols = tuple(header.index(c) for c in names)
            continue
        if len(fields) != len(header):
            raise DataError(f"expected {len(header)} fields ({', '.join(header)}), found {len(fields)}",
                            source=source, line=lineno)
        vals = []
        for name, j in zip(names, cols, strict=True):
            try:
                v = float(fields[j])
            except ValueError:
                raise DataError(f"{name} = {fields[j]!r} is not a number", source=source, line=lineno) from None
            if not math.isfinite(v):
                raise DataError(f"{name} = {fields[j]!r} is not finite", source=source, line=lineno)
            vals.append(v)
        _check_point(vals[0], vals[1], source, lineno)
        if sigma_column is not None:
            lo, hi = SIGMA_RANGE
            if not lo <= vals[2] <= hi:
                raise DataError(f"{sigma_column} = {fields[cols[2]]!r} is outside the valid range [{lo:g}, {hi:g}]",
                                source=source, line=lineno)
            sigmas.append(vals[2])
        thetas.append(vals[0])
        heights.append(vals[1])
        lines.append(lineno)
    if header is None:
        raise DataError(f"no header line (expected the columns {', '.join(CSV_COLUMNS)})", source=source)
    if not thetas:
        raise DataError("no data rows after the header", source=source)
    return HstopData(np.array(thetas), np.array(heights), np.array(lines, dtype=int), source,
                     np.array(sigmas) if sigma_column is not None else None)


# -- the model ------------------------------------------------------------------------
def _lambda1(H: np.ndarray, surface: RobinBC, base: RobinBC) -> tuple[np.ndarray, int, float]:
    """Leading eigenvalue of ``-d^2/dz^2`` on [0, H] with the BCs: ``(values, N, rel. error)``.

    Closed forms for Dirichlet/Neumann ends, else the static layer's scalar
    equation, solved once per distinct H (N = 0: no discretisation either way).
    """
    lam, rel = lowest_static_eigenvalue(H, surface, base)
    return lam, 0, rel


def _theta_model(lam: np.ndarray, rheology: Rheology, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """theta_stop(H) in degrees from lambda_1(H), and its gradient in the parameters ``names`` (rows: points).

    The layer starts to flow where ``k I_loc(tan theta) = s = A^2 lambda_1(H)`` (Eqs. 10-11),
    so ``tan theta_stop = rheology.source_inverse(s)`` -- the rheology's own inverse (in closed
    form for the built-in ones: ``mu_s + s`` linear, ``(mu2 s + Delta mu mu_s)/(s + Delta mu)``
    Jop and consistent) and its own derivatives; ``A`` enters through ``s`` as well.
    """
    A = rheology.material.A
    s = A * A * lam
    mu = np.asarray(rheology.source_inverse(s), dtype=float)
    if not names:
        return _DEG * np.arctan(mu), np.zeros((mu.size, 0))
    dmu_ds, dmu = rheology.source_inverse_gradient(s, names)
    if "A" in names:
        with np.errstate(invalid="ignore"):  # s = inf (H -> 0): dmu/ds = 0 there, 0 * inf below
            dmu[:, list(names).index("A")] += np.where(np.isfinite(s), dmu_ds * 2 * s / A, 0.0)  # ds/dA = 2 s/A
    with np.errstate(over="ignore", invalid="ignore"):
        dtheta = _DEG / (1.0 + mu * mu)
        grad = dtheta[:, None] * dmu
    # the linear law at s = inf: theta = 90 deg exactly, where every derivative vanishes (0 * inf)
    return _DEG * np.arctan(mu), np.where(np.isfinite(grad), grad, 0.0)


def _positive_thicknesses(H_over_d: Any) -> np.ndarray:
    H = check.real_array("H_over_d", H_over_d)
    if np.any(H <= 0):
        raise ValueError(f"H_over_d = {float(H[H <= 0].ravel()[0])!r} is outside the valid range (0, inf)")
    return H


def theta_stop(H_over_d: Any, material: Material | Rheology = GLASS_BEADS, *, rheology: str | Rheology = "jop",
               surface: str | RobinBC = "neumann", base: str | RobinBC = "dirichlet") -> float | np.ndarray:
    """The angle at which a layer of thickness ``H_over_d`` starts to flow (inverse of Eq. 11).

    ``theta_1 < theta_stop(H) < theta_2``; ``theta_stop -> theta_1`` as H grows.  A thin
    convenience for :meth:`Incline.theta_stop <ngf_spectral.analysis.spec.Incline.theta_stop>`
    (any rheology: a name with ``material``, or a rheology object).
    """
    H = _positive_thicknesses(H_over_d)
    if isinstance(rheology, str) and not isinstance(material, Rheology):
        rheology = _rheology_name(rheology)
    elif isinstance(material, Rheology) and rheology == "jop":
        rheology = None  # type: ignore[assignment]  # the object given as material decides
    return Incline.build(material, rheology, surface=surface, base=base).theta_stop(H)


def theta_stop_of(rheology: Rheology, H_over_d: Any, *, surface: str | RobinBC = "neumann",
                  base: str | RobinBC = "dirichlet") -> np.ndarray:
    """theta_stop(H) of any rheology object, as an array (at least 1-D) shaped like ``H_over_d``.

    The same stability condition as :func:`theta_stop` -- ``k I_loc(tan theta)/A^2 =
    lambda_1(H)``, which is where the H_stop policy
    (:func:`ngf_spectral.analysis.hstop.stopping_height`) gives ``H`` -- solved by the
    rheology's :meth:`~ngf_spectral.model.rheology.Rheology.source_inverse`.
    """
    if not isinstance(rheology, Rheology):
        raise ValueError(f"rheology must be a Rheology, got {rheology!r}")
    H = np.atleast_1d(_positive_thicknesses(H_over_d)).astype(float)
    return np.atleast_1d(Incline(rheology, surface=parse_bc(surface), base=parse_bc(base)).theta_stop(H))


#: ln H_stop reported where a trial rheology puts a data angle outside its flowing range
#: (H_stop = inf below theta_1, 0 above theta_2), so that the residuals stay finite.
_LN_HSTOP_LIMIT = math.log(1e300)


def _hstop_model(theta: np.ndarray, rheology: Rheology, names: Sequence[str], surface: RobinBC,
                 base: RobinBC) -> tuple[np.ndarray, np.ndarray, int]:
    """ln H_stop(theta_i) and its gradient in the parameters ``names``; and the resolution N (0).

    ``a = k I_loc(tan theta)/A^2`` from the rheology's own source and source gradient
    (Eq. 10), then ``H_stop(a)``: Eq. 11 or the static layer's closed form for Robin BCs.
    Angles outside the rheology's flowing range get ``+-ln 1e300`` and no gradient (H-space
    fits keep the data inside by their bounds on mu_s and mu2).
    """
    A = rheology.material.A
    mu = np.tan(np.radians(theta))
    static, runaway = rheology.flow_masks(mu)
    inside = ~(static | runaway)
    lnH = np.where(static, _LN_HSTOP_LIMIT, -_LN_HSTOP_LIMIT)
    grad = np.zeros((mu.size, len(names)))
    if not np.any(inside):
        return lnH, grad, 0
    m = mu[inside]
    a = np.asarray(rheology.source(m), dtype=float) / (A * A)
    da = rheology.source_gradient(m, names) / (A * A)
    if "A" in names:
        da[:, list(names).index("A")] -= 2 * a / A  # a = k I_loc / A^2
    if {surface.ell, base.ell} <= {0.0, math.inf}:
        lam_c = (0.5 * math.pi) ** 2 if NEUMANN in (surface, base) else math.pi**2
        H = np.sqrt(lam_c / a)
        dlnH_da = -0.5 / a
    else:
        # closed form and its exact derivative (a differenced lambda_1'(H) of eigen-solves lost
        # every digit once ell >> H_stop, which froze the fit at its start)
        H, dlnH_dlna = static_hstop_values(a, surface, base)
        dlnH_da = dlnH_dlna / a
    lnH[inside] = np.log(H)
    grad[inside] = dlnH_da[:, None] * da
    return lnH, grad, 0


def _rheology_name(rheology: str) -> str:
    if rheology not in RHEOLOGY_NAMES:
        raise ValueError(f"rheology = {rheology!r} is not one of {', '.join(RHEOLOGY_NAMES)}")
    return rheology


# -- the result ---------------------------------------------------------------------
@dataclass(frozen=True, repr=False, eq=False)
class CalibrationResult(Result):
    """A least-squares fit of NGF parameters to H_stop(theta) data.

    Attributes
    ----------
    parameters, standard_errors : dict
        Fitted values and their standard errors, keyed by name (``A``,
        ``mu_s``, ``mu2``).
    covariance : ndarray
        ``s^2 (J^T J)^{-1}`` in the order of ``fitted``.
    fitted : tuple of str
    material : Material
        The starting material with the fitted values substituted.
    rheology, surface, base, space : str
    data : HstopData
    residuals : ndarray
        Model minus data: degrees (``space="theta"``) or ``ln H`` (``space="H"``).
    residual_std : float
        ``s`` = sqrt(sum r^2 / dof), same units as ``residuals`` (with per-point sigma: of
        ``r_i/sigma_i``, dimensionless).
    dof : int
        ``n - p``.
    sigma : float or None
        Known measurement error, if given (then used instead of ``s``).
    success : bool
        The optimiser converged *and* the fit is sensible (module docstring,
        "What success means").
    message : str
        The optimiser's message, followed by why the fit is not sensible when it is not.
    nfev : int
    at_bound : tuple of str
        Parameters that ended on a bound (their standard errors are not meaningful).
    N : int
        Resolution behind lambda_1: 0, no discretisation (Eq. 11, or the static layer's
        scalar equation for Robin BCs); kept for the common report.
    error_estimate : float
        Relative error bound of the model evaluations (0 for Eq. 11; for Robin BCs the
        rounding of lambda_1(H), or of H_stop(a) in H-space, 4 eps).
    start : dict
        Starting values of the fitted parameters.
    point_sigma : ndarray or None
        The per-point measurement errors, when given (``sigma`` is then 1).
    bcs : (RobinBC, RobinBC)
        The surface and base conditions used.
    fitted_rheology : Rheology
        The rheology with the fitted values (``rheology`` names it, ``material`` is its material).
    version : str
    """

    report_defaults = {"N": 0, "error_estimate": 0.0}

    parameters: dict[str, float]
    standard_errors: dict[str, float]
    covariance: np.ndarray
    fitted: tuple[str, ...]
    material: Material
    rheology: str
    surface: str
    base: str
    space: str
    data: HstopData
    residuals: np.ndarray
    residual_std: float
    dof: int
    sigma: float | None
    success: bool
    nfev: int
    at_bound: tuple[str, ...] = ()

    start: dict[str, float] = field(default_factory=dict)
    bcs: tuple[RobinBC, RobinBC] = (NEUMANN, DIRICHLET)
    fitted_rheology: Rheology | None = None
    version: str = __version__
    point_sigma: np.ndarray | None = None

    def _derive_report(self) -> dict[str, Any]:
        return {"converged": self.success}  # the optimiser converged and the fit is sensible

    @property
    def correlation(self) -> np.ndarray:
        se = np.sqrt(np.diag(self.covariance))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.covariance / np.outer(se, se)
        return np.where(np.isfinite(c), c, 0.0)

    def _model_rheology(self) -> Rheology:
        """The fitted rheology (built again from ``rheology`` and ``material`` if not stored)."""
        return self.fitted_rheology if self.fitted_rheology is not None else make_rheology(self.rheology, self.material)

    def theta_stop(self, H_over_d: Any) -> float | np.ndarray:
        """The fitted model's theta_stop(H) in degrees."""
        out = theta_stop_of(self._model_rheology(), H_over_d, surface=self.bcs[0], base=self.bcs[1])
        return float(out[0]) if np.ndim(H_over_d) == 0 else out

    def hstop(self, theta_deg: Any) -> float | np.ndarray:
        """The fitted model's H_stop(theta)/d (inf at/below theta_1, 0 at/above theta_2)."""
        th = check.real_array("theta_deg", theta_deg)
        flat = np.atleast_1d(th).astype(float).ravel()
        rh = self._model_rheology()
        # the one angle rule (Rheology.flow_masks): a few ulps above theta_1 is theta_1
        static, runaway = rh.flow_masks(np.tan(np.radians(flat)))
        out = np.where(static, np.inf, 0.0)
        inside = ~(static | runaway)
        if np.any(inside):
            lnH, _, _ = _hstop_model(flat[inside], rh, (), *self.bcs)
            out[inside] = np.exp(lnH)
        return float(out[0]) if th.ndim == 0 else out.reshape(th.shape)

    def summary(self) -> str:
        """A few lines: the fitted parameters with standard errors and the fit quality."""
        unit = "deg" if self.space == "theta" else "(relative, ln H)"
        if self.point_sigma is not None:
            unit = "(in units of each point's sigma)"
        rows = [f"calibration of {', '.join(self.fitted)} ({self.rheology} rheology, BCs {self.surface}/"
                f"{self.base}) to {len(self.data)} points of {self.data.source}, residuals in "
                f"{'theta at given H' if self.space == 'theta' else 'ln H at given theta'}"]
        for k in self.fitted:
            flag = "  (at a bound)" if k in self.at_bound else ""
            rows.append(f"  {k:5s} = {self.parameters[k]:.6g} +- {self.standard_errors[k]:.2g}{flag}")
        rows.append(f"  residual std = {self.residual_std:.3g} {unit}, dof = {self.dof}")
        return "\n".join(rows)

    def record_parts(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
        """(parameters, scalars, columns) for :mod:`ngf_spectral.io.export`: one row per data point."""
        m = self.material
        params = {"fitted": list(self.fitted), "rheology": self.rheology, "surface": self.surface,
                  "base": self.base, "space": self.space, "data_source": self.data.source, "sigma": self.sigma,
                  **{f"start_{k}": v for k, v in self.start.items()},
                  "mu_s_used": m.mu_s, "mu2_used": m.mu2, "A_used": m.A}
        scalars: dict[str, Any] = {}
        for k in self.fitted:
            scalars[k] = self.parameters[k]
            scalars[f"{k}_se"] = self.standard_errors[k]
        scalars.update(residual_std=self.residual_std, dof=self.dof, n_points=len(self.data),
                       success=self.success, message=self.message, nfev=self.nfev, at_bound=list(self.at_bound),
                       N=self.N, error_estimate=self.error_estimate,
                       covariance=self.covariance.tolist(), correlation=self.correlation.tolist())
        th, hs = self.data.theta_deg, self.data.hstop_over_d
        cols = {"line": self.data.lines, "theta_deg": th, "hstop_over_d": hs,
                "theta_fit_deg": np.asarray(self.theta_stop(hs), dtype=float),
                "hstop_fit_over_d": np.asarray(self.hstop(th), dtype=float), "residual": self.residuals}
        if self.point_sigma is not None:  # the weights of the fit, beside the residuals they weight
            cols["point_sigma"] = self.point_sigma
        return params, scalars, cols


# -- the fit ----------------------------------------------------------------------------
def calibrate(
    data: HstopData | Mapping[str, Sequence[float]] | str | os.PathLike[str],
    *,
    fit: Sequence[str] = ("A",),
    material: Material = GLASS_BEADS,
    rheology: str | Rheology = "jop",
    surface: str | RobinBC = "neumann",
    base: str | RobinBC = "dirichlet",
    space: str = "theta",
    sigma: float | Sequence[float] | np.ndarray | None = None,
) -> CalibrationResult:
    """Least-squares fit of ``fit`` (a subset of A, mu_s, mu2) to H_stop(theta) data.

    Parameters
    ----------
    data : HstopData, table, pair of arrays, or a CSV path
        A table is a mapping or a pandas DataFrame (duck-typed, pandas is not needed) with
        columns ``theta_deg`` (or ``theta``) and ``hstop_over_d`` (or ``H``); a pair is
        ``(theta_deg, hstop_over_d)``.
    fit : sequence of {"A", "mu_s", "mu2"}
        Parameters to fit; the others stay at ``material``'s values (which
        also give the starting point).
    material : Material
        Starting values and fixed parameters (default glass beads).
    rheology : {"jop", "consistent", "linear"} or Rheology
        ``consistent`` has the same H_stop as ``jop``; ``linear`` has no mu2.
        A :class:`Rheology` object (any subclass, a user's too) carries its
        material (``material`` must then be left at its default or equal it)
        and can fit its own parameters by name (``fit=("c", "n")``, from
        :meth:`Rheology.parameters`) as well as the material's.  Every rheology
        goes the same way: the model is its own source ``k I_loc``, the source's
        inverse and their derivatives (:meth:`Rheology.source_inverse`,
        :meth:`Rheology.source_gradient`, :meth:`Rheology.source_inverse_gradient`:
        closed forms for the built-in rheologies, differences and bisection by default).
    surface, base : str or RobinBC
        Fluidity BCs (default the paper's); Robin BCs use the static layer's scalar equation.
    space : {"theta", "H"}
        Residuals ``theta_stop(H_i) - theta_i`` (default; see the module
        docstring for why) or ``ln H_stop(theta_i) - ln H_i``.
    sigma : float or array_like, optional
        Known measurement error (degrees, or relative for ``space="H"``), in
        ``SIGMA_RANGE = [1e-100, 1e100]``; default: estimated from the residuals.  One value
        per point (like ``scipy.optimize.curve_fit``'s ``sigma`` with ``absolute_sigma=True``)
        weights each residual by ``1/sigma_i``; the result's ``sigma`` is then 1 (the fit's
        units), ``residual_std`` is in units of sigma, ``point_sigma`` holds the values.
        Default: the data's own per-point sigma (``HstopData.sigma``, e.g. a CSV column read by
        :func:`read_hstop_csv`'s ``sigma_column``), else estimated from the residuals.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ValueError (DataError for the data)
        Bad data, unknown parameter names, fewer than ``p + 1`` points (``p``
        fitted parameters; ``p`` with a known ``sigma``), a parameter the data
        cannot constrain (one that does not enter the rheology's source, e.g.
        mu2 of the linear rheology; Neumann at both ends; all points at one H),
        or -- in H-space -- a fixed mu_s or mu2 that puts a data angle outside
        (theta_1, theta_2).
    ConvergenceError
        The optimiser failed (diagnostics: best parameters, message, cost).

    Notes
    -----
    The steps: the problem is validated (:func:`_fit_setup`), the model set up
    (:class:`_Model`: ``lambda_1`` at the data once), the parameters mapped to
    bounded internal variables (:func:`_parametrisation`), the least squares
    solved with the analytic Jacobian, and the optimum judged and reported
    (:func:`_fit_result`).
    """
    fs = _fit_setup(data, fit, material, rheology, surface, base, space, sigma)
    model = _Model(fs)
    to_p, jac_q, q0, lb, ub = _parametrisation(fs.names, fs.start, fs.data, fs.space, fs.rheology)

    def fun(q: np.ndarray) -> np.ndarray:
        return model(to_p(q))[0]

    def jac(q: np.ndarray) -> np.ndarray:
        return jac_q(model(to_p(q))[1], q)

    with np.errstate(all="ignore"):
        res = least_squares(fun, _interior(q0, lb, ub), jac=jac, bounds=(lb, ub), method="trf", x_scale="jac",
                            ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=500 * (len(fs.names) + 1))
    return _fit_result(fs, model, to_p, fun, res, lb, ub)


@dataclass(frozen=True)
class _FitSetup:
    """A validated calibration problem.

    ``start`` holds every fitted parameter's starting value and, for the bounds of
    :func:`_parametrisation`, ``A``, ``mu_s`` and ``mu2`` of the rheology's material.
    """

    data: HstopData
    rheology: Rheology
    names: list[str]
    space: str
    sigma: float | None
    surface: RobinBC
    base: RobinBC
    start: dict[str, float]
    weights: np.ndarray | None = None


def _fit_setup(data: Any, fit: Any, material: Any, rheology: Any, surface: str | RobinBC, base: str | RobinBC,
               space: str, sigma: Any) -> _FitSetup:
    """:func:`calibrate`'s arguments checked (the errors of its docstring) and resolved."""
    d = _as_data(data)
    if d.sigma is not None:
        if sigma is not None:
            raise ValueError(f"sigma = {check.show(sigma)} is given, and the data carry their own per-point "
                             "sigma: give one of them")
        sigma = d.sigma
    if isinstance(rheology, Rheology):
        rh = rheology_or_jop(material, rheology)
    else:
        name = _rheology_name(rheology)
        if not isinstance(material, Material):
            raise ValueError(f"material must be a Material, got {material!r}")
        rh = make_rheology(name, material)
    names = _fit_names(fit, rh)
    if space not in ("theta", "H"):
        raise ValueError(f"space = {space!r} is not one of theta, H")
    weights = None
    if sigma is not None and np.ndim(sigma) > 0:
        # per-point errors (like curve_fit's sigma, absolute): residuals weighted by 1/sigma_i, and
        # the fit judged in those units (sigma = 1)
        sv = check.real_array("sigma", sigma).ravel()
        if sv.size != len(d):
            raise ValueError(f"sigma has {sv.size} values, the data {len(d)} points: give one per point or one for all")
        for v in sv:
            check.in_range("sigma", float(v), *SIGMA_RANGE)
        weights, sigma = 1.0 / sv, 1.0
    sig = None if sigma is None else check.in_range("sigma", sigma, *SIGMA_RANGE)
    sb, bb = parse_bc(surface), parse_bc(base)
    if sb == NEUMANN and bb == NEUMANN:
        raise ValueError("surface = base = neumann: the static layer is neutral at every H (H_stop = 0 above "
                         "theta_1), so H_stop data cannot constrain the parameters")
    p = len(names)
    need = p if sig is not None else p + 1
    if len(d) < need:
        span = f" (lines {d.lines[0]}-{d.lines[-1]})" if d.lines[0] > 0 else ""
        raise DataError(f"{len(d)} data point(s){span}, need at least {need} to fit {p} parameter(s) "
                        f"({', '.join(names)}){'' if sig is not None else ' and estimate their standard errors'}",
                        source=d.source, line=int(d.lines[-1]) if d.lines[-1] > 0 else None)
    values = rh.parameter_values()
    start = {**{k: values[k] for k in FITTABLE}, **{k: values[k] for k in names}}
    logs = {k: start[k] for k in names if k not in FITTABLE}
    if any(v <= 0 for v in logs.values()):
        raise ValueError(f"every fitted parameter beyond {', '.join(FITTABLE)} must start positive "
                         f"(they are fitted in log): {logs}")
    if space == "H":
        _check_h_space(d, names, rh)
    return _FitSetup(d, rh, names, space, sig, sb, bb, start, weights)


class _Model:
    """The residuals of a calibration and their gradient in the fitted parameters (not in q).

    theta-space: ``theta_stop(H_i) - theta_i`` (:func:`_theta_model`, with ``lambda_1`` at
    the data's thicknesses computed once, here); H-space: ``ln H_stop(theta_i) - ln H_i``
    (:func:`_hstop_model`).  A parameter set that makes no valid rheology (outside the
    material's or the rheology's range) gets large constant residuals.
    """

    def __init__(self, fs: _FitSetup) -> None:
        self.fs = fs
        robin = not {fs.surface.ell, fs.base.ell} <= {0.0, math.inf}
        self.lam: np.ndarray | None = None
        if fs.space == "theta":
            self.lam, self.N, self.error_estimate = _lambda1(fs.data.hstop_over_d, fs.surface, fs.base)
        else:
            self.N, self.error_estimate = 0, HSTOP_RTOL * robin

    def rheology_at(self, pv: Mapping[str, float]) -> Rheology:
        return self.fs.rheology.with_parameters(**{k: pv[k] for k in self.fs.names})

    def __call__(self, pv: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        fs, d = self.fs, self.fs.data
        try:
            rh = self.rheology_at(pv)
        except ValueError:
            return np.full(len(d), 1e3), np.zeros((len(d), len(fs.names)))
        # the gradient goes out column-major: least_squares's column norms (x_scale="jac") and
        # the covariance's SVD round differently in the other order, and the fits of the
        # built-in rheologies are kept to the bit (they were column slices of one array)
        if self.lam is not None:
            th, g = _theta_model(self.lam, rh, fs.names)
            r = th - d.theta_deg
        else:
            lnH, g, n_used = _hstop_model(d.theta_deg, rh, fs.names, fs.surface, fs.base)
            self.N = max(self.N, n_used)
            r = lnH - np.log(d.hstop_over_d)
        if fs.weights is not None:  # per-point sigma: residuals in units of their sigma
            return r * fs.weights, np.asfortranarray(g * fs.weights[:, None])
        return r, np.asfortranarray(g)


def _fit_result(fs: _FitSetup, model: _Model, to_p: Callable[[np.ndarray], dict[str, float]],
                fun: Callable[[np.ndarray], np.ndarray], res: Any, lb: np.ndarray, ub: np.ndarray
                ) -> CalibrationResult:
    """The optimum judged (convergence, rank, bounds, the sensibility tests of the module
    docstring) and reported."""
    names, d, p = fs.names, fs.data, len(fs.names)
    pv = to_p(res.x)
    r, J = model(pv)
    if not (res.status > 0 and np.all(np.isfinite(r))):
        raise ConvergenceError(f"the least-squares fit did not converge: {res.message}",
                               best={k: pv[k] for k in names}, cost=float(res.cost), nfev=int(res.nfev),
                               suggestion="start closer (material=...), fit fewer parameters, or use space='theta'")
    cov, rank = _covariance(J, r, fs.sigma, len(d) - p)
    if rank < p:
        raise ValueError(f"the data cannot constrain all of {', '.join(names)} (J^T J has rank {rank} < {p}): "
                         "fit fewer parameters or add points at other thicknesses/angles")
    se = np.sqrt(np.diag(cov))
    at_bound = tuple(k for k, x, lo, hi in zip(names, res.x, lb, ub, strict=True)
                     if (math.isfinite(lo) and (x - lo) <= 1e-9 * max(1.0, abs(lo)))
                     or (math.isfinite(hi) and (hi - x) <= 1e-9 * max(1.0, abs(hi))))
    if at_bound:
        log.warning("calibration: %s ended on a bound; their standard errors are not meaningful", at_bound)
    fitted = model.rheology_at(pv)
    dof = len(d) - p
    s = math.sqrt(float(r @ r) / dof) if dof > 0 else 0.0
    free = [i for i, k in enumerate(names) if k not in at_bound]
    problems = _fit_problems(_difference_jacobian(fun, res.x, lb, ub, free), r, s, fs.sigma, dof, fs.space,
                             at_bound)
    unidentified = _unidentified(J, [pv[k] for k in names], names)
    if unidentified:
        problems.insert(0, unidentified)
    implausible = _implausible(pv)
    if implausible:
        problems.append(implausible)
    if fs.weights is not None:
        noise = float(np.max(1.0 / fs.weights)) if fs.space == "theta" else 0.0
    else:
        noise = (fs.sigma if fs.sigma is not None else s) if fs.space == "theta" else 0.0
    outside = _outside_range(d, model.rheology_at(pv), 3.0 * noise)
    if outside:
        problems.append(outside)
    message = str(res.message) if not problems else f"{res.message}; but the fit is not sensible: {'; '.join(problems)}"
    if problems:
        log.warning("calibration: %s", message)
    return CalibrationResult(
        parameters={k: float(pv[k]) for k in names}, standard_errors={k: float(v) for k, v in zip(names, se, strict=True)},
        covariance=cov, fitted=tuple(names), material=fitted.material, rheology=fitted.name, surface=fs.surface.name,
        base=fs.base.name, space=fs.space, data=d, residuals=r if fs.weights is None else r / fs.weights,
        residual_std=s, dof=dof, sigma=fs.sigma,
        success=bool(res.success) and not problems, message=message, nfev=int(res.nfev), at_bound=at_bound,
        N=int(model.N), error_estimate=float(model.error_estimate), start={k: fs.start[k] for k in names},
        bcs=(fs.surface, fs.base), fitted_rheology=fitted,
        point_sigma=None if fs.weights is None else 1.0 / fs.weights)


#: Condition number of the column-scaled Jacobian (in ln p) above which the data determine only
#: a combination of the fitted parameters: |correlation| within ~1e-12 of 1.
MAX_CONDITION = 1e6
#: The nonlocal amplitude of the paper's materials is of order one (glass beads 0.48); a fit far
#: outside this range says the fixed parameters (mu_s, the BCs, the rheology) do not describe the
#: material, whichever space the residuals are in.
PLAUSIBLE_A = (0.05, 5.0)


def _unidentified(J: np.ndarray, values: Sequence[float], names: Sequence[str]) -> str:
    """Why the fitted parameters are not all identifiable ('' if they are): the Jacobian in
    ``ln p`` with unit columns is near rank-deficient, and the combination the data do fix.

    For two parameters the data fix ``p1 p2^e`` (the invariant of the flat direction); for
    more, the flat direction ``d ln p`` is named.
    """
    if len(names) < 2:
        return ""
    Jl = J * np.asarray(values, dtype=float)[None, :]
    norms = np.linalg.norm(Jl, axis=0)
    if not np.all(np.isfinite(Jl)) or np.any(norms == 0):
        return ""
    _, sv, Vt = np.linalg.svd(Jl / norms, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if cond <= MAX_CONDITION:
        return ""
    flat = Vt[-1] / norms  # the direction in ln p along which the residuals do not change
    if len(names) == 2:
        # invariant e . ln p with e orthogonal to the flat direction, scaled to e_1 = 1
        e2 = -flat[0] / flat[1] if flat[1] != 0 else math.inf
        combo = f"{names[0]} * {names[1]}^({e2:.6g})"
        what = f"only the combination {combo} is determined"
    else:
        d = flat / np.max(np.abs(flat))
        what = "the data do not determine the direction d ln(" + ", ".join(names) + ") ~ (" + \
            ", ".join(f"{x:.3g}" for x in d) + ")"
    return (f"the parameters are not identifiable: {what} (condition number {cond:.2g} of the scaled Jacobian "
            f"> {MAX_CONDITION:g}); fix one of them")


def _implausible(pv: Mapping[str, float]) -> str:
    A = pv.get("A")
    if A is None or PLAUSIBLE_A[0] <= A <= PLAUSIBLE_A[1]:
        return ""
    return (f"A = {A:.3g} is outside the plausible range [{PLAUSIBLE_A[0]:g}, {PLAUSIBLE_A[1]:g}] of the nonlocal "
            "amplitude (glass beads 0.48): the fixed parameters (mu_s, mu2, the BCs or the rheology) probably do "
            "not describe this material")


def _outside_range(d: HstopData, rheology: Rheology, slack_deg: float) -> str:
    """A data angle outside the fitted law's flowing range (theta_1, theta_2) by more than
    ``slack_deg`` (three times the angles' noise): the material cannot describe it ('' if none).
    H-space refuses such data before the fit (:func:`_check_h_space`); in theta-space the
    residual is defined, so the fit is flagged instead -- the same rule, less the noise."""
    t1, t2 = (math.degrees(math.atan(v)) if math.isfinite(v) else 90.0 for v in (rheology.mu_min, rheology.mu_max))
    bad = (d.theta_deg <= t1 - slack_deg) | (d.theta_deg >= t2 + slack_deg)
    if not np.any(bad):
        return ""
    i = int(np.flatnonzero(bad)[0])
    return (f"theta_deg = {float(d.theta_deg[i])!r} (point {i + 1}) is outside the fitted flowing range "
            f"({t1:.6g}, {t2:.6g}) deg, where no H_stop exists: the material cannot describe it")


def _difference_jacobian(fun: Any, q: np.ndarray, lb: np.ndarray, ub: np.ndarray, free: list[int]) -> np.ndarray:
    """Columns ``free`` of the residuals' Jacobian in q by differences (central where the bounds allow).

    Independent of the analytic Jacobian the optimiser used, so a wrong
    derivative cannot certify its own stopping point.
    """
    r0 = fun(q)
    cols = []
    for j in free:
        h = 1e-6 * max(abs(q[j]), 1e-3)
        up, dn = q.copy(), q.copy()
        up[j] += h
        dn[j] -= h
        if up[j] < ub[j] and dn[j] > lb[j]:
            cols.append((fun(up) - fun(dn)) / (2 * h))
        elif up[j] < ub[j]:
            cols.append((fun(up) - r0) / h)
        else:
            cols.append((r0 - fun(dn)) / h)
    return np.array(cols).T.reshape(r0.size, len(free))


def _fit_problems(J: np.ndarray, r: np.ndarray, s: float, sigma: float | None, dof: int, space: str,
                  at_bound: tuple[str, ...]) -> list[str]:
    """Why a converged fit is not sensible (empty list: it is); see the module docstring.

    ``J``: difference Jacobian of the free parameters (:func:`_difference_jacobian`).
    """
    out = []
    rn = float(np.linalg.norm(r))
    # residuals at round-off (exact data) have no direction to test
    if rn > 1e-9 * math.sqrt(r.size) and J.size:
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.abs(J.T @ r) / (np.linalg.norm(J, axis=0) * rn)
        # a column of zeros (residuals that do not depend on a parameter) counts as a failure
        worst = float(np.max(np.where(np.isfinite(cos), cos, np.inf)))
        if worst > _OPTIMALITY_COS:
            out.append(f"the residual is not orthogonal to the Jacobian (|cos| = {worst:.2g} > {_OPTIMALITY_COS:g}): "
                       "the optimiser stopped away from an optimum")
    if at_bound:
        out.append(f"{', '.join(at_bound)} ended on a bound")
    unit = "deg" if space == "theta" else "in ln H"
    if sigma is not None and dof > 0:
        limit = float(chi2.ppf(0.999, dof)) / dof
        red = (s / sigma) ** 2
        if red > limit:
            out.append(f"reduced chi^2 = {red:.3g} exceeds its 99.9% quantile {limit:.3g} for sigma = {sigma:g}")
    elif s > MAX_RESIDUAL_STD[space]:
        out.append(f"residual std {s:.3g} {unit} exceeds {MAX_RESIDUAL_STD[space]:.3g}: the model does not "
                   "describe the data (check the BCs and the rheology)")
    return out


#: Column names :func:`calibrate` accepts for a table (a pandas DataFrame or any mapping).
_THETA_COLUMNS = ("theta_deg", "theta")
_H_COLUMNS = ("hstop_over_d", "H", "hstop", "H_over_d")


def _column(data: Any, names: Sequence[str]) -> Any:
    keys = list(data.columns) if hasattr(data, "columns") else list(data.keys())
    for n in names:
        if n in keys:
            col = data[n]
            return col.to_numpy() if hasattr(col, "to_numpy") else col
    raise DataError(f"data lacks a column {' or '.join(names)} (it has {', '.join(map(str, keys))})")


def _as_data(data: Any) -> HstopData:
    """Data as :class:`HstopData`: itself, a CSV path, a table with columns theta/H (a mapping, or
    duck-typed: anything with ``.columns`` and ``[name]``, e.g. a pandas DataFrame -- pandas is
    not imported), or a pair ``(theta_deg, hstop_over_d)`` of arrays."""
    if isinstance(data, HstopData):
        return data
    if isinstance(data, str | os.PathLike):
        return read_hstop_csv(data)
    if isinstance(data, Mapping) or (hasattr(data, "columns") and hasattr(data, "__getitem__")):
        return hstop_data(_column(data, _THETA_COLUMNS), _column(data, _H_COLUMNS),
                          source="<table>" if not isinstance(data, Mapping) else "<arrays>")
    if isinstance(data, tuple | list) and len(data) == 2:
        return hstop_data(data[0], data[1])
    raise ValueError(f"data must be HstopData, a table with columns {' or '.join(_THETA_COLUMNS)} and "
                     f"{' or '.join(_H_COLUMNS)} (a mapping or a DataFrame), a pair (theta_deg, hstop_over_d) "
                     f"of arrays, or a CSV path; got {check.show(data)}")


def _fit_names(fit: Any, rheology: Rheology) -> list[str]:
    """The parameters to fit, checked: known to the rheology, each once, each entering its
    H_stop; ``A, mu_s, mu2`` first (in that order), then the others as given."""
    if isinstance(fit, str):
        fit = [fit]
    try:
        names = list(fit)
    except TypeError:
        raise ValueError(f"fit must be a sequence of parameter names from {', '.join(FITTABLE)}, got {fit!r}") from None
    if not names:
        raise ValueError(f"fit is empty: name at least one of {', '.join(FITTABLE)}")
    known = rheology.parameter_values()
    bad = [n for n in names if not isinstance(n, str) or n not in known]
    if bad:
        raise ValueError(f"fit = {bad[0]!r}: {bad[0]} is not a parameter of the {rheology.name} rheology (own: "
                         f"{', '.join(rheology.parameters()) or 'none'}; material: "
                         f"{', '.join(f.name for f in dataclasses.fields(Material))})")
    if len(set(names)) != len(names):
        raise ValueError(f"fit = {names!r} names a parameter twice")
    # A enters through the diffusion (A^2 lambda_1) whatever the source; any other parameter
    # must move the source itself, probed inside the flowing range
    lo = rheology.mu_min
    hi = rheology.mu_max if math.isfinite(rheology.mu_max) else lo + 1.0
    probe = np.array([lo + 0.5 * (hi - lo)])
    for k in names:
        if k != "A" and not np.any(rheology.source_gradient(probe, [k])):
            raise ValueError(f"{k} does not enter H_stop of the {rheology.name} rheology and cannot be fitted")
    return [n for n in FITTABLE if n in names] + [n for n in names if n not in FITTABLE]


def _check_h_space(d: HstopData, names: list[str], rheology: Rheology) -> None:
    """In H-space every data angle must lie in (theta_1, theta_2) of the fixed parameters."""
    mu = np.tan(np.radians(d.theta_deg))
    mu_min, mu_max = rheology.mu_min, rheology.mu_max
    if "mu_s" not in names:
        i = int(np.argmin(mu))
        if mu[i] <= mu_min:
            raise DataError(f"theta_deg = {float(d.theta_deg[i])!r} is at or below theta_1 = "
                            f"{math.degrees(math.atan(mu_min)):.6g} of the fixed mu_s: H_stop is infinite "
                            "there; fit mu_s or use space='theta'", source=d.source,
                            line=int(d.lines[i]) if d.lines[i] else None)
    if "mu2" not in names and math.isfinite(mu_max):
        i = int(np.argmax(mu))
        if mu[i] >= mu_max:
            raise DataError(f"theta_deg = {float(d.theta_deg[i])!r} is at or above theta_2 = "
                            f"{math.degrees(math.atan(mu_max)):.6g} of the fixed mu2: H_stop is 0 there; "
                            "fit mu2 or use space='theta'", source=d.source,
                            line=int(d.lines[i]) if d.lines[i] else None)


def _parametrisation(names: list[str], start: dict[str, float], d: HstopData, space: str, rheology: Rheology):
    """Internal variables q with box bounds, their map to the parameters, and the Jacobian chain rule.

    theta-space: ``(A, mu_s, dmu = mu2 - mu_s)`` (when mu2 is fitted), all > 0,
    which keeps mu_s < mu2 with box bounds only.  H-space: ``(A, mu_s, mu2)``
    with ``mu_s < tan theta_min`` and (with an upper friction limit) ``mu2 > tan theta_max``.
    Any other parameter (a rheology's own, or another material field) is fitted
    in log, unbounded: ``q = ln p``.
    """
    tiny = 1e-12
    mu = np.tan(np.radians(d.theta_deg))
    lb: list[float] = []
    ub: list[float] = []
    q0: list[float] = []

    def add(lo: float, hi: float, start_value: float) -> None:
        lb.append(lo)
        ub.append(hi)
        q0.append(start_value)

    for k in names:
        if k == "A":
            add(tiny, np.inf, start["A"])
        elif k == "mu_s":
            hi = start["mu2"] if "mu2" not in names else np.inf
            if space == "H":
                hi = min(hi, float(mu.min()) * (1 - 1e-12))
            add(tiny, hi * (1 - 1e-12) if math.isfinite(hi) else hi, start["mu_s"])
        elif k == "mu2":
            if space == "theta":
                add(tiny, np.inf, max(start["mu2"] - start["mu_s"], 1e-3))
            else:
                lo = float(mu.max()) * (1 + 1e-12) if math.isfinite(rheology.mu_max) else tiny
                lo = max(lo, start["mu_s"] * (1 + 1e-12)) if "mu_s" not in names else lo
                add(lo, np.inf, start["mu2"])
        else:
            add(-np.inf, np.inf, math.log(start[k]))
    dmu_form = space == "theta" and "mu2" in names
    idx = {k: i for i, k in enumerate(names)}
    logs = [(k, i) for k, i in idx.items() if k not in FITTABLE]

    def to_p(q: np.ndarray) -> dict[str, float]:
        pv = dict(start)
        for k, i in idx.items():
            pv[k] = float(q[i])
        for k, i in logs:
            pv[k] = math.exp(float(q[i]))
        if dmu_form:
            pv["mu2"] = pv["mu_s"] + float(q[idx["mu2"]])
        return pv

    def jac_q(Jp: np.ndarray, q: np.ndarray) -> np.ndarray:
        if not dmu_form and not logs:
            return Jp
        Jq = Jp.copy()
        if dmu_form and "mu_s" in idx:  # d/dmu_s at fixed dmu = d/dmu_s + d/dmu2
            Jq[:, idx["mu_s"]] = Jp[:, idx["mu_s"]] + Jp[:, idx["mu2"]]
        for _, i in logs:  # d/d ln p = p d/dp
            Jq[:, i] = Jp[:, i] * math.exp(float(q[i]))
        return Jq

    return to_p, jac_q, np.array(q0, dtype=float), np.array(lb, dtype=float), np.array(ub, dtype=float)


def _interior(q0: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """``q0`` moved strictly inside the bounds (least_squares needs a feasible start)."""
    q = q0.copy()
    for i in range(q.size):
        lo, hi = lb[i], ub[i]
        width = hi - lo if math.isfinite(hi) else max(abs(lo), 1.0)
        if not lo < q[i] < hi:
            q[i] = lo + 0.5 * width if math.isfinite(hi) else lo + width
    return q


def _covariance(J: np.ndarray, r: np.ndarray, sigma: float | None, dof: int) -> tuple[np.ndarray, int]:
    """``s^2 (J^T J)^{-1}`` by the SVD of J, and the numerical rank of J."""
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    if sv.size == 0 or not np.all(np.isfinite(sv)) or sv[0] == 0:
        return np.zeros((J.shape[1], J.shape[1])), 0
    rank = int(np.sum(sv > sv[0] * max(J.shape) * np.finfo(float).eps * 1e3))
    s2 = sigma**2 if sigma is not None else float(r @ r) / max(dof, 1)
    inv = (Vt.T / sv**2) @ Vt
    return s2 * inv, rank


# -- the fit plot -----------------------------------------------------------------------
