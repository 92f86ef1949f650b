"""Window features for ``[ar] model = "gb"``: a window's statistics, computed in torch so the
model file's trees and the features they split on travel together (no scikit-learn at
prediction time).

Wearable windows (1024 x, y, z samples at 32 Hz) give the 52 features of the feature baselines
in docs/activity_recognition.md: per axis and the magnitude, mean, standard deviation, 10/50/90th
percentiles and the log power in 8 equal bands of 0-16 Hz. Camera windows (100 frames x 36 joint
coordinates) give per coordinate the mean, standard deviation, 10/50/90th percentiles and the
mean absolute change between frames (216).
"""

from __future__ import annotations

import torch
from approach_rl.ingest.config import WEARABLE_RATE_HZ

BANDS = 8
"""Equal power bands between 0 Hz (exclusive) and the Nyquist rate (16 Hz) per wearable channel."""
QUANTILES = (0.1, 0.5, 0.9)
BATCH = 4096
"""Windows per computation: a wearable window's sort and FFT hold ~100 kB in float64."""


def _quantiles(sig: torch.Tensor) -> list[torch.Tensor]:
    """numpy's default (linear) percentiles over dim 1, without torch.quantile's size limit."""
    s, n = sig.sort(dim=1).values, sig.shape[1]
    out = []
    for q in QUANTILES:
        pos = q * (n - 1)
        lo = int(pos)
        hi = min(lo + 1, n - 1)
        out.append(s[:, lo] + (pos - lo) * (s[:, hi] - s[:, lo]))
    return out


def window_features(x: torch.Tensor, accelerometer: bool) -> torch.Tensor:
    """(N, samples, values per sample) windows -> float64 (N, features), in batches; see the
    module text."""
    if not len(x):  # the feature count, from one blank window
        return _features(x.new_zeros((1, *x.shape[1:])), accelerometer)[:0]
    return torch.cat([_features(x[i:i + BATCH], accelerometer) for i in range(0, len(x), BATCH)])


def _features(x: torch.Tensor, accelerometer: bool) -> torch.Tensor:
    sig = x.to(torch.float64)
    if accelerometer:
        sig = torch.cat([sig, torch.linalg.vector_norm(sig, dim=2, keepdim=True)], dim=2)
    stats = [sig.mean(1), sig.std(1, unbiased=False), *_quantiles(sig)]
    if not accelerometer:
        return torch.cat([*stats, (sig[:, 1:] - sig[:, :-1]).abs().mean(1)], dim=1)
    power = torch.fft.rfft(sig - sig.mean(1, keepdim=True), dim=1).abs() ** 2
    freq = torch.fft.rfftfreq(sig.shape[1], 1 / WEARABLE_RATE_HZ, dtype=torch.float64)
    edges = torch.linspace(0, WEARABLE_RATE_HZ / 2, BANDS + 1, dtype=torch.float64)
    bands = [torch.log1p(power[:, (freq > lo) & (freq <= hi)].sum(1))
             for lo, hi in zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True)]
    return torch.cat(stats + bands, dim=1)
