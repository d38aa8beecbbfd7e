"""Input validation shared by every public entry point.

Each helper raises ``ValueError`` whose message names the parameter, the
offending value and the valid range, so that a user never has to guess.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from typing import Any

import numpy as np

#: Thicknesses accepted by the incline solvers, in grain diameters.
H_OVER_D_RANGE: tuple[float, float] = (1e-6, 1e9)
#: Largest surface pressure regularisation z_top/d (the paper's is 1/2).
Z_TOP_MAX: float = 1e3
#: Largest H/H_stop of a steady solve, the range the solvers are tested over.  The
#: base boundary layer has width ~H_stop and the a-priori mesh is graded to it from
#: R: at R = 1e5 a solve takes well under a second (N = 238) and the flowing-state
#: spectrum ~2 s (N = 357), measured on 2 shared cores.  (Eq. 18 at R = 1e7 also
#: solved in 0.05 s, within 1e-9 of the tall-layer expansion; the limit is kept.)
R_MAX: float = 1e5
#: Froude slopes beta accepted (Eqs. 13, 15, 18).  Fr is proportional to beta
#: exactly (the solvers work at unit scale and rescale), so only the results
#: themselves (~ beta x O(10) for the tall-layer coefficients) must stay
#: normal doubles.
BETA_RANGE: tuple[float, float] = (1e-300, 1e300)


def show(value: Any) -> str:
    """A value as a user would write it: ``0.999``, not ``np.float64(0.999)``; long reprs cut."""
    if isinstance(value, np.number):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    text = " ".join(repr(value).split())  # one line: an array's repr spans several
    return text if len(text) <= 60 else text[:57] + "..."


def _refused(name: str, value: Any, what: str = "a real number") -> ValueError:
    return ValueError(f"{name} must be {what}, got {show(value)}")


def scalar_of(value: Any) -> Any:
    """The one rule for 0-d arrays: ``np.array(24.0)`` is the scalar it holds (its numpy
    scalar, so that the type checks that follow see its dtype); anything else unchanged.
    A masked 0-d array is left as it is (and refused as an array by the checks)."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and not isinstance(value, np.ma.MaskedArray):
        return value[()]
    return value


def real_number(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise a ValueError naming ``name``.

    Accepts Python and NumPy reals (numpy scalars and 0-d arrays too, :func:`scalar_of`); refuses bools,
    durations (``np.timedelta64``), complex numbers and integers too large for
    a float (``10**400``) with a one-line message instead of a numpy error.
    """
    if type(value) is float and math.isfinite(value):
        return value  # the common case in one step: a sweep builds ~5 problems per point (issue 23)
    given, value = value, scalar_of(value)
    if isinstance(value, bool | np.bool_ | np.timedelta64 | np.datetime64) or not isinstance(
            value, numbers.Real | np.floating | np.integer):
        raise _refused(name, given)
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"{name} = {show(value)} is outside the range of a double-precision number") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {show(value)}")
    return out


def real_array(name: str, value: Any, *, allow_inf: bool = False) -> np.ndarray:
    """``value`` as a float array of finite reals (``allow_inf``: or +-inf), or a ValueError naming ``name``.

    Strings, bytes and byte buffers (numpy would read ``bytearray(b"24")`` as
    the numbers 50 and 52), None, bools, complex numbers, durations, masked
    arrays (the mask would be ignored) and other non-numeric objects are
    rejected; huge Python ints (``10**400``) are refused, not overflowed.
    """
    if type(value) is float and (math.isfinite(value) or (allow_inf and not math.isnan(value))):
        return np.array(value)  # the common case in one step: a rheology checks its mu several times a solve
    if isinstance(value, str | bytes | bytearray | memoryview | bool | np.bool_) or value is None:
        raise _refused(name, value, "a real number or an array of them")
    if isinstance(value, np.ma.MaskedArray):
        raise ValueError(f"{name} must be a plain array: a masked array's mask would be ignored "
                         "(pass value.compressed() or value.filled(...))")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise _refused(name, value, "a real number or an array of them") from None
    if arr.dtype.kind == "O":
        try:
            arr = np.asarray([real_number(name, v) for v in arr.ravel()], dtype=float).reshape(arr.shape)
        except ValueError:
            raise _refused(name, value, "a real number or an array of them") from None
    if arr.dtype.kind not in "iuf":
        raise _refused(name, value, "a real number or an array of them")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)) and not (allow_inf and not np.any(np.isnan(arr))):
        bad = float(arr[~np.isfinite(arr)].ravel()[0])
        raise ValueError(f"{name} must be finite, got {bad!r}")
    return arr


def in_range(
    name: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as a float inside the interval, else raise ValueError.

    ``lo_open``/``hi_open`` exclude the corresponding end point.
    """
    x = real_number(name, value)
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise ValueError(f"{name} = {x!r} is outside the valid range {left}{lo:g}, {hi:g}{right}")
    return x


def positive(name: str, value: Any) -> float:
    """Finite and strictly positive."""
    return in_range(name, value, 0.0, math.inf, lo_open=True, hi_open=True)


def nonnegative(name: str, value: Any) -> float:
    """Finite and >= 0."""
    return in_range(name, value, 0.0, math.inf, hi_open=True)


#: Below this angle (degrees) an input is almost certainly in radians by mistake: nothing of
#: interest happens there (theta_1 is about 21 deg for glass beads), and 0.4189 (24 deg in
#: radians) silently gives H_stop = inf.  One rule for the Python API and the CLI.
RADIANS_SUSPECT_DEG = 2.0


def angle_deg(name: str, value: Any) -> float:
    """An inclination in degrees, strictly inside (0, 90); below 2 deg an AngleUnitWarning
    with the conversion (radians passed as degrees)."""
    theta = in_range(name, value, 0.0, 90.0, lo_open=True, hi_open=True)
    if theta < RADIANS_SUSPECT_DEG:
        import warnings

        from ngf_spectral.errors import AngleUnitWarning

        warnings.warn(f"{name} = {theta:g} is below {RADIANS_SUSPECT_DEG:g} deg: angles are in degrees; if "
                      f"{theta:g} is in radians, that is {math.degrees(theta):.6g} deg", AngleUnitWarning,
                      stacklevel=user_stacklevel())
    return theta


_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def user_stacklevel() -> int:
    """The ``stacklevel`` for a warning raised by this function's caller that names the first
    line outside the package: the user's, however deep in the toolkit the check ran (a fixed
    level named a line of spec.py or incline.py when the check sat one call further down)."""
    frame = sys._getframe(1)  # the caller, the one that calls warnings.warn: stacklevel 1
    level = 1
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    return level


def froude_slope(name: str, value: Any) -> float:
    """A Froude slope beta in :data:`BETA_RANGE`."""
    return in_range(name, value, *BETA_RANGE)


def tolerance(name: str, value: Any) -> float:
    """A relative tolerance in [1e-14, 1e-2]."""
    return in_range(name, value, 1e-14, 1e-2)


def integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer in [lo, hi] (bools rejected; a 0-d integer array is its integer, :func:`scalar_of`)."""
    value = scalar_of(value)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral | np.integer):
        raise _refused(name, value, "an integer")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        top = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} = {v} is outside the valid range [{lo}, {top}]")
    return v
