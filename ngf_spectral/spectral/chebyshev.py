"""Chebyshev spectral primitives: points, weights, matrices, transforms, chopping.

This is the single place in the toolkit where Chebyshev machinery lives; every
other module builds on these functions and nothing re-implements them.

Conventions
-----------
* Grids are returned in **increasing** order.  The ``n + 1`` second-kind
  (Chebyshev--Gauss--Lobatto) points on ``[a, b]`` are ``x_0 = a < ... < x_n = b``,
  i.e. the images of ``-cos(pi j / n)``.
* A "value vector" of resolution ``n`` holds ``f(x_j)`` at those points, in that
  order; a "coefficient vector" holds ``c_0 .. c_n`` of ``sum c_k T_k(t)`` in
  the reference variable ``t = (2 x - a - b) / (b - a)`` on ``[-1, 1]``.
* Array functions that take several functions at once store them as the
  **columns** of a 2-D array (axis 0 is the grid / coefficient index).

References
----------
* L. N. Trefethen, *Approximation Theory and Approximation Practice* (SIAM 2013).
* J.-P. Berrut and L. N. Trefethen, "Barycentric Lagrange interpolation",
  SIAM Review 46, 501 (2004).
* R. Baltensperger and M. R. Trummer, "Spectral differencing with a twist",
  SIAM J. Sci. Comput. 24, 1465 (2003).
* J. A. C. Weideman and S. C. Reddy, "A MATLAB differentiation matrix suite",
  ACM TOMS 26, 465 (2000) (the Welfert recursion for higher derivatives).
* J. L. Aurentz and L. N. Trefethen, "Chopping a Chebyshev series", ACM TOMS
  43, 33 (2017), arXiv:1512.01803.
* T. A. Driscoll and N. Hale, "Rectangular spectral collocation", IMA J.
  Numer. Anal. 36, 108 (2016).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import scipy.fft

from ngf_spectral import validation as check

__all__ = [
    "DEFAULT_TOL",
    "cheb_points",
    "cheb_points_first_kind",
    "barycentric_weights",
    "diff_matrix",
    "diff_matrices",
    "clenshaw_curtis_weights",
    "integration_matrix",
    "vals2coeffs",
    "coeffs2vals",
    "bary_interp",
    "interp_matrix",
    "barycentric_matrix",
    "cheb_eval",
    "chebyshev_tail",
    "standard_chop",
    "is_happy",
    "piecewise_resolution",
    "RESOLUTION_FLOOR",
]

#: Default relative tolerance of :func:`standard_chop` / :func:`is_happy`
#: (machine epsilon, ~2.22e-16, as in Chebfun).
DEFAULT_TOL: float = float(np.finfo(float).eps)

# Accepted range of chopping tolerances: below 1e-16 no double-precision series
# can ever satisfy it, above 1e-1 "happy" would mean almost nothing.
_TOL_MIN = 1e-16
_TOL_MAX = 1e-1

# standardChop never chops a series shorter than this (Aurentz & Trefethen 2017).
_MIN_CHOP_LENGTH = 17


# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------
def _resolution(name: str, value: object) -> int:
    """An integer resolution >= 1."""
    return check.integer(name, value, 1)


def _interval(a: object, b: object) -> tuple[float, float]:
    """Finite end points with a < b."""
    lo = check.real_number("a", a)
    hi = check.real_number("b", b)
    if not lo < hi:
        raise ValueError(f"a = {lo!r} must be < b = {hi!r} (valid range: a < b, both finite)")
    return lo, hi


def _tol(value: object) -> float:
    return check.in_range("tol", value, _TOL_MIN, _TOL_MAX)


def _columns(name: str, values: npt.ArrayLike, min_len: int = 1) -> np.ndarray:
    """A 1-D or 2-D array with at least ``min_len`` entries along axis 0."""
    arr = np.asarray(values)
    if arr.ndim not in (1, 2):
        raise ValueError(f"{name} must be a 1-D or 2-D array, got shape {arr.shape}")
    if arr.shape[0] < min_len:
        raise ValueError(
            f"{name} must have at least {min_len} entries along axis 0, got {arr.shape[0]}"
        )
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_):
        raise ValueError(f"{name} must be numeric, got dtype {arr.dtype}")
    return arr


def _eval_points(x_eval: npt.ArrayLike) -> np.ndarray:
    x = np.asarray(x_eval, dtype=float)
    if not np.all(np.isfinite(x)):
        raise ValueError("x_eval must contain only finite numbers")
    return x


def _to_reference(x: np.ndarray, a: float, b: float) -> np.ndarray:
    """Affine map [a, b] -> [-1, 1]."""
    return (2.0 * x - (a + b)) / (b - a)


def _from_reference(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """Affine map [-1, 1] -> [a, b]."""
    return 0.5 * (a + b) + 0.5 * (b - a) * t


# ---------------------------------------------------------------------------
# points and weights
# ---------------------------------------------------------------------------
def cheb_points(n: int, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """Chebyshev--Gauss--Lobatto (second-kind) points on ``[a, b]``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``; ``n + 1`` points are returned.
    a, b : float
        Interval end points, ``a < b``.

    Returns
    -------
    numpy.ndarray
        Shape ``(n + 1,)``, increasing: the images of ``-cos(pi j / n)``, with
        ``x[0] == a`` and ``x[n] == b`` exactly.

    Notes
    -----
    ``-cos(pi j / n)`` is evaluated as ``sin(pi (2 j - n) / (2 n))``: the sine
    argument is exactly antisymmetric in ``j -> n - j``, so the reference points
    are exactly symmetric about 0 (and the middle point, for even ``n``, is 0).
    """
    n = _resolution("n", n)
    a, b = _interval(a, b)
    j = np.arange(n + 1)
    t = np.sin(np.pi * (2 * j - n) / (2 * n))
    x = _from_reference(t, a, b)
    # The affine map can land an ulp away from the ends; callers impose
    # boundary conditions at x[0] and x[-1] and expect them to be a and b.
    x[0], x[-1] = a, b
    return x


def cheb_points_first_kind(m: int, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """Chebyshev--Gauss (first-kind) points on ``[a, b]``.

    Parameters
    ----------
    m : int
        Number of points, ``m >= 1``.
    a, b : float
        Interval end points, ``a < b``.

    Returns
    -------
    numpy.ndarray
        Shape ``(m,)``, increasing: the images of ``-cos(pi (2 j + 1) / (2 m))``,
        ``j = 0 .. m - 1`` (all strictly inside ``(a, b)``).

    Notes
    -----
    Evaluated as ``sin(pi (2 j + 1 - m) / (2 m))`` for exact symmetry.
    """
    m = _resolution("m", m)
    a, b = _interval(a, b)
    j = np.arange(m)
    t = np.sin(np.pi * (2 * j + 1 - m) / (2 * m))
    return _from_reference(t, a, b)


def barycentric_weights(n: int) -> np.ndarray:
    """Barycentric weights of the ``n + 1`` second-kind points (increasing order).

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``.

    Returns
    -------
    numpy.ndarray
        ``w_j = (-1)^j delta_j`` with ``delta_0 = delta_n = 1/2`` and
        ``delta_j = 1`` otherwise.

    Notes
    -----
    The true weights ``1 / prod_{k != j} (x_j - x_k)`` of the increasing grid
    equal ``(-1)^n 2^(n-1) / n`` times these (Berrut & Trefethen 2004,
    Eq. 5.4, for the reversed ordering).  A common
    factor cancels in every barycentric formula (interpolation,
    differentiation), so the simple normalised form is returned.  Weights do
    not depend on the interval ``[a, b]`` for the same reason.
    """
    n = _resolution("n", n)
    w = np.where(np.arange(n + 1) % 2 == 0, 1.0, -1.0)
    w[0] *= 0.5
    w[-1] *= 0.5
    return w


# ---------------------------------------------------------------------------
# differentiation
# ---------------------------------------------------------------------------
def _node_differences(n: int) -> np.ndarray:
    """``t_i - t_j`` for the reference second-kind points, computed without cancellation.

    ``t_i - t_j = 2 sin(pi (i + j) / (2 n)) sin(pi (i - j) / (2 n))`` has no
    subtraction of nearly equal numbers, unlike the naive difference near the
    clustered end points.  Only the top half of the rows is evaluated; the
    bottom half follows from the exact symmetry ``t_{n-i} = -t_i``, which makes
    the matrix exactly centro-antisymmetric (Weideman & Reddy's flipping trick).
    """
    i = np.arange(n + 1)[:, None]
    j = np.arange(n + 1)[None, :]
    top = (n + 2) // 2  # rows 0 .. top-1 computed directly
    dx = np.empty((n + 1, n + 1))
    it = i[:top]
    dx[:top] = 2.0 * np.sin(np.pi * (it + j) / (2 * n)) * np.sin(np.pi * (it - j) / (2 * n))
    rest = n + 1 - top
    # row n - r, column n - c equals minus row r, column c
    dx[top:] = -dx[:rest][::-1, ::-1]
    return dx


def _negative_sum_diagonal(d: np.ndarray) -> np.ndarray:
    """Overwrite the diagonal with minus the off-diagonal row sums.

    Every derivative of a constant vanishes, so each row of an exact
    differentiation matrix sums to zero.  Imposing this on the computed matrix
    cancels most of the rounding error in the (large) diagonal entries
    (Baltensperger & Trummer 2003).  (Summing smallest entries first was
    tried and made no measurable difference up to n = 1024.)
    """
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))
    return d


def diff_matrices(n: int, a: float = -1.0, b: float = 1.0, order: int = 2) -> list[np.ndarray]:
    """Collocation differentiation matrices ``[D1, D2, ..., D_order]``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``; matrices are ``(n + 1) x (n + 1)`` and act
        on values at :func:`cheb_points` ``(n, a, b)``.
    a, b : float
        Interval, ``a < b``.
    order : int
        Highest derivative order, ``>= 1``.

    Returns
    -------
    list of numpy.ndarray
        ``D_ell`` maps values of a polynomial ``p`` of degree ``<= n`` to the
        values of ``p^(ell)``; ``D_ell`` is scaled by ``(2 / (b - a))^ell``.

    Notes
    -----
    Off-diagonal entries follow the Welfert recursion (as in Weideman & Reddy
    2000): with ``D_0 = I`` and ``c_ij = w_j / w_i``,

    ``D_ell[i, j] = ell / (t_i - t_j) * (c_ij D_{ell-1}[i, i] - D_{ell-1}[i, j])``,

    which never forms a matrix product (so errors do not compound as in
    ``D1 @ D1``).  Node differences come from the sine formula of
    :func:`_node_differences` and each diagonal from the negative-sum trick.
    """
    n = _resolution("n", n)
    a, b = _interval(a, b)
    order = check.integer("order", order, 1)

    w = barycentric_weights(n)
    ratio = w[None, :] / w[:, None]  # c_ij = w_j / w_i
    dx = _node_differences(n)
    np.fill_diagonal(dx, 1.0)  # placeholder, the diagonal of inv_dx is zeroed next
    inv_dx = 1.0 / dx
    np.fill_diagonal(inv_dx, 0.0)

    scale = 2.0 / (b - a)
    mats: list[np.ndarray] = []
    prev = np.eye(n + 1)
    for ell in range(1, order + 1):
        cur = ell * inv_dx * (ratio * np.diag(prev)[:, None] - prev)
        cur = _negative_sum_diagonal(cur)
        mats.append(cur)
        prev = cur
    # Scale only at the end so that the recursion runs on [-1, 1].
    return [m * scale**ell for ell, m in enumerate(mats, start=1)]


def diff_matrix(n: int, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """First-derivative collocation matrix on :func:`cheb_points` ``(n, a, b)``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``.
    a, b : float
        Interval, ``a < b``.

    Returns
    -------
    numpy.ndarray
        ``(n + 1) x (n + 1)`` matrix ``D`` with
        ``D[i, j] = (w_j / w_i) / (x_i - x_j)`` off the diagonal (barycentric
        weights, sine-formula differences) and zero row sums.

    See Also
    --------
    diff_matrices : the same construction for higher orders.
    """
    return diff_matrices(n, a, b, order=1)[0]


# ---------------------------------------------------------------------------
# transforms
# ---------------------------------------------------------------------------
def vals2coeffs(values: npt.ArrayLike) -> np.ndarray:
    """Chebyshev coefficients of the interpolant through second-kind point values.

    Parameters
    ----------
    values : array_like
        Shape ``(n + 1,)`` or ``(n + 1, m)``: values at :func:`cheb_points`
        ``(n)`` (increasing order) of one function or of ``m`` functions (columns).
        The interval does not matter: coefficients refer to the reference variable.

    Returns
    -------
    numpy.ndarray
        Coefficients ``c_0 .. c_n`` (same shape) with ``p(t) = sum c_k T_k(t)``.

    Notes
    -----
    With ``theta_j = pi j / n`` the decreasing grid is ``cos(theta_j)`` and
    ``T_k(cos theta_j) = cos(k theta_j)``, so the values (reversed to decreasing
    order) and the coefficients are related by a DCT-I:
    ``c_k = (delta_k / n) * DCT-I(f)_k`` with ``delta_0 = delta_n = 1/2``.
    """
    f = _columns("values", values)
    n = f.shape[0] - 1
    if n == 0:
        return f.astype(np.result_type(f, float))
    c = scipy.fft.dct(f[::-1], type=1, axis=0) / n
    c[0] *= 0.5
    c[-1] *= 0.5
    return c


def coeffs2vals(coeffs: npt.ArrayLike) -> np.ndarray:
    """Values at the second-kind points of a Chebyshev series (inverse of :func:`vals2coeffs`).

    Parameters
    ----------
    coeffs : array_like
        Shape ``(n + 1,)`` or ``(n + 1, m)``: ``c_0 .. c_n`` (columns = functions).

    Returns
    -------
    numpy.ndarray
        Values at :func:`cheb_points` ``(n)`` in increasing order (same shape).

    Notes
    -----
    ``f(cos theta_j) = c_0 + (-1)^j c_n + 2 sum_{0<k<n} (c_k / 2) cos(k theta_j)``
    is a DCT-I of the coefficients with the interior ones halved.
    """
    c = _columns("coeffs", coeffs)
    n = c.shape[0] - 1
    if n == 0:
        return c.astype(np.result_type(c, float))
    d = c.astype(np.result_type(c, float), copy=True)
    d[1:-1] *= 0.5
    return scipy.fft.dct(d, type=1, axis=0)[::-1]


# ---------------------------------------------------------------------------
# quadrature and integration
# ---------------------------------------------------------------------------
def _chebyshev_moments(n: int) -> np.ndarray:
    """``int_{-1}^{1} T_k(t) dt`` for ``k = 0 .. n``: ``2 / (1 - k^2)`` for even k, else 0."""
    k = np.arange(n + 1, dtype=float)
    mom = np.zeros(n + 1)
    even = k[::2]
    mom[::2] = 2.0 / (1.0 - even**2)
    return mom


def clenshaw_curtis_weights(n: int, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """Clenshaw--Curtis quadrature weights on :func:`cheb_points` ``(n, a, b)``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``.
    a, b : float
        Interval, ``a < b``.

    Returns
    -------
    numpy.ndarray
        Shape ``(n + 1,)``; ``w @ f(x)`` integrates exactly every polynomial of
        degree ``<= n`` over ``[a, b]``.

    Notes
    -----
    The quadrature is ``m^T c`` with ``m_k = int T_k`` and ``c = V f`` the
    :func:`vals2coeffs` map, so the weights are ``V^T m``.  ``V`` is a scaled
    DCT-I, and its transpose is again one DCT-I (O(n log n)):
    ``u = omega * DCT-I(m / 2) / n`` with ``omega = (1, 2, ..., 2, 1)``.
    The result is symmetrised because the exact weights are.
    """
    n = _resolution("n", n)
    a, b = _interval(a, b)
    omega = np.full(n + 1, 2.0)
    omega[0] = omega[-1] = 1.0
    u = omega * scipy.fft.dct(0.5 * _chebyshev_moments(n), type=1) / n
    u = 0.5 * (u + u[::-1])
    return u * (0.5 * (b - a))


def _integrate_coeffs(c: np.ndarray) -> np.ndarray:
    """Coefficients (length n + 2) of an antiderivative of ``sum c_k T_k`` (columns allowed).

    Uses ``int T_0 = T_1``, ``int T_1 = T_2 / 4`` and
    ``int T_k = T_{k+1} / (2 (k+1)) - T_{k-1} / (2 (k-1))``; the constant
    term is left 0 (the caller fixes it).
    """
    n = c.shape[0] - 1
    padded = np.zeros((n + 3,) + c.shape[1:], dtype=c.dtype)
    padded[: n + 1] = c
    out = np.zeros((n + 2,) + c.shape[1:], dtype=c.dtype)
    k = np.arange(1, n + 2).reshape((-1,) + (1,) * (c.ndim - 1))
    out[1:] = (padded[0 : n + 1] - padded[2 : n + 3]) / (2.0 * k)
    out[1] += 0.5 * c[0]  # the T_0 term integrates to T_1, not T_1 / 2
    return out


def integration_matrix(n: int, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """Indefinite-integration matrix ``Q`` with ``(Q f)_i = int_a^{x_i} f(x) dx``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``.
    a, b : float
        Interval, ``a < b``.

    Returns
    -------
    numpy.ndarray
        ``(n + 1) x (n + 1)``, acting on values at :func:`cheb_points` ``(n, a, b)``.
        Exact for every ``f`` of degree ``<= n``: the antiderivative has degree
        ``n + 1`` but is only sampled on the grid.  Row 0 is zero and row ``n``
        equals :func:`clenshaw_curtis_weights`.  The integral from ``x_i`` to
        ``b`` (e.g. a velocity ``v(z) = int_z^H gamma_dot dz'``) is
        ``(Q[-1] - Q) @ f``.  Note that ``diff_matrix(n) @ Q`` is the identity
        only on polynomials of degree ``<= n - 1``.

    Notes
    -----
    values -> coefficients (:func:`vals2coeffs`), integrate the series, fold
    the degree ``n + 1`` term onto ``T_{n-1}`` (on this grid
    ``T_{n+1}(x_j) = T_{n-1}(x_j)`` since ``cos((n +- 1) pi j / n) = (-1)^j cos(pi j / n)``),
    coefficients -> values (:func:`coeffs2vals`), then subtract row 0 so that
    ``F(a) = 0``.
    """
    n = _resolution("n", n)
    a, b = _interval(a, b)
    coeffs = vals2coeffs(np.eye(n + 1))
    anti = _integrate_coeffs(coeffs)
    folded = anti[: n + 1].copy()
    folded[n - 1] += anti[n + 1]
    q = coeffs2vals(folded)
    q -= q[0]
    return q * (0.5 * (b - a))


# ---------------------------------------------------------------------------
# interpolation and evaluation
# ---------------------------------------------------------------------------
def interp_matrix(n: int, x_eval: npt.ArrayLike, a: float = -1.0, b: float = 1.0) -> np.ndarray:
    """Barycentric interpolation matrix from the second-kind grid to arbitrary points.

    Parameters
    ----------
    n : int
        Polynomial degree of the source grid :func:`cheb_points` ``(n, a, b)``.
    x_eval : array_like
        Evaluation points (flattened), normally inside ``[a, b]``.
    a, b : float
        Interval, ``a < b``.

    Returns
    -------
    numpy.ndarray
        ``len(x_eval) x (n + 1)`` matrix ``P`` with ``P @ f(x) = p(x_eval)`` for
        the interpolant ``p``.  A point equal to a node gives an exact unit row.

    Notes
    -----
    Second (true) barycentric form ``p(x) = sum_j (w_j / (x - x_j)) f_j /
    sum_j w_j / (x - x_j)`` (Berrut & Trefethen 2004), forward stable for
    Chebyshev points inside the interval (Higham 2004).  Used e.g. to resample
    from ``n + 1`` second-kind to ``m`` first-kind points in rectangular
    collocation (Driscoll & Hale 2016).
    """
    n = _resolution("n", n)
    a, b = _interval(a, b)
    x = _eval_points(x_eval).ravel()
    return barycentric_matrix(cheb_points(n, a, b), barycentric_weights(n), x)


def barycentric_matrix(nodes: np.ndarray, weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The arithmetic of :func:`interp_matrix`, for nodes and weights the caller already has.

    Parameters
    ----------
    nodes : numpy.ndarray
        The ``n + 1`` interpolation nodes (:func:`cheb_points`).
    weights : numpy.ndarray
        Their barycentric weights (:func:`barycentric_weights`).
    x : numpy.ndarray
        1-D evaluation points (finite; not checked).

    Returns
    -------
    numpy.ndarray
        ``len(x) x (n + 1)``: row ``i`` is ``(w_j / (x_i - x_j)) / sum_k w_k / (x_i - x_k)``, an
        exact unit row where ``x_i`` is a node (the same numbers as :func:`interp_matrix`).

    Notes
    -----
    No validation and no node construction: a transfer between two piecewise layouts
    (:mod:`ngf_spectral.spectral.piecewise`) calls this once per source piece with the
    piece's cached nodes (issue 23: the checks and the node construction were most of
    the cost of the ~100 small matrices a first sweep builds).
    """
    diff = x[:, None] - nodes[None, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        p = weights / diff
        p /= p.sum(axis=1, keepdims=True)
    # At a node the formula is inf/inf (likewise, through overflow, within
    # ~1e-308 of one); the interpolant there is the nodal value itself.
    rows = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if rows.size:
        p[rows] = 0.0
        p[rows, np.argmin(np.abs(diff[rows]), axis=1)] = 1.0
    return p


def bary_interp(
    values: npt.ArrayLike, x_eval: npt.ArrayLike, a: float = -1.0, b: float = 1.0
) -> np.ndarray:
    """Evaluate the interpolant through values on the second-kind grid.

    Parameters
    ----------
    values : array_like
        Shape ``(n + 1,)`` or ``(n + 1, m)`` (columns = functions), values at
        :func:`cheb_points` ``(n, a, b)``, ``n >= 1``.
    x_eval : array_like
        Evaluation points, any shape.
    a, b : float
        Interval, ``a < b``.

    Returns
    -------
    numpy.ndarray
        Shape ``x_eval.shape`` (1-D values) or ``x_eval.shape + (m,)``.  Exact
        nodal values where an evaluation point equals a node.

    See Also
    --------
    interp_matrix : the same operation as a matrix.
    """
    f = _columns("values", values, min_len=2)
    x = _eval_points(x_eval)
    p = interp_matrix(f.shape[0] - 1, x.ravel(), a, b)
    return (p @ f).reshape(x.shape + f.shape[1:])


def cheb_eval(
    coeffs: npt.ArrayLike, x: npt.ArrayLike, a: float = -1.0, b: float = 1.0
) -> np.ndarray | float:
    """Evaluate ``sum_k c_k T_k(t(x))`` on ``[a, b]`` by Clenshaw's recurrence.

    Parameters
    ----------
    coeffs : array_like
        Shape ``(K,)`` or ``(K, m)`` (columns = series).
    x : array_like
        Evaluation points (any shape) in ``[a, b]``.
    a, b : float
        Interval, ``a < b``; ``t = (2 x - a - b) / (b - a)``.

    Returns
    -------
    numpy.ndarray or float
        Shape ``x.shape`` (or ``x.shape + (m,)``); a float for scalar ``x`` and
        1-D ``coeffs``.

    Notes
    -----
    ``b_k = c_k + 2 t b_{k+1} - b_{k+2}``, ``p = c_0 + t b_1 - b_2``: backward
    stable, unlike summing ``T_k`` computed by the forward three-term recurrence
    in monomial form.
    """
    c = _columns("coeffs", coeffs)
    a, b = _interval(a, b)
    xx = np.asarray(x, dtype=float)
    t = _to_reference(xx, a, b)
    if c.ndim == 2:
        t = t[..., None]
    b1 = np.zeros(np.broadcast_shapes(t.shape, c.shape[1:]), dtype=np.result_type(c, float))
    b2 = np.zeros_like(b1)
    for k in range(c.shape[0] - 1, 0, -1):
        b1, b2 = c[k] + 2.0 * t * b1 - b2, b1
    out = c[0] + t * b1 - b2
    if out.ndim == 0:
        return out.item()
    return out


# ---------------------------------------------------------------------------
# resolution diagnostics
# ---------------------------------------------------------------------------
def chebyshev_tail(coeffs: npt.ArrayLike) -> float:
    """A crude resolution measure: relative size of the last few coefficients.

    Parameters
    ----------
    coeffs : array_like
        Shape ``(K,)`` or ``(K, m)`` (columns = series).

    Returns
    -------
    float
        ``max |c_k|`` over the last ``min(K, max(3, K // 8))`` coefficients,
        divided by ``max |c_k|``; for several columns the largest of the
        per-column ratios.  0 for an all-zero series.
    """
    c = np.abs(_columns("coeffs", coeffs))
    if c.ndim == 1:
        c = c[:, None]
    k = c.shape[0]
    tail_len = min(k, max(3, k // 8))
    scale = c.max(axis=0)
    tail = c[k - tail_len :].max(axis=0)
    # Columns that are identically zero are perfectly resolved.
    ratios = np.divide(tail, scale, out=np.zeros_like(scale, dtype=float), where=scale > 0)
    return float(ratios.max())


def standard_chop(coeffs: npt.ArrayLike, tol: float = DEFAULT_TOL) -> int:
    """Number of Chebyshev coefficients worth keeping (Aurentz & Trefethen 2017).

    Parameters
    ----------
    coeffs : array_like
        1-D, nonempty, real or complex coefficients ``c_0 .. c_{N-1}``.
    tol : float
        Target relative accuracy in ``[1e-16, 1e-1]`` (default machine epsilon).

    Returns
    -------
    int
        ``cutoff`` in ``1 .. N``: keep ``coeffs[:cutoff]``.  ``cutoff == N`` means
        "not happy" (no satisfactory chopping point: the series is unresolved).

    Notes
    -----
    The rule of "Chopping a Chebyshev series" (ACM TOMS 2017, as in Chebfun's
    ``standardChop``), with indices below counted from 1 as in the paper:

    0. A series with ``N < 17`` is never chopped (too short to see a plateau).
    1. **Envelope.**  ``e_j = max_{k >= j} |c_k| / max_k |c_k|``, a
       non-increasing sequence starting at 1 (an all-zero series gives 1).
    2. **Plateau.**  Find the first ``j`` such that, with
       ``j2 = round(1.25 j + 5) <= N``, either ``e_j = 0`` or
       ``e_{j2} / e_j > r_j = 3 (1 - log e_j / log tol)``.  ``r_j`` is 1 when
       ``e_j = tol^(2/3)`` (the stretch ``j..j2`` must be perfectly flat) and 0
       when ``e_j = tol`` (any stretch counts): a plateau needs to be flatter
       the higher it sits, and none is accepted above ``tol^(2/3)``.  If no
       such ``j`` exists before ``j2`` exceeds ``N``, return ``N``.  The
       *plateau point* is ``j - 1``.
    3. **Cutoff.**  If ``e`` vanishes at the plateau point, that is the cutoff.
       Otherwise truncate the envelope where it drops below ``tol^(7/6)``
       (clamping that entry to ``tol^(7/6)``), add the ramp
       ``linspace(0, -log10(tol) / 3, j2)`` to ``log10 e_1 .. log10 e_{j2}`` and
       take the cutoff one before the first minimiser (at least 1).  The ramp
       biases the choice to the left, so that coefficients bought for a
       negligible gain are dropped, while still allowing a cutoff past the
       plateau point when the series keeps decaying markedly.

    The constants (17, 1.25, 5, 3, 2/3, 7/6, 1/3) are the paper's empirical
    choices.
    """
    tol = _tol(tol)
    c = np.asarray(coeffs)
    if c.ndim != 1 or c.size == 0:
        raise ValueError(f"coeffs must be a nonempty 1-D array, got shape {c.shape}")
    n = c.size
    if n < _MIN_CHOP_LENGTH:
        return n

    # Step 1: normalised non-increasing envelope (running max from the right).
    mags = np.abs(c).astype(float)
    env = np.maximum.accumulate(mags[::-1])[::-1]
    if env[0] == 0.0:
        return 1
    env = env / env[0]

    # Step 2: first plateau.  ``j`` and ``j2`` are 1-based as in the paper;
    # round-half-up matches the paper's MATLAB round() for the .5 cases.
    log_tol = math.log(tol)
    plateau_point = None
    j2 = n
    for j in range(1, n + 1):
        j2 = math.floor(1.25 * j + 5 + 0.5)
        if j2 > n:
            return n
        e1 = env[j - 1]
        e2 = env[j2 - 1]
        if e1 == 0.0:
            plateau_point = j - 1
            break
        r = 3.0 * (1.0 - math.log(e1) / log_tol)
        if e2 / e1 > r:
            plateau_point = j - 1
            break
    # e_1 = 1 gives r_1 = 3 > e2/e1, so the plateau point is >= 1.
    assert plateau_point is not None and plateau_point >= 1

    # Step 3: refine the cutoff around the plateau point.
    if env[plateau_point - 1] == 0.0:
        return plateau_point
    floor_level = tol ** (7.0 / 6.0)
    j3 = int(np.count_nonzero(env >= floor_level))
    if j3 < j2:
        # Never look at coefficients below tol^(7/6): they are noise.
        j2 = j3 + 1
        env = env.copy()
        env[j2 - 1] = floor_level
    cc = np.log10(env[:j2]) + np.linspace(0.0, -math.log10(tol) / 3.0, j2)
    d = int(np.argmin(cc)) + 1  # 1-based index of the first minimiser
    return max(d - 1, 1)


def is_happy(coeffs: npt.ArrayLike, tol: float = DEFAULT_TOL) -> tuple[bool, int, float]:
    """Resolution check of one or several Chebyshev series via :func:`standard_chop`.

    Parameters
    ----------
    coeffs : array_like
        Shape ``(N,)`` or ``(N, m)`` (columns = series).
    tol : float
        Target relative accuracy in ``[1e-16, 1e-1]``.

    Returns
    -------
    happy : bool
        True iff every column can be chopped (cutoff ``< N``).  Series with
        fewer than 17 coefficients are never happy (standardChop's rule).
    cutoff : int
        Number of coefficients to keep: the largest per-column cutoff (``N`` if
        any column is unhappy).
    tail : float
        A-posteriori relative error estimate.  When happy:
        ``max_{k >= cutoff} |c_k| / max_k |c_k|`` (per column, largest over
        columns).  When unhappy there is no discarded tail, and the pessimistic
        :func:`chebyshev_tail` of the unhappy columns is returned instead.
    """
    tol = _tol(tol)
    c = _columns("coeffs", coeffs)
    cols = c if c.ndim == 2 else c[:, None]
    n = cols.shape[0]
    if cols.shape[1] == 0:
        raise ValueError("coeffs must have at least one column")
    cutoffs = [standard_chop(cols[:, k], tol) for k in range(cols.shape[1])]
    unhappy = [k for k, cut in enumerate(cutoffs) if cut >= n]
    if unhappy:
        return False, n, chebyshev_tail(cols[:, unhappy])
    cutoff = max(cutoffs)
    mags = np.abs(cols)
    scale = mags.max(axis=0)
    tail = mags[cutoff:].max(axis=0)
    ratios = np.divide(tail, scale, out=np.zeros_like(scale, dtype=float), where=scale > 0)
    return True, cutoff, float(ratios.max())


#: Relative accuracy below which a Chebyshev series of a solution on these
#: meshes is not asked to be resolved: the round-off floor of the collocation
#: (measured ~1e-13 relative, README "convergence").
RESOLUTION_FLOOR = 1e-13


def piecewise_resolution(pieces: Sequence[npt.ArrayLike], tol: float, scale: float,
                         floor: float = RESOLUTION_FLOOR) -> tuple[list[bool], float]:
    """The toolkit's one resolution ("happiness") rule for a piecewise Chebyshev function.

    Parameters
    ----------
    pieces : sequence of array_like
        The Chebyshev coefficients of the function on each piece.
    tol : float
        Requested accuracy relative to ``scale``.
    scale : float
        The function's natural magnitude (e.g. ``max |g|``, > 0); every piece is
        judged against this global scale, so a piece where the function is
        small need not resolve digits that do not matter.
    floor : float
        Accuracy below which resolution is not asked for (round-off).

    Returns
    -------
    happy : list of bool
        Per piece: its trailing coefficients (the last eighth, at least 3)
        are below ``max(tol, floor)``, or :func:`standard_chop` (Aurentz &
        Trefethen 2017) finds a round-off plateau and what it would discard is
        below that bar.  (Plain standardChop also accepts a plateau up to
        ``tol^(2/3)``, and a slowly decaying series can look like one; we want
        the digits, so we ask for both.)
    estimate : float
        Truncation error of the interpolant relative to ``scale``: the size of
        the trailing coefficients (or of the discarded tail beyond a plateau),
        largest over the pieces.
    """
    gmax = float(scale)
    bar = max(tol, floor)
    happy: list[bool] = []
    worst = 0.0
    for coeffs in pieces:
        c = np.abs(np.asarray(coeffs, dtype=float)) / gmax
        last = float(np.max(c[-max(3, c.size // 8):]))
        if last <= bar:
            # resolved by the cheap test: the trailing coefficients are the estimate, and
            # standardChop (a Python loop, most of this function's cost) is not needed
            happy.append(True)
            worst = max(worst, last)
            continue
        c_env = c.copy()
        c_env[0] = max(c_env[0], 1.0)  # normalise the envelope by the scale
        ok, _, chop_tail = is_happy(c_env, tol=min(max(tol, 1e-16), 1e-1))
        by_plateau = ok and chop_tail * float(np.max(c_env)) <= bar
        happy.append(last <= bar or by_plateau)
        worst = max(worst, min(last, chop_tail * float(np.max(c_env))) if by_plateau else last)
    return happy, worst
