"""The recognizer network (two stacked LSTMs and a softmax layer, Sect. 3.3.1), its model file,
and :class:`Recognizer`, the object other stages use for inference on new windows."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from approach_rl import atomic, errors
from approach_rl.ar.config import SUMMARY_BANDS, WHERE_IT_RUNS
from approach_rl.ar.data import as_sequence, input_floats
from approach_rl.ar.standardised import Standardised
from torch import nn

FORMAT = "approach-rl/ar-recognizer"
VERSION = 1
INFERENCE_BATCH = 1024
"""Windows per forward pass at inference: large enough to amortise Python overhead, small
enough that a 1024-step reading stays well under a GiB of activations."""


def step_summary(x: torch.Tensor) -> torch.Tensor:
    """Wearable sequences (N, steps, 3k: k samples of x, y, z per step) -> (N, steps, 36): per
    axis and the magnitude, the step's mean, standard deviation, minimum, maximum, mean absolute
    change and log power in four equal bands of 0-16 Hz (the mean removed)."""
    n, steps, f = x.shape
    xyz = x.reshape(n, steps, f // 3, 3)
    sig = torch.cat([xyz, xyz.norm(dim=3, keepdim=True)], dim=3)  # (N, steps, k, 4)
    centred = sig - sig.mean(2, keepdim=True)
    power = torch.fft.rfft(centred, dim=2).abs() ** 2  # bin 0 is the removed mean
    edges = np.linspace(1, power.shape[2], SUMMARY_BANDS + 1).round().astype(int)
    bands = [torch.log1p(power[:, :, lo:hi].sum(2)) for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    change = (sig[:, :, 1:] - sig[:, :, :-1]).abs().mean(2)
    return torch.cat([sig.mean(2), centred.square().mean(2).sqrt(), sig.amin(2), sig.amax(2), change, *bands], dim=2)


SUMMARY_FEATURES = 4 * (5 + SUMMARY_BANDS)


class ArNet(Standardised):
    """Standardise per input feature, LSTM(u1) -> LSTM(u2) -> the steps' mean (or the last
    step) -> linear logits.

    ``summary``: the LSTM reads each step's :func:`step_summary` instead of its samples
    (``[ar] wearable_reading``), standardised and then batch-normalised (no learned scale):
    normalising each training batch of augmented windows by its own statistics generalised
    to unseen participants better than the fitted standardisation alone (grouped folds, WISDM
    80.3 -> 84.2%, DSADS 66.4 -> 70.0%; docs/activity_recognition.md). The softmax is applied
    by the loss in training and by :meth:`Recognizer.predict_proba`.
    """

    family = "lstm"

    def __init__(self, n_features: int, units: tuple[int, int], n_classes: int, *,
                 summary: bool = False, output: str = "last") -> None:
        if output not in ("mean", "last"):
            raise ValueError(f"output: expected mean or last, got {output!r}")
        width = SUMMARY_FEATURES if summary else n_features
        super().__init__(width)
        self.summary, self.output = summary, output
        self.norm = nn.BatchNorm1d(width, affine=False) if summary else None
        self.lstm1 = nn.LSTM(width, units[0], batch_first=True)
        self.lstm2 = nn.LSTM(units[0], units[1], batch_first=True)
        self.head = nn.Linear(units[1], n_classes)

    def net_inputs(self, x: torch.Tensor) -> torch.Tensor:
        return step_summary(x) if self.summary else x

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = (self.net_inputs(x) - self.mean) / self.scale
        if self.norm is not None:
            z = self.norm(z.transpose(1, 2)).transpose(1, 2)
        h, _ = self.lstm1(z)
        h, _ = self.lstm2(h)
        return self.head(h.mean(1) if self.output == "mean" else h[:, -1])

    def init_weights(self, generator: torch.Generator) -> None:
        """Keras' LSTM defaults (the paper's likely framework): Glorot-uniform input weights,
        orthogonal recurrent weights, zero biases but 1 on the forget gate."""
        for lstm in (self.lstm1, self.lstm2):
            hidden = lstm.hidden_size
            nn.init.xavier_uniform_(lstm.weight_ih_l0, generator=generator)
            for gate in range(4):
                nn.init.orthogonal_(lstm.weight_hh_l0[gate * hidden : (gate + 1) * hidden], generator=generator)
            with torch.no_grad():
                lstm.bias_ih_l0.zero_()
                lstm.bias_hh_l0.zero_()
                lstm.bias_ih_l0[hidden : 2 * hidden] = 1.0  # torch gate order: i, f, g, o
        nn.init.xavier_uniform_(self.head.weight, generator=generator)
        nn.init.zeros_(self.head.bias)

    def arch(self) -> dict:
        return {"units": [self.lstm1.hidden_size, self.lstm2.hidden_size], "summary": self.summary,
                "output": self.output}


MODELS = ("lstm", "cnn", "gb")
"""Recognizer families (``[ar] model``): the paper's two stacked LSTMs, a 1D CNN (ar/cnn.py),
or window features and gradient-boosted trees (ar/trees.py)."""
ARCH_KEYS = ("units", "channels", "summary", "output", "trees", "nodes", "depth", "accelerometer")
"""What a model file stores of its net's sizes (``net.arch()``), per family a subset."""


