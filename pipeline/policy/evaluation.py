"""Greedy test episodes on worlds disjoint from training: reports/policy/<which>_test.json."""

from __future__ import annotations

from typing import Any

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.policy.rollout import Episodes, ProbsFn, rollout


def greedy(p: np.ndarray) -> np.ndarray:
    return p.argmax(axis=1).astype(np.int64)


def one_hot(actor: Any, k: int) -> ProbsFn:
    """Probabilities of a deterministic actor (obs -> actions), so it runs through ``rollout``."""
    eye = np.eye(k, dtype=np.float32)
    return lambda obs: eye[np.asarray(actor(obs), dtype=np.int64)]


def play(env: Any, probs: ProbsFn, *, seed: int, max_steps: int,
         keep_info: tuple[str, ...] = ()) -> Episodes:
    """One greedy episode per env row, nothing stored for training."""
    _, ep = rollout(env, probs, greedy, seed=seed, gamma=1.0, max_steps=max_steps,
                    keep_info=keep_info, collect=False)
    return ep


def _mean(x: np.ndarray) -> float | None:
    return float(np.mean(x)) if x.size else None


def summary(ep: Episodes, end_reasons: tuple[str, ...] | None = None) -> dict[str, Any]:
    """The metrics the issue asks for, overall and per activity."""
    success = ep.success
    per_activity: dict[str, float | None] = {}
    per_activity_n: dict[str, int] = {}
    for k, name in enumerate(ACTIVITIES):
        rows = ep.activity == k
        per_activity[name] = _mean(success[rows].astype(float))
        per_activity_n[name] = int(rows.sum())
    out: dict[str, Any] = {
        "episodes": int(success.size),
        "success_rate": float(success.mean()),
        "per_activity": per_activity,
        "per_activity_episodes": per_activity_n,
        "mean_distance": _mean(ep.distance[np.isfinite(ep.distance)]),
        "success_distance": _mean(ep.distance[success]),
        "mean_reward": float(ep.total_reward.mean()),
        "mean_length": float(ep.length.mean()),
    }
    if end_reasons is not None:
        counts = np.bincount(ep.end_code, minlength=len(end_reasons))
        out["end_reasons"] = {
            (end_reasons[i] or "running"): int(c) for i, c in enumerate(counts) if c
        }
    return out
