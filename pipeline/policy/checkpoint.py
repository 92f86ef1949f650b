"""Resumable checkpoints: everything an interrupted training run needs to continue exactly.

Every random draw of update k derives from (seed, k), so the state to resume is the weights,
Adam's moments, k and the curve so far. The global torch/numpy/Python RNG states are stored
too (as a tensor and plain lists: the file loads with ``weights_only=True``, so it cannot run
code), so library code that draws from them resumes identically as well.
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from approach_rl import atomic, errors


def save(path: Path, state: dict[str, Any]) -> None:
    """``state["curve"]`` (rows of numbers) is stored as one tensor per column: pickled as a
    list of dicts it made every save cost O(updates), and P2's 469 saves took half its
    training time."""
    atomic.write_torch(path, {**state, "curve": _columns(state.get("curve", [])),
                              "global_rng": _global_rng()})


def _columns(rows: list[dict[str, Any]]) -> dict[str, torch.Tensor]:
    if not rows:
        return {}
    out = {}
    for k in rows[0]:
        values = [r[k] for r in rows]
        ints = all(isinstance(v, int) and not isinstance(v, bool) for v in values)
        out[k] = torch.tensor(values, dtype=torch.int64 if ints else torch.float64)
    return out


def _rows(columns: dict[str, torch.Tensor]) -> list[dict[str, Any]]:
    lists = {k: v.tolist() for k, v in columns.items()}
    n = len(next(iter(lists.values()), []))
    return [{k: lists[k][i] for k in lists} for i in range(n)]


def load(path: Path | None, fingerprint: str) -> dict[str, Any] | None:
    """The checkpoint at ``path`` (restoring the global RNGs), None when there is none; an
    error when it was written by a run with another config or world (``fingerprint``)."""
    if path is None or not path.exists():
        return None
    try:
        state = atomic.read_torch(path, "a training checkpoint written by `approach-rl train-policy`")
    except errors.InputError as exc:  # a run killed while the disk was full, a copy cut short
        raise errors.InputError(f"{exc}; delete it, or rerun without --resume to start over") from None
    if not isinstance(state, dict) or state.get("fingerprint") != fingerprint:
        raise errors.ConfigError(
            f"{path}: checkpoint was written with another config; rerun without --resume "
            "(or with the config it was started with)")
    _set_global_rng(state["global_rng"])
    return {**state, "curve": _rows(state["curve"])}


def _global_rng() -> dict[str, Any]:
    kind, keys, pos, has_gauss, gauss = np.random.get_state()  # noqa: NPY002 - the global state
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [kind, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss)],
        "python": [int(version), list(internal), gauss_next],
    }


def _set_global_rng(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    kind, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))  # noqa: NPY002
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))
