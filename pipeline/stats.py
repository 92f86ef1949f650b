"""Confidence intervals from episode counts: Wilson for rates, Student t for means.

No scipy: the t quantile is found by bisection on a numerically integrated density, exact to
well below the precision any table prints.
"""

from __future__ import annotations

import functools
import math
from statistics import NormalDist

import numpy as np


def z_quantile(level: float) -> float:
    """Two-sided standard normal quantile for ``level`` (1.96 for 0.95)."""
    return NormalDist().inv_cdf(0.5 + level / 2)


def _t_cdf_upper_half(x: float, df: float, intervals: int = 2000) -> float:
    """P(0 <= T <= x) for x >= 0, by Simpson's rule."""
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)
    xs = np.linspace(0.0, x, intervals + 1)
    ys = np.exp(log_c - (df + 1) / 2 * np.log1p(xs * xs / df))
    h = x / intervals
    return float(h / 3 * (ys[0] + ys[-1] + 4 * ys[1:-1:2].sum() + 2 * ys[2:-1:2].sum()))


@functools.lru_cache(maxsize=256)
def t_quantile(level: float, df: float) -> float:
    """Two-sided Student t quantile for ``level`` with ``df`` degrees of freedom.

    Cached: a report asks for a few (level, df) pairs hundreds of times (one per table cell), and
    each bisection integrates the density 60 times (~5 ms)."""
    if df <= 0:
        return math.nan
    if df > 1000:  # indistinguishable from the normal at printed precision
        return z_quantile(level)
    target = level / 2
    lo, hi = 0.0, 1.0
    while _t_cdf_upper_half(hi, df) < target:
        hi *= 2
    for _ in range(60):
        mid = (lo + hi) / 2
        if _t_cdf_upper_half(mid, df) < target:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def wilson(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a proportion (``nan`` bounds when ``n`` is 0).

    Wilson rather than the normal approximation: it stays inside [0, 1] and is honest for rates
    near 0 or 1 and for the small per-activity counts of a quick run.
    """
    if n <= 0:
        return math.nan, math.nan
    z = z_quantile(level)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # at 0 or n successes the bound is exactly 0 or 1: computed, it came out 2e-17 for some n,
    # which a report then printed with four decimals where the others have one
    return (0.0 if successes <= 0 else max(0.0, centre - half),
            1.0 if successes >= n else min(1.0, centre + half))


def mean_ci(values: np.ndarray, level: float = 0.95, *, rate: bool = False) -> tuple[float, float, float]:
    """Mean and its Student t interval (``nan`` bounds with fewer than two finite values);
    ``rate``: the values are rates in %, and the interval is held to 0-100
    (:func:`clip_rate_interval`)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan
    half = t_quantile(level, x.size - 1) * float(x.std(ddof=1)) / math.sqrt(x.size)
    if rate:
        return mean, *clip_rate_interval(mean, mean - half, mean + half)
    return mean, mean - half, mean + half


def ratio_ci(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """mean(a) / mean(b) over paired values and its delta-method t interval: the share of a
    reward gap (b = high - low per hand-over) that a method closes (a = method - low) on the
    same hand-overs. ``nan`` where fewer than two pairs are finite or mean(b) is not above 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    if a.size < 2 or not b.mean() > 0:
        return math.nan, math.nan, math.nan
    r = float(a.mean() / b.mean())
    half = t_quantile(level, a.size - 1) * float(np.std(a - r * b, ddof=1)) / math.sqrt(a.size) / float(b.mean())
    return r, r - half, r + half


def clip_rate_interval(mean: float, lo: float, hi: float) -> tuple[float, float]:
    """A rate's (%) t interval held to 0-100 and around its mean: with 2 seeds t is 12.7, and
    the interval of two rates near 100 ran past 100 (and of 50 and 100 below 0). The one rule
    for the report's over-seeds columns and the sweep's summary and figures."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    return min(max(lo, 0.0), mean), max(min(hi, 100.0), mean)

