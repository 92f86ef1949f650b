"""The window-boundary rule: a window lies wholly inside one manifest segment."""

from __future__ import annotations

import math

import numpy as np


def segment_bounds(start_s: float, end_s: float | None, rate_hz: float, n: int) -> tuple[int, int]:
    """Sample (or frame) index range ``[first, stop)`` of a segment: the samples whose time lies in
    ``[start_s, end_s]``, clipped to the recording's ``n`` samples."""
    first = math.ceil(start_s * rate_hz - 1e-9)
    stop = n if end_s is None else min(n, math.floor(end_s * rate_hz + 1e-9))
    return max(0, first), max(0, stop)


def window_starts(first: int, stop: int, length: int, stride: int) -> np.ndarray:
    """Starts ``first, first + stride, ...`` of every window ``[s, s + length)`` with
    ``s + length <= stop``; the tail shorter than a window is left out."""
    if stop - first < length:
        return np.zeros(0, dtype=np.int64)
    return np.arange(first, stop - length + 1, stride, dtype=np.int64)
