"""Tiny windowed datasets in ingest's h5 format (docs/architecture.md), for the AR tests."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.ar.config import ArConfig
from approach_rl.ar.data import SHAPE


def write_windows(path: Path, modality: str, *, participants: int = 5, per_class: int = 4,
                  seed: int = 0, activities: tuple[str, ...] = ACTIVITIES) -> Path:
    """``participants`` x activities x ``per_class`` windows; each activity a sine of its own
    frequency plus noise, so a small LSTM learns it in a few epochs."""
    rng = np.random.default_rng(seed)
    samples, width = SHAPE[modality]
    t = np.arange(samples)[:, None]
    X, y, part = [], [], []
    for p in range(participants):
        for c in range(len(activities)):
            for _ in range(per_class):
                phase = rng.uniform(0, 2 * np.pi, size=width)
                signal = np.sin(2 * np.pi * (c + 1) * t / samples * 4 + phase) * (1 + 0.3 * c)
                X.append((signal + 0.3 * rng.standard_normal((samples, width))).reshape(-1))
                y.append(c)
                part.append(f"P{p + 1:02d}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.create_dataset("X", data=np.asarray(X, dtype=np.float32))
        f.create_dataset("y", data=np.asarray(y, dtype=np.int64))
        f.create_dataset("participant", data=np.asarray(part, dtype=object), dtype=h5py.string_dtype("utf-8"))
        f.create_dataset("recording", data=np.asarray([f"{q}_{modality}" for q in part], dtype=object),
                         dtype=h5py.string_dtype("utf-8"))
        f.create_dataset("start_s", data=np.zeros(len(y)))
        f.attrs["activities"] = list(activities)
        f.attrs["config"] = json.dumps({})
        f.attrs["source_hashes"] = json.dumps({})
    return path


def write_both(processed: Path, **kw) -> None:
    write_windows(processed / "wearable.h5", "wearable", **kw)
    write_windows(processed / "camera.h5", "camera", seed=1, **kw)


def tiny_config(**changes) -> ArConfig:
    """A config that trains in about a second per modality."""
    base = dict(wearable_steps=16, camera_steps=10, units=(8, 6), epochs_max=3, patience_epochs=1,
                batch_size=16, folds=3, cpu_threads=1, device="cpu")
    return ArConfig(**{**base, **changes})
