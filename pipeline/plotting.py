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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)  # the PNG's own canvas, so label_points can measure text before saving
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


_LABEL_OFFSETS = ((4, 4), (4, -4), (-4, 4), (-4, -4), (0, 8), (0, -8), (10, 12), (10, -12),
                  (-10, 12), (-10, -12), (4, 20), (4, -20), (-4, 20), (-4, -20), (18, 0), (-18, 0))
"""Where a label may sit, in points from its point (right/left, above/below), tried in order."""


def label_points(ax: Any, points: list[tuple[float, float]], texts: list[str], *,
                 colors: list[Any] | None = None, fontsize: float = 8, marker_px: float = 5.0) -> list[Any]:
    """Annotate each point with its text where it overlaps no earlier label, no point's marker
    and stays inside the axes: the first free place of :data:`_LABEL_OFFSETS`, else the least
    covered one; the axes' legend, drawn first, counts as taken. Points that end alike (Bayes and the oracle, P2 beside them) get labels side
    by side instead of printed over each other. Call it after everything that sets the axes'
    limits is drawn: the places are measured in the figure's pixels."""
    from matplotlib.transforms import Bbox

    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    ax.autoscale_view()
    frame = ax.get_window_extent(renderer)
    px = ax.transData.transform(points) if points else []
    taken = [Bbox.from_bounds(x - marker_px, y - marker_px, 2 * marker_px, 2 * marker_px) for x, y in px]
    if ax.get_legend() is not None:
        taken.append(ax.get_legend().get_window_extent(renderer))

    def covered(box: Any) -> float:
        area = sum(max(0.0, min(box.x1, o.x1) - max(box.x0, o.x0)) * max(0.0, min(box.y1, o.y1) - max(box.y0, o.y0))
                   for o in taken)
        outside = box.width * box.height - max(0.0, min(box.x1, frame.x1) - max(box.x0, frame.x0)) * max(
            0.0, min(box.y1, frame.y1) - max(box.y0, frame.y0))
        return area + 4 * outside  # a label cut by the frame is worse than one touching another

    drawn = []
    for i, (xy, text) in enumerate(zip(points, texts, strict=True)):
        best: tuple[float, Any, Any] | None = None
        for dx, dy in _LABEL_OFFSETS:
            ann = ax.annotate(text, xy, xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                              color=None if colors is None else colors[i],
                              ha="left" if dx >= 0 else "right", va="bottom" if dy >= 0 else "top")
            box = ann.get_window_extent(renderer).padded(1.0)  # a pixel apart, not touching
            cost = covered(box)
            if best is None or cost < best[0]:
                if best is not None:
                    best[1].remove()
                best = (cost, ann, box)
            else:
                ann.remove()
            if cost == 0:
                break
        taken.append(best[2])
        drawn.append(best[1])
    return drawn
