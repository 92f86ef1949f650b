"""The input standardisation every recognizer family carries inside itself."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

CHUNK_WINDOWS = 4096
"""Windows per pass when fitting the standardisation: a float64 copy of 80k paper-size windows
at once would not fit in memory."""


class Standardised(nn.Module):
    """A net whose input is standardised per feature by buffers saved with its weights: a model
    file carries the fit windows' mean and scale, so inference needs nothing else.

    A family that reads something computed from the window (the LSTM's step summaries) says so
    in :meth:`net_inputs`; the buffers standardise that."""

    def __init__(self, n_features: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(n_features))
        self.register_buffer("scale", torch.ones(n_features))

    def net_inputs(self, x: torch.Tensor) -> torch.Tensor:
        """What the standardisation applies to, from sequences ``x`` (N, steps, features)."""
        return x

    def set_standardisation(self, mean: np.ndarray, scale: np.ndarray) -> None:
        self.mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.scale.copy_(torch.as_tensor(np.maximum(scale, 1e-6), dtype=torch.float32))

    def fit_standardisation(self, X: np.ndarray) -> None:
        """Per-feature mean and standard deviation of :meth:`net_inputs` over windows and steps,
        of the fit windows only (the test fold must not inform it)."""
        total = sq = None
        count = 0
        with torch.no_grad():
            for start in range(0, len(X), CHUNK_WINDOWS):
                z = self.net_inputs(torch.as_tensor(X[start : start + CHUNK_WINDOWS], dtype=torch.float32))
                z = z.reshape(-1, z.shape[-1]).double()
                total = z.sum(0) if total is None else total + z.sum(0)
                sq = (z * z).sum(0) if sq is None else sq + (z * z).sum(0)
                count += len(z)
        mean = (total / count).numpy()
        self.set_standardisation(mean, np.sqrt(np.maximum((sq / count).numpy() - mean**2, 0.0)))
