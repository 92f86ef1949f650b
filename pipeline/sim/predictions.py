"""Per-activity pools of recognizer probability vectors, one pool set per modality.

At each step the environment draws a window of the episode's activity from the recognizer in
use (the wearable beyond ``wearable_above_m``, the camera otherwise, Sect. 3.3.1) and reads the
probability vector that recognizer gave it out of fold. All rows live in one array sorted by
(modality, activity), so a batch draw is one integer index computation and one gather.

A cache may hold one modality only (a dataset with wearable or camera recordings alone): the
other band then draws from the stand-in recognizer's pool, and ``source`` says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from approach_rl import ACTIVITIES, paper_activities, seeding
from approach_rl.errors import InputError, missing
from approach_rl.sim import rng

MODALITIES: tuple[str, str] = ("camera", "wearable")
"""Pool order: index 0 = camera (d <= wearable_above_m), 1 = wearable."""

STAND_IN_ROWS = 256
"""Rows per activity and modality in the built-in stand-in recognizer."""
STAND_IN_MARGIN = {"camera": 3.5, "wearable": 4.5}
STAND_IN = "stand-in"
"""``PredictionPools.source`` of a pool that no recognizer trained on data gave."""
"""Logit bonus of the true class: about 93% / 97% top-1, the paper's camera / wearable accuracy."""


