"""The one way a stage draws a PNG: a matplotlib ``Figure`` of its own, written atomically.

No pyplot: a figure made from ``matplotlib.figure.Figure`` touches no global backend (a user's
notebook keeps its own), needs no ``close`` and no display, and draws as fast (measured the same
to 0.1 s on the four-panel training curves). matplotlib is imported by the commands that draw
only: its import is 0.6-1 s of a CLI start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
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


MARKER_PX = 4.0
"""Half the box a point's marker takes, in pixels: the figures' dots are 5-6 points across."""


def label_points(ax: Any, points: list[tuple[float, float]], texts: list[str], *,
                 colors: list[Any] | None = None, fontsize: float = 8) -> list[Any]:
    """Annotate each point with its text where it overlaps no earlier label, no point's marker
    and stays inside the axes: the first free place of :data:`_LABEL_OFFSETS`, else the least
    covered one; the axes' legend, drawn first, counts as taken. Points that end alike (Bayes and the oracle, P2 beside them) get labels side
    by side instead of printed over each other. Call it after everything that sets the axes'
    limits is drawn: the places are measured in the figure's pixels."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    ax.autoscale_view()
    frame = ax.get_window_extent(renderer)
    px = ax.transData.transform(points) if points else []
    # boxes as rows (x0, y0, x1, y1): the markers, the legend, then each label placed
    r = MARKER_PX
    taken = [(x - r, y - r, x + r, y + r)
             for x, y in px if np.isfinite(x) and np.isfinite(y)]
    if ax.get_legend() is not None:
        taken.append(tuple(ax.get_legend().get_window_extent(renderer).extents))

    def covered(boxes: np.ndarray, others: np.ndarray) -> np.ndarray:
        """Per candidate box, the area it shares with the others, plus 4x its area outside
        the frame (a label cut by the frame is worse than one touching another)."""
        def overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            w = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
            h = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
            return (np.clip(w, 0, None) * np.clip(h, 0, None)).sum(axis=1)
        area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
        return overlap(boxes, others) + 4 * (area - overlap(boxes, frame_box))

    frame_box = np.array([frame.extents])
    scale = fig.dpi / 72.0  # the offsets are in points, the boxes in pixels
    offsets = np.array(_LABEL_OFFSETS, dtype=float)
    drawn = []
    for i, (xy, text) in enumerate(zip(points, texts, strict=True)):
        ann = ax.annotate(text, xy, xytext=_LABEL_OFFSETS[0], textcoords="offset points", fontsize=fontsize,
                          color=None if colors is None else colors[i], ha="left", va="bottom")
        drawn.append(ann)
        if not np.all(np.isfinite(xy)):  # not drawn: it must not count as covering the rest
            continue
        # measured once: each place is the same box moved and aligned to its side of the point
        size = ann.get_window_extent(renderer)
        (x, y), w, h = px[i], size.width, size.height
        x0 = x + offsets[:, 0] * scale - np.where(offsets[:, 0] < 0, w, 0.0)
        y0 = y + offsets[:, 1] * scale - np.where(offsets[:, 1] < 0, h, 0.0)
        boxes = np.stack([x0 - 1, y0 - 1, x0 + w + 1, y0 + h + 1], axis=1)  # a pixel apart
        cost = covered(boxes, np.array(taken).reshape(-1, 4))
        free = np.flatnonzero(cost == 0)
        k = int(free[0]) if free.size else int(np.argmin(cost))  # the first free place, in order
        dx, dy = _LABEL_OFFSETS[k]
        ann.xyann = (dx, dy)
        ann.set_ha("left" if dx >= 0 else "right")
        ann.set_va("bottom" if dy >= 0 else "top")
        taken.append(tuple(boxes[k]))
    return drawn
