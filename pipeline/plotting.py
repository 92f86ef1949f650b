"""The one way a stage draws a PNG: a matplotlib ``Figure`` of its own, written atomically.

No pyplot: a figure made from ``matplotlib.figure.Figure`` touches no global backend (a user's
notebook keeps its own), needs no ``close`` and no display, and draws as fast (measured the same
to 0.1 s on the four-panel training curves). matplotlib is imported by the commands that draw
only: its import is 0.6-1 s of a CLI start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from approach_rl import atomic


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: Any) -> tuple[Any, Any]:
    """``(figure, axes)`` as ``pyplot.subplots`` returns them."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save(fig: Any, target: Path, *, dpi: int = 110, tight: bool = True) -> Path:
    """``target`` as a PNG; ``tight`` crops it to what was drawn."""
    with atomic.atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight" if tight else None)
    return Path(target)


def ordered_color(i: int, n: int) -> tuple[float, float, float, float]:
    """Colour ``i`` of ``n`` ordered values (step sizes, distance zones) on one perceptually
    ordered, colour-blind-safe scale (viridis, its pale yellow end left out)."""
    from matplotlib import colormaps

    return colormaps["viridis"](0.85 * i / max(1, n - 1))
