"""Smooth random signals shared by the wearable and camera generators."""

from __future__ import annotations

import numpy as np


def _kernel(tau: float) -> np.ndarray:
    tau = max(float(tau), 1e-3)
    half = int(np.ceil(3 * tau))
    t = np.arange(-half, half + 1)
    k = np.exp(-0.5 * (t / tau) ** 2)
    return k / k.sum()


def _valid_conv(x: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``np.convolve(x[:, d], k, "valid")`` for every column, by FFT when the kernel is long."""
    if len(k) <= 64:
        return np.stack([np.convolve(x[:, d], k, mode="valid") for d in range(x.shape[1])], axis=1)
    n = x.shape[0] + len(k) - 1
    size = 1 << (n - 1).bit_length()
    full = np.fft.irfft(np.fft.rfft(x, size, axis=0) * np.fft.rfft(k, size)[:, None], size, axis=0)
    return full[len(k) - 1 : x.shape[0]]


def smooth_noise(rng: np.random.Generator, n: int, dims: int, tau_samples: float) -> np.ndarray:
    """(n, dims) Gaussian noise smoothed over about ``tau_samples``, rescaled to unit variance."""
    if n == 0:
        return np.zeros((0, dims))
    k = _kernel(tau_samples)
    pad = len(k) // 2
    x = rng.standard_normal((n + 2 * pad, dims))
    return _valid_conv(x, k) / np.sqrt((k**2).sum())


def lowpass(x: np.ndarray, tau_samples: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with edge padding (smooth transitions between bouts)."""
    if len(x) == 0:
        return x
    k = _kernel(tau_samples)
    pad = len(k) // 2
    flat = x.reshape(len(x), -1)
    padded = np.pad(flat, ((pad, pad), (0, 0)), mode="edge")
    return _valid_conv(padded, k).reshape(x.shape)


def bouts(rng: np.random.Generator, n: int, modes: list, probs: list[float], mean_len: float, min_len: int) -> list[tuple[int, int, object]]:
    """Split ``n`` samples into bouts ``(start, stop, mode)`` of exponential length."""
    out = []
    i = 0
    p = np.asarray(probs, dtype=float)
    p = p / p.sum()
    while i < n:
        length = max(min_len, int(rng.exponential(mean_len)))
        mode = modes[rng.choice(len(modes), p=p)]
        out.append((i, min(n, i + length), mode))
        i += length
    return out


def bursts(rng: np.random.Generator, n: int, rate_per_sample: float, width: float, dims: int) -> np.ndarray:
    """(n, dims) sum of Gaussian pulses at Poisson times with random directions and sizes."""
    out = np.zeros((n, dims))
    k = rng.poisson(rate_per_sample * n)
    if k == 0 or n == 0:
        return out
    t = np.arange(n)
    for c in rng.uniform(0, n, k):
        w = width * rng.uniform(0.6, 1.6)
        lo, hi = int(max(0, c - 3 * w)), int(min(n, c + 3 * w + 1))
        shape = np.exp(-0.5 * ((t[lo:hi] - c) / w) ** 2)
        out[lo:hi] += shape[:, None] * rng.normal(0, 1, dims) * rng.uniform(0.5, 1.5)
    return out
