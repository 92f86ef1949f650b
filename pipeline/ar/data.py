"""Reading ingest's windowed datasets and turning a flat window into an LSTM sequence."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from approach_rl import errors
from approach_rl.hdf5 import open_h5

SHAPE: dict[str, tuple[int, int]] = {"wearable": (1024, 3), "camera": (100, 36)}
"""Per modality: samples (frames) per window and floats per sample, sample-major in ``X``
(docs/architecture.md): 1024 E4 samples x (x, y, z), 100 frames x 18 joints x (x, y)."""


@dataclass(frozen=True)
class Windows:
    """One modality's windows, as ingest wrote them."""

    path: Path
    modality: str
    X: np.ndarray
    """float32 (N, floats per window)."""
    y: np.ndarray
    """int64 (N,) activity index into ``activities``."""
    participant: np.ndarray
    """str (N,)."""
    activities: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.y)


def input_floats(modality: str) -> int:
    samples, per_sample = SHAPE[modality]
    return samples * per_sample


def reading(modality: str, steps: int) -> tuple[int, int]:
    """``(steps, features per step)`` for a modality, or a ValueError naming the valid steps.

    A step holds whole consecutive samples, so ``steps`` must divide the samples per window.
    """
    samples, per_sample = SHAPE[modality]
    if steps < 1 or samples % steps:
        valid = [d for d in range(1, samples + 1) if samples % d == 0]
        raise ValueError(
            f"{modality}_steps: expected a divisor of {samples} ({', '.join(map(str, valid))}), got {steps}"
        )
    return steps, samples // steps * per_sample


def as_sequence(X: np.ndarray, steps: int, features: int) -> np.ndarray:
    """Flat sample-major windows (N, steps*features) -> (N, steps, features), without copying."""
    if X.ndim == 3:
        if X.shape[1:] != (steps, features):
            raise ValueError(f"expected windows of shape (N, {steps}, {features}), got {X.shape}")
        return X
    if X.ndim != 2 or X.shape[1] != steps * features:
        raise ValueError(f"expected windows of shape (N, {steps * features}), got {X.shape}")
    return X.reshape(len(X), steps, features)


def _strings(ds: h5py.Dataset) -> np.ndarray:
    if h5py.check_string_dtype(ds.dtype) is not None:
        return np.asarray(ds.asstr()[()], dtype=object).astype(str)
    return np.asarray(ds[()]).astype(str)


def _activities(f: h5py.File, path: Path) -> tuple[str, ...]:
    raw = f.attrs.get("activities")
    if raw is None:
        raise errors.InputError(f"{path}: expected an 'activities' attribute, got none: rerun `approach-rl ingest`")
    if isinstance(raw, (str, bytes)):
        import json

        raw = json.loads(raw)
    return tuple(a.decode() if isinstance(a, bytes) else str(a) for a in raw)


def load_windows(path: Path, modality: str) -> Windows:
    """Read and check ``wearable.h5`` or ``camera.h5``; bad or missing files raise errors that
    say which command to run."""
    path = Path(path)
    if not path.exists():
        raise errors.missing(path, "ingest")
    with open_h5(path, "ingest") as f:
        for key in ("X", "y", "participant"):
            if key not in f:
                raise errors.InputError(f"{path}: expected a dataset '{key}', got none: rerun `approach-rl ingest`")
        activities = _activities(f, path)
        X = np.asarray(f["X"][()], dtype=np.float32)
        y = np.asarray(f["y"][()], dtype=np.int64)
        participant = _strings(f["participant"])
    n = len(y)
    if n == 0:
        raise errors.MissingArtifactError(f"{path}: has no windows: run `approach-rl ingest` on recordings with {modality} data first")
    width = input_floats(modality)
    if X.ndim != 2 or X.shape[1] != width:
        raise errors.InputError(f"{path}: X: expected shape (N, {width}), got {X.shape}")
    if X.shape[0] != n or participant.shape != (n,):
        raise errors.InputError(f"{path}: expected X, y, participant of one length, got {X.shape[0]}, {n}, {participant.shape[0]}")
    if y.min() < 0 or y.max() >= len(activities):
        raise errors.InputError(f"{path}: y: expected activity indices 0..{len(activities) - 1}, got {y.min()}..{y.max()}")
    if not np.isfinite(X).all():
        bad = int(np.flatnonzero(~np.isfinite(X).all(axis=1))[0])
        raise errors.InputError(f"{path}: X row {bad}: expected finite floats, got NaN or inf")
    return Windows(path, modality, X, y, participant, activities)