@dataclass(frozen=True)
class PredictionPools:
    """Probability vectors grouped by (modality, activity)."""

    proba: np.ndarray
    """(M, 6) float32, rows sorted by modality then true activity."""
    max_proba: np.ndarray
    """(M,) float64, each row's max probability (A(t) before scaling)."""
    start: np.ndarray
    """(2, 6) int64: first row of each (modality, activity) pool."""
    count: np.ndarray
    """(2, 6) int64: rows in each pool (all >= 1)."""
    source: Mapping[str, str] = field(default_factory=lambda: dict.fromkeys(MODALITIES, STAND_IN))
    """Per modality, where its pool came from: the cache's path, or ``"stand-in"``."""

    @property
    def stand_in_modalities(self) -> tuple[str, ...]:
        """Modalities whose pool is the built-in stand-in (all of them without a cache)."""
        return tuple(m for m in MODALITIES if self.source[m] == STAND_IN)

    @property
    def mean_max_proba(self) -> np.ndarray:
        """(2, 6): each pool's mean max probability (the oracle's E[max p])."""
        sums = np.add.reduceat(self.max_proba, self.start.ravel())
        return (sums / self.count.ravel()).reshape(2, len(ACTIVITIES))

    def draw(self, pool: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Row indices (uint64) from pools ``modality * 6 + activity`` for 64-bit hashes ``h``:
        a vectorised lookup, no Python loop."""
        rows = rng.below(h, np.take(self._flat_count, pool))
        rows += np.take(self._flat_start, pool)
        return rows

    @cached_property
    def members(self) -> dict[bytes, dict[int, int]]:
        """Each distinct probability vector (float32 bytes) -> {pool: multiplicity}, pools
        numbered ``modality * 6 + activity`` (the observation-only Bayes rule's likelihood)."""
        pool = np.repeat(np.arange(self.count.size), self.count.ravel())
        out: dict[bytes, dict[int, int]] = {}
        for row, k in zip(self.proba, pool.tolist(), strict=True):
            counts = out.setdefault(row.tobytes(), {})
            counts[k] = counts.get(k, 0) + 1
        return out

    @cached_property
    def _flat_start(self) -> np.ndarray:
        return self.start.reshape(-1).astype(np.uint64)

    @cached_property
    def _flat_count(self) -> np.ndarray:
        return self.count.reshape(-1).astype(np.uint64)

    @classmethod
    def from_arrays(cls, per_modality: dict[str, tuple[np.ndarray, np.ndarray]], *,
                    source: str | Mapping[str, str]) -> PredictionPools:
        """Pools from ``{"camera": (proba (N, 6), y (N,)), "wearable": ...}``; ``source``: one
        name for both, or one per modality."""
        sources = dict.fromkeys(MODALITIES, source) if isinstance(source, str) else dict(source)
        blocks, starts, counts, offset = [], [], [], 0
        for m in MODALITIES:
            source = sources[m]
            proba, y = per_modality[m]
            proba = np.asarray(proba, dtype=np.float32)
            y = np.asarray(y).astype(np.int64)
            if proba.ndim != 2 or proba.shape[1] != len(ACTIVITIES) or len(y) != len(proba):
                raise InputError(
                    f"{source}: {m}: expected proba (N, {len(ACTIVITIES)}) and y (N,), "
                    f"got {proba.shape} and {y.shape}"
                )
            if len(y) and (y.min() < 0 or y.max() >= len(ACTIVITIES)):
                raise InputError(f"{source}: {m}/y: expected labels 0..{len(ACTIVITIES) - 1}, got {y.min()}..{y.max()}")
            if not np.isfinite(proba).all() or (proba < 0).any() or (proba > 1).any():
                raise InputError(f"{source}: {m}/proba: expected probabilities in [0, 1], got values outside")
            order = np.argsort(y, kind="stable")
            n_k = np.bincount(y, minlength=len(ACTIVITIES))
            empty = [ACTIVITIES[k] for k in range(len(ACTIVITIES)) if n_k[k] == 0]
            if empty:
                raise InputError(f"{source}: {m}: expected rows for every activity, got none for {', '.join(empty)}: "
                                 f"add {m} recordings of {', '.join(empty)} and re-run ingest and train-ar, "
                                 f"or leave {m} out with [ar] modalities (the stand-in recognizer then feeds it)")
            blocks.append(proba[order])
            starts.append(offset + np.concatenate([[0], np.cumsum(n_k)[:-1]]))
            counts.append(n_k)
            offset += len(y)
        proba = np.ascontiguousarray(np.concatenate(blocks))
        return cls(
            proba=proba,
            max_proba=proba.max(axis=1).astype(np.float64),
            start=np.array(starts, dtype=np.int64),
            count=np.array(counts, dtype=np.int64),
            source=sources,
        )

    @classmethod
    def load(cls, path: str | Path) -> PredictionPools:
        """Pools from ``ar_predictions.h5`` (groups ``wearable`` and/or ``camera``: ``proba``,
        ``y``). A modality the cache lacks (train-ar skipped it: no windows) gets the stand-in's
        pool; ``source`` and :attr:`stand_in_modalities` tell which."""
        import h5py
        from approach_rl.hdf5 import open_h5

        path = Path(path)
        if not path.exists():
            raise missing(path, "train-ar")
        per, sources = {}, {}
        with open_h5(path, "train-ar") as f:
            for m in MODALITIES:
                if m not in f:
                    continue
                if not isinstance(f.get(m), h5py.Group) or "proba" not in f[m] or "y" not in f[m]:
                    raise InputError(f"{path}: expected group {m}/ with datasets proba and y, got {sorted(f)}")
                names = [str(a) for a in f[m].attrs.get("activities", ACTIVITIES)]
                if not paper_activities(names):
                    # the simulation's user model, Tables 1-2 and P2's inputs are the paper's
                    # six activities by position: other labels would drive the wrong ranges
                    raise InputError(f"{path}: {m}: expected predictions for the paper's activities "
                                     f"{', '.join(ACTIVITIES)} in this order, got {', '.join(names)}: "
                                     "the simulation models those six; set [ingest] activities to them "
                                     "and rerun `approach-rl ingest` and `approach-rl train-ar`")
                per[m] = (f[m]["proba"][()], f[m]["y"][()])
                sources[m] = str(path)
            if not per:
                raise InputError(f"{path}: expected a group wearable/ or camera/, got {sorted(f)}: "
                                 "rerun `approach-rl train-ar`")
        for m in MODALITIES:
            if m not in per:
                per[m] = _stand_in_rows(m, 0)
                sources[m] = STAND_IN
        return cls.from_arrays(per, source=sources)

    @classmethod
    def stand_in(cls, seed: int = 0) -> PredictionPools:
        """A built-in recognizer stand-in: softmax of noisy logits favouring the true class."""
        return cls.from_arrays({m: _stand_in_rows(m, seed) for m in MODALITIES}, source=STAND_IN)

    def bands(self, wearable_above_m: float) -> str:
        """One line: which recognizer fed each distance band (for reports and logs)."""
        def who(m: str) -> str:
            return (f"the stand-in {m} recognizer (no trained {m} predictions)"
                    if self.source[m] == STAND_IN else f"the trained {m} recognizer ({self.source[m]})")
        return (f"Recognizer per distance band: d <= {wearable_above_m:g} m: {who('camera')}; "
                f"d > {wearable_above_m:g} m: {who('wearable')}.")


def _stand_in_rows(modality: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The stand-in's (proba, y) for one modality; each modality draws from its own stream, so
    a cache lacking one gets exactly the pool the all-stand-in world would use."""
    k = len(ACTIVITIES)
    g = seeding.rng(seed, "stand-in recognizer", modality)
    y = np.repeat(np.arange(k), STAND_IN_ROWS)
    logits = g.normal(0.0, 1.0, size=(len(y), k))
    logits[np.arange(len(y)), y] += STAND_IN_MARGIN[modality]
    p = np.exp(logits - logits.max(axis=1, keepdims=True))
    return p / p.sum(axis=1, keepdims=True), y


def resolve(predictions: PredictionPools | str | Path | None) -> PredictionPools:
    """Pools from an object, an ``ar_predictions.h5`` path, or ``None`` (the stand-in)."""
    if predictions is None:
        return PredictionPools.stand_in()
    if isinstance(predictions, PredictionPools):
        return predictions
    return PredictionPools.load(predictions)
