"""The layer ``0 <= z <= H`` as piecewise Chebyshev pieces in a mapped coordinate.

A :class:`DepthMap` takes the reference coordinate ``y in [0, 1]`` to the
depth ``z in [0, H]`` (surface at ``z = 0``, base at ``z = H``).  Two maps:

``"sqrt"``
    ``sqrt(z + z_top) = x0 + (x1 - x0) y`` with ``x0 = sqrt(z_top)``,
    ``x1 = sqrt(H + z_top)``.  Then ``z_y = 2 x L`` (``L = x1 - x0``) and
    ``z_y / sqrt(z + z_top) = 2 L`` are polynomials in ``y``: the
    ``(z + z_top)^(-1/2)`` coefficient of the steady equation (Eqs. 7 and 9
    with ``z_top = 0``) cancels, and the ``z^(3/2)`` term it puts into the
    fluidity becomes analytic (docs/design.md, section 3, trap 3).
``"linear"``
    ``z = H y``: for the static state (no ``1/sqrt`` term) or ``z_top > 0``.

A :class:`LayerGrid` is a :class:`~ngf_spectral.spectral.piecewise.PiecewiseChebyshev`
basis composed with such a map: nodes and collocation points in depth, the
metric ``z_y`` at them, quadrature and integrals in ``z``, interpolation at
depths.  It knows no equation; :class:`ngf_spectral.spectral.collocation.Mesh`
poses the fluidity equation on it.  Meshes of one geometry (the same ``H``,
``z_top``, map and pieces -- e.g. Eq. 18 along R, where only the
coefficients change) share one grid and therefore its cached arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ngf_spectral.results import ReadOnlyAttributes
from ngf_spectral.spectral.piecewise import Layout, Piece, PiecewiseChebyshev

__all__ = ["COORDINATES", "DepthMap", "LayerGrid"]

#: The maps z(y) a grid can use.
COORDINATES: tuple[str, ...] = ("sqrt", "linear")


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a``, made read-only: grid arrays are shared by every mesh on the grid."""
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class DepthMap:
    """The map ``y in [0, 1] -> z in [0, H]`` of a layer (module docstring).

    Parameters
    ----------
    H : float
        Layer thickness, > 0.
    z_top : float
        Shift of the surface pressure (``P ~ z + z_top``, Eq. 9), >= 0.
    coordinate : {"sqrt", "linear"}
    """

    H: float
    z_top: float = 0.0
    coordinate: str = "sqrt"
    #: ``x0 = sqrt(z_top)`` and ``L = sqrt(H + z_top) - x0`` of the sqrt map
    x0: float = field(init=False, repr=False, compare=False)
    L: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.coordinate not in COORDINATES:
            raise ValueError(f"coordinate = {self.coordinate!r} is not one of {', '.join(COORDINATES)}")
        if not (math.isfinite(self.H) and self.H > 0.0 and math.isfinite(self.z_top) and self.z_top >= 0.0):
            raise ValueError(f"need 0 < H < inf and 0 <= z_top < inf, got H = {self.H!r}, z_top = {self.z_top!r}")
        x0 = math.sqrt(self.z_top)
        object.__setattr__(self, "x0", x0)
        object.__setattr__(self, "L", math.sqrt(self.H + self.z_top) - x0)

    def z_of_y(self, y: np.ndarray | float) -> np.ndarray:
        """Depth ``z(y)`` (clipped at 0: ``x^2 - z_top`` may round a hair below it)."""
        y = np.asarray(y, dtype=float)
        if self.coordinate == "linear":
            return self.H * y
        x = self.x0 + self.L * y
        return np.maximum(x * x - self.z_top, 0.0)

    def y_of_z(self, z: np.ndarray | float) -> np.ndarray:
        """The inverse map ``y(z)``."""
        z = np.asarray(z, dtype=float)
        if self.coordinate == "linear":
            return z / self.H
        return (np.sqrt(z + self.z_top) - self.x0) / self.L

    def dz_dy(self, y: np.ndarray | float) -> np.ndarray:
        """The metric ``z_y = dz/dy`` (``H``, or ``2 x L`` on the sqrt map)."""
        y = np.asarray(y, dtype=float)
        if self.coordinate == "linear":
            return np.full_like(y, self.H)
        return 2.0 * (self.x0 + self.L * y) * self.L

    def dz_dy_rsq(self, y: np.ndarray | float) -> np.ndarray:
        """``z_y / sqrt(z + z_top)``: the constant ``2 L`` on the sqrt map, finite even at
        ``z = 0``; on the linear map it is infinite there when ``z_top = 0``."""
        y = np.asarray(y, dtype=float)
        if self.coordinate == "linear":
            with np.errstate(divide="ignore"):
                return self.H / np.sqrt(self.H * y + self.z_top)
        return np.full_like(y, 2.0 * self.L)


