"""A 1D convolutional recognizer (``[ar] model = "cnn"``), an alternative to the paper's LSTM.

It reads a window at full time resolution, one step per sample (1024 x 3 wearable, 100 x 36
camera), and keeps the LSTM's contract: per-feature standardisation in buffers fitted on the
training windows, logits from ``forward``, a ``head`` linear layer, weights that load with
``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import torch
from approach_rl.ar.standardised import Standardised
from torch import nn

KERNEL = 7
"""Temporal kernel of every convolution. The first has stride 2 and each of the first two
blocks max-pools by 4, so at 32 Hz the last block's positions each see about 8 s of motion."""


class CnnNet(Standardised):
    """Standardise per input feature, three Conv1d-BatchNorm-ReLU blocks (the first with stride
    2 and half the width; max-pool 4 after the first two), global average and max pooling over
    time, then linear logits. ``channels``: width of the last two blocks (``[ar] cnn_channels``).

    The stride and the narrow first block keep it near the LSTM's cost on a CPU: a 1024 x 3
    window at full width everywhere trained about 7x slower than the 32 x 96 LSTM reading.
    """

    family = "cnn"

    def __init__(self, n_features: int, channels: int, n_classes: int) -> None:
        super().__init__(n_features)
        layers: list[nn.Module] = []
        width = n_features
        for i, out in enumerate((max(1, channels // 2), channels, channels)):
            layers += [nn.Conv1d(width, out, KERNEL, stride=2 if i == 0 else 1, padding=KERNEL // 2, bias=False),
                       nn.BatchNorm1d(out), nn.ReLU()]
            if i < 2:
                layers.append(nn.MaxPool1d(4, ceil_mode=True))
            width = out
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(2 * channels, n_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.body(((x - self.mean) / self.scale).transpose(1, 2))  # (N, C, T)
        return self.head(torch.cat([h.mean(dim=2), h.amax(dim=2)], dim=1))

    def init_weights(self, generator: torch.Generator) -> None:
        """He-normal convolutions, Glorot-uniform head, zero biases; drawn from ``generator``."""
        for m in self.body:
            if isinstance(m, nn.Conv1d):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu", generator=generator)
        nn.init.xavier_uniform_(self.head.weight, generator=generator)
        nn.init.zeros_(self.head.bias)

    def arch(self) -> dict:
        return {"channels": self.head.in_features // 2}