def build_net(model: str, n_features: int, arch: dict[str, Any], n_classes: int) -> nn.Module:
    """The network of family ``model`` with the sizes in ``arch`` (``units``, ``summary`` and
    ``output`` for the LSTM, ``channels`` for the CNN, ``trees``, ``nodes``, ``depth`` and
    ``accelerometer`` for the trees), untrained."""
    if model == "lstm":
        # files written before the step summaries existed hold a samples reading, last step
        return ArNet(n_features, tuple(arch["units"]), n_classes, summary=bool(arch.get("summary", False)),
                     output=str(arch.get("output", "last")))
    if model == "cnn":
        from approach_rl.ar.cnn import CnnNet

        return CnnNet(n_features, int(arch["channels"]), n_classes)
    if model == "gb":
        from approach_rl.ar.trees import TreeNet

        return TreeNet(int(arch["trees"]), int(arch["nodes"]), int(arch["depth"]), n_classes, bool(arch["accelerometer"]))
    raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {model!r}")


def predict_logits(net: nn.Module, X: np.ndarray | torch.Tensor, device: torch.device, batch: int = INFERENCE_BATCH) -> np.ndarray:
    """Logits for sequences ``X`` (N, steps, features), in batches, in eval mode."""
    net.eval()
    out = []
    with torch.inference_mode():
        for start in range(0, len(X), batch):
            xb = torch.as_tensor(X[start : start + batch], dtype=torch.float32).to(device)
            out.append(net(xb).float().cpu().numpy())
    if not out:
        return np.zeros((0, n_outputs(net)), dtype=np.float32)
    return np.concatenate(out)


def n_outputs(net: nn.Module) -> int:
    """Classes a recognizer net scores."""
    return int(getattr(net, "n_classes", None) or net.head.out_features)


def softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=1, keepdims=True)
    e = np.exp(z)
    return (e / e.sum(axis=1, keepdims=True)).astype(np.float32)