class LayerGrid(ReadOnlyAttributes):
    """A piecewise Chebyshev basis in ``y`` mapped onto the layer by a :class:`DepthMap`.

    Value vectors are those of the basis (length :attr:`S`, the values at
    the nodes :attr:`z`).  Arrays handed out are read-only: they are shared
    by every mesh on this grid.

    Parameters
    ----------
    basis : PiecewiseChebyshev
    map : DepthMap
    """

    basis: PiecewiseChebyshev
    map: DepthMap
    S: int
    N: int
    layout: Layout

    def __init__(self, basis: PiecewiseChebyshev, map: DepthMap) -> None:
        # plain attributes, read in every residual evaluation; read-only (results hold grids)
        self._set_attributes(basis=basis, map=map, S=basis.S, N=basis.N, layout=basis.layout)

    @classmethod
    def build(cls, breakpoints: Sequence[float] | np.ndarray, n: int | Sequence[int] | np.ndarray, H: float,
              z_top: float = 0.0, coordinate: str = "sqrt") -> LayerGrid:
        """The grid of :class:`PiecewiseChebyshev` ``(breakpoints, n)`` on :class:`DepthMap` ``(H, z_top, coordinate)``."""
        return cls(PiecewiseChebyshev(breakpoints, n), DepthMap(H, z_top, coordinate))

    def __repr__(self) -> str:
        return f"LayerGrid({self.basis!r}, {self.map!r})"

    # -- the basis's ------------------------------------------------------------
    @property
    def pieces(self) -> list[Piece]:
        return self.basis.pieces

    @property
    def breakpoints(self) -> np.ndarray:
        return self.basis.breakpoints

    @property
    def coordinate(self) -> str:
        return self.map.coordinate

    @property
    def y(self) -> np.ndarray:
        """All Lobatto nodes in ``y`` (interfaces appear twice, once per piece)."""
        return self.basis.y

    @property
    def t(self) -> np.ndarray:
        """All collocation points in ``y``."""
        return self.basis.t

    @property
    def P(self) -> np.ndarray:
        """Block-diagonal resampling: nodal values -> values at the collocation points."""
        return self.basis.P

    @property
    def PD(self) -> np.ndarray:
        """Block-diagonal: nodal values -> ``d/dy`` at the collocation points."""
        return self.basis.PD

    # -- depths and metric ------------------------------------------------------------
    def z_of_y(self, y: np.ndarray | float) -> np.ndarray:
        return self.map.z_of_y(y)

    def y_of_z(self, z: np.ndarray | float) -> np.ndarray:
        return self.map.y_of_z(z)

    @cached_property
    def z(self) -> np.ndarray:
        """Depths of the nodes."""
        return _read_only(self.map.z_of_y(self.y))

    @cached_property
    def dz_dy(self) -> np.ndarray:
        """``z_y`` at the nodes."""
        return _read_only(self.map.dz_dy(self.y))

    @cached_property
    def z_t(self) -> np.ndarray:
        """Depths of the collocation points."""
        return _read_only(self.map.z_of_y(self.t))

    @cached_property
    def zy_t(self) -> np.ndarray:
        """``z_y`` at the collocation points."""
        return _read_only(self.map.dz_dy(self.t))

    @cached_property
    def zy_rsq_t(self) -> np.ndarray:
        """``z_y / sqrt(z + z_top)`` at the collocation points."""
        return _read_only(self.map.dz_dy_rsq(self.t))

    # -- functions on the grid -----------------------------------------------------
    @cached_property
    def quadrature_weights(self) -> np.ndarray:
        """Weights of ``int_0^H f dz`` from the nodal values of ``f`` (Clenshaw--Curtis in ``y``
        times ``z_y``: exact for polynomials in ``y`` of each piece's degree)."""
        return _read_only(self.basis.quadrature_weights * self.dz_dy)

    def integrate_rsq(self, values: np.ndarray) -> float:
        """``int_0^H f / sqrt(z + z_top) dz`` from nodal values (finite at z = 0 on the sqrt map)."""
        return float(self.basis.quadrature_weights @ (values * self.map.dz_dy_rsq(self.y)))

    def integral_to_base(self, values: np.ndarray) -> np.ndarray:
        """Nodal values of ``int_z^H f dz'`` (the velocity, Eq. 19, up to mu)."""
        return self.basis.integral_to_end(values * self.dz_dy)

    def piece_values(self, values: np.ndarray) -> list[np.ndarray]:
        return self.basis.piece_values(values)

    def coefficients(self, values: np.ndarray) -> list[np.ndarray]:
        """Chebyshev coefficients (in ``y``) of each piece of nodal values."""
        return self.basis.coefficients(values)

    def evaluate_y(self, values: np.ndarray, y: np.ndarray | float) -> np.ndarray:
        """Interpolate nodal values to reference coordinates ``y``."""
        return self.basis.evaluate(values, y)

    def evaluate(self, values: np.ndarray, z: np.ndarray | float) -> np.ndarray:
        """Interpolate nodal values to depths ``z``."""
        return self.basis.evaluate(values, self.map.y_of_z(np.atleast_1d(np.asarray(z, dtype=float))))

    def diff_y(self, values: np.ndarray) -> np.ndarray:
        """``d/dy`` of nodal values, piece by piece (divide by :attr:`dz_dy` for ``d/dz``)."""
        return self.basis.diff(values)

    # -- other grids -------------------------------------------------------------------
    def with_map(self, map: DepthMap) -> LayerGrid:
        """The same basis on another map (e.g. another H along a branch)."""
        return LayerGrid(self.basis, map)

    def refined(self, factor: float = 1.5, which: Sequence[bool] | None = None) -> LayerGrid:
        """The same map and breakpoints with the degrees of ``which`` (default all) times ``factor``."""
        return LayerGrid(self.basis.refined(factor, which), self.map)
