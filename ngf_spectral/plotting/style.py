"""Shared look of the figures: sizes, colours, the paper's Fig. 5 markers, saving; and where a
figure function draws (:func:`panels`).

Every figure function draws into the caller's axes when given ``ax=`` (one Axes, or as many as
the figure has panels) and otherwise into a new pyplot figure (:func:`new_figure`), which
``plt.show()`` and notebooks display; either way it returns the figure drawn into.  Pyplot
keeps a figure until ``plt.close(fig)``: the main job closes each one once saved.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = ["MARKERS", "new_figure", "panels", "close_figure", "angle_colors", "sequence_colors",
           "marker_kwargs", "save_figure"]

#: Fig. 5 markers, as in the paper: 22.5 (+), 24 (square), 25.5 (circle),
#: 27 (triangle up), 28.5 (triangle down), 30 (*).
MARKERS: dict[float, str] = {22.5: "+", 24.0: "s", 25.5: "o", 27.0: "^", 28.5: "v", 30.0: "*"}


def new_figure(width: float, height: float) -> Figure:
    """A new pyplot figure (constrained layout), ``width`` x ``height`` inches."""
    import matplotlib.pyplot as plt  # here, not at import: loading pyplot chooses a backend

    return plt.figure(figsize=(width, height), layout="constrained")


def panels(ax: Any, shape: tuple[int, int], size: tuple[float, float],
           **subplots: Any) -> tuple[Figure, list[Axes], bool]:
    """Where a figure function draws: ``(figure, axes, new)``.

    ``ax`` is the caller's: None (a new pyplot figure of ``size`` inches with ``shape`` =
    (rows, columns) panels, ``subplots`` passed on to ``Figure.subplots``), one Axes, or a
    sequence or array of ``rows * columns`` Axes (the panels in reading order).  ``new`` says
    whether the figure is this call's own (figure-wide decoration, a suptitle, goes only
    there).  Any other ``ax`` is a ``ValueError`` naming what the figure needs.
    """
    count = shape[0] * shape[1]
    if ax is None:
        fig = new_figure(*size)
        return fig, list(np.ravel(fig.subplots(*shape, squeeze=False, **subplots))), True
    axes = [ax] if isinstance(ax, Axes) else list(np.ravel(np.asarray(ax, dtype=object)))
    if len(axes) != count or not all(isinstance(a, Axes) for a in axes):
        raise ValueError(f"ax = {ax!r} does not fit this figure: it needs {count} matplotlib Axes"
                         f"{' (one per panel, in reading order)' if count > 1 else ''}, or None for a new figure")
    root = axes[0].get_figure(root=True)
    assert isinstance(root, Figure)  # an Axes always belongs to a figure
    return root, axes, False


def close_figure(fig: Figure) -> None:
    """Release a figure from pyplot (nothing happens to one pyplot does not hold)."""
    import matplotlib.pyplot as plt

    plt.close(fig)


def angle_colors(angles: Sequence[float]) -> dict[float, Any]:
    """Distinct colours (tab10) for the Fig. 5 angles."""
    return {float(t): f"C{i % 10}" for i, t in enumerate(angles)}


def sequence_colors(values: Sequence[float]) -> dict[float, Any]:
    """An ordered colour ramp (viridis, dark to green) for a sequence of heights."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    n = max(len(values) - 1, 1)
    return {float(t): cmap(0.8 * i / n) for i, t in enumerate(values)}


def marker_kwargs(theta: float, color: Any) -> dict[str, Any]:
    m = MARKERS.get(float(theta), "o")
    filled = m in ("+", "*")
    return dict(marker=m, color=color, markerfacecolor=color if filled else "none", markeredgecolor=color,
                linestyle="none", markersize=7 if m != "*" else 9)


def save_figure(fig: Figure, out: Path, name: str, formats: Sequence[str]) -> list[Path]:
    """Write ``out/<name>.<ext>`` for each of ``formats`` (PNG at 130 dpi; PDF and SVG vector).

    The layout (constrained) is worked out once, by the first file's drawing, and then kept for
    the other formats: it is the dearest part of drawing a figure (every tick label's extent).
    A second pass with the PDF renderer's text extents would move the panels by at most ~2 pt
    (measured on every figure of the main job, within constrained layout's 3 pt padding).
    The figure keeps its layout engine afterwards.
    """
    paths = []
    engine = fig.get_layout_engine()
    try:
        for i, ext in enumerate(formats):
            p = out / f"{name}.{ext}"
            # no creation date in the PDF, so that regenerating unchanged figures changes no file
            meta = {"CreationDate": None} if ext == "pdf" else None
            fig.savefig(p, dpi=130 if ext == "png" else None, metadata=meta)
            paths.append(p)
            if i == 0 and engine is not None:
                fig.set_layout_engine("none")  # the panels stay where the first drawing put them
    finally:
        if engine is not None:
            fig.set_layout_engine(engine)
    return paths