class Recognizer:
    """A trained recognizer for one modality, loaded by :func:`load_recognizer`.

    Attributes: ``activities`` (class names, the columns of ``predict_proba``), ``modality``,
    ``config`` (the resolved ``[ar]`` table it was trained with, a dict), ``steps`` and
    ``features`` (its input reading), ``info`` (training facts: epochs, windows, check vectors).
    """

    def __init__(self, net: nn.Module, *, modality: str, activities: tuple[str, ...], config: dict[str, Any],
                 steps: int, features: int, info: dict[str, Any] | None = None, device: str | torch.device = "cpu") -> None:
        self.net = net.to(device).eval()
        self.modality = modality
        self.activities = tuple(activities)
        self.config = dict(config)
        self.steps = steps
        self.features = features
        self.info = dict(info or {})
        self.device = torch.device(device)
        self.model = net.family

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Class probabilities, float32 (N, n_activities), for windows ``X``: flat as ingest
        writes them (N, 3072 or 3600) or already read as (N, steps, features)."""
        X = np.asarray(X, dtype=np.float32)
        if X.ndim == 1:
            X = X[None]
        return softmax(predict_logits(self.net, as_sequence(X, self.steps, self.features), self.device))

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Most probable activity index per window."""
        return self.predict_proba(X).argmax(axis=1)

    def save(self, path: Path) -> Path:
        """Write the model file atomically (weights, config, reading, activity names). The plain
        values go through JSON first, so the bytes do not depend on which of them were one
        shared object (pickle writes a shared string once; see ``policy.net.save_policy``)."""
        plain = json.loads(json.dumps({
            "format": FORMAT,
            "version": VERSION,
            "modality": self.modality,
            "activities": list(self.activities),
            "config": self.config,
            "steps": self.steps,
            "features": self.features,
            "model": self.model,
            **self.net.arch(),
            "info": self.info,
        }))
        blob = {**plain, "state_dict": {k: v.detach().cpu() for k, v in self.net.state_dict().items()}}
        atomic.write_torch(path, blob)
        return Path(path)


def load_recognizer(path: str | Path, *, device: str = "cpu", expect_config: dict[str, Any] | None = None) -> Recognizer:
    """Load ``models/ar_<modality>.pt`` for inference.

    A file that is not a recognizer, from another format version, or (when ``expect_config``
    is given) trained with a different ``[ar]`` config raises an error saying what to rerun.
    """
    path = Path(path)
    if not path.exists():
        raise errors.missing(path, "train-ar")
    blob = atomic.read_torch(path, "an activity recognizer saved by `approach-rl train-ar`")
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise errors.InputError(f"{path}: expected an activity recognizer saved by `approach-rl train-ar`, got another kind of file")
    if blob.get("version") != VERSION:
        raise errors.InputError(f"{path}: expected recognizer format version {VERSION}, got {blob.get('version')}: rerun `approach-rl train-ar --force`")
    modality, steps, features = blob["modality"], int(blob["steps"]), int(blob["features"])
    if steps * features != input_floats(modality):
        raise errors.InputError(f"{path}: expected a reading of {input_floats(modality)} floats for {modality}, got {steps} x {features}")
    if expect_config is not None:
        changed = sorted(k for k in set(expect_config) | set(blob["config"])
                         if k not in WHERE_IT_RUNS and expect_config.get(k) != blob["config"].get(k))
        if changed:
            raise errors.InputError(f"{path}: trained with a different [ar] config ({', '.join(changed)} differ): rerun `approach-rl train-ar`")
    model = blob.get("model", "lstm")  # files written before [ar] model existed hold an LSTM
    if model not in MODELS:
        raise errors.InputError(f"{path}: expected a recognizer of kind {' or '.join(MODELS)}, got {model!r}: rerun `approach-rl train-ar --force`")
    arch = {k: blob[k] for k in ARCH_KEYS if k in blob}
    try:
        net = build_net(model, features, arch, len(blob["activities"]))
        net.load_state_dict(blob["state_dict"])
        if model == "gb":
            net.check(steps, features)
    except (KeyError, RuntimeError, ValueError) as exc:
        raise errors.InputError(f"{path}: weights do not match the stored {model} sizes {arch}: {str(exc).splitlines()[0]}") from None
    return Recognizer(net, modality=modality, activities=tuple(blob["activities"]), config=blob["config"],
                      steps=steps, features=features, info=blob.get("info", {}), device=device)
