"""Which trained policy pairs to test: ``models/p1.pt`` + ``p2.pt``, and the extra seeds of
``train-policy --seeds K`` (``models/p1_seed<s>.pt``) when that run is still the current one."""

from __future__ import annotations

import json
from pathlib import Path

from approach_rl.paths import Paths


def _extra_seeds(paths: Paths, which: str) -> list[int]:
    """Seeds listed in reports/policy/<which>_seeds.json, if it is not older than the model.

    train-policy writes that summary after the model files of the same run; a later one-seed run
    rewrites the model but not the summary, which then no longer describes it.
    """
    summary = paths.reports / "policy" / f"{which}_seeds.json"
    model = paths.policy_model(which)
    if not summary.exists() or not model.exists():
        return []
    if summary.stat().st_mtime < model.stat().st_mtime:
        return []
    try:
        seeds = json.loads(summary.read_text(encoding="utf-8")).get("seeds", [])
    except (json.JSONDecodeError, AttributeError):
        return []
    return [int(s) for s in seeds[1:]]


def policy_pairs(paths: Paths, *, all_seeds: bool = True) -> list[tuple[int, Path, Path]]:
    """``[(seed index, p1 path, p2 path), ...]``: the main pair first (index 0), then every
    extra seed that both policies were trained with."""
    pairs = [(0, paths.policy_model("p1"), paths.policy_model("p2"))]
    if not all_seeds:
        return pairs
    common = sorted(set(_extra_seeds(paths, "p1")) & set(_extra_seeds(paths, "p2")))
    for seed in common:
        p1 = paths.models / f"p1_seed{seed}.pt"
        p2 = paths.models / f"p2_seed{seed}.pt"
        if p1.exists() and p2.exists():
            pairs.append((seed, p1, p2))
    return pairs
