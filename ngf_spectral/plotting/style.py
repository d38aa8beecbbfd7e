"""Shared look of the figures: sizes, colours, the paper's Fig. 5 markers, saving."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

__all__ = ["MARKERS", "new_figure", "angle_colors", "sequence_colors", "marker_kwargs", "save_figure"]

#: Fig. 5 markers, as in the paper: 22.5 (+), 24 (square), 25.5 (circle),
#: 27 (triangle up), 28.5 (triangle down), 30 (*).
MARKERS: dict[float, str] = {22.5: "+", 24.0: "s", 25.5: "o", 27.0: "^", 28.5: "v", 30.0: "*"}


def new_figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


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
    paths = []
    for ext in formats:
        p = out / f"{name}.{ext}"
        # no creation date in the PDF, so that regenerating unchanged figures changes no file
        meta = {"CreationDate": None} if ext == "pdf" else None
        fig.savefig(p, dpi=130 if ext == "png" else None, metadata=meta)
        paths.append(p)
    return paths
