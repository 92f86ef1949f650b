"""Which trained policy pairs to test: ``models/p1.pt`` + ``p2.pt``, and the extra seeds of
``train-policy --seeds K`` (``models/p1_seed<s>.pt``) when that run is still the current one."""

from __future__ import annotations

import json
from pathlib import Path

from approach_rl import policy, stages
from approach_rl.paths import Paths


def _extra_seeds(paths: Paths, which: str) -> list[int]:
    """The extra seeds of ``<which>_seeds.json`` when train-policy's last recorded run wrote
    that summary as it is now. A later one-seed run rewrites the model and its lock entry but
    not the summary, which then no longer describes it; content hashes, not file times, tell."""
    summary = paths.policy_seeds(which)
    if not stages.wrote(policy.train_stage(which).name, summary, paths):
        return []
    return [int(s) for s in json.loads(summary.read_text(encoding="utf-8"))["seeds"][1:]]


def policy_pairs(paths: Paths, *, all_seeds: bool = True) -> list[tuple[int, Path, Path]]:
    """``[(seed index, p1 path, p2 path), ...]``: the main pair first (index 0), then every
    extra seed that both policies were trained with."""
    pairs = [(0, paths.policy_model("p1"), paths.policy_model("p2"))]
    if not all_seeds:
        return pairs
    common = sorted(set(_extra_seeds(paths, "p1")) & set(_extra_seeds(paths, "p2")))
    for seed in common:
        p1, p2 = paths.policy_model("p1", seed), paths.policy_model("p2", seed)
        if p1.exists() and p2.exists():
            pairs.append((seed, p1, p2))
    return pairs
