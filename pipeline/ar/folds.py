"""Fold assignment: stratified random folds over windows, participant-grouped folds, and the
validation split inside a training fold. Every draw comes from a generator passed in."""

from __future__ import annotations

import numpy as np
from approach_rl import errors


def check_foldable(y: np.ndarray, groups: np.ndarray, activities: tuple[str, ...], k: int, kind: str, where: str) -> None:
    """Raise an InputError naming the class (or the dataset) that cannot be split ``k`` ways."""
    if kind == "grouped":
        n_groups = len(np.unique(groups))
        if n_groups < k:
            raise errors.InputError(
                f"{where}: expected at least {k} participants for {k} grouped folds, got {n_groups}: "
                "lower [ar] folds or use split_kinds = [\"random\"]"
            )
    for c in np.unique(y):
        mask = y == c
        count = int(mask.sum()) if kind == "random" else len(np.unique(groups[mask]))
        unit = "windows" if kind == "random" else "participants"
        if count < k:
            raise errors.InputError(
                f"{where}: class '{activities[c]}' has {count} {unit}, fewer than the {k} {kind} folds: "
                "lower [ar] folds or record more of it"
            )


def stratified_folds(y: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Fold index (0..k-1) per window, each class spread evenly over the folds."""
    fold = np.empty(len(y), dtype=np.int64)
    offset = 0
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        rng.shuffle(idx)
        # Rotating the start keeps fold sizes even when class sizes are not multiples of k.
        fold[idx] = (np.arange(len(idx)) + offset) % k
        offset += len(idx)
    return fold


def grouped_folds(groups: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Fold index per window such that no group (participant) spans two folds.

    Greedy balancing: groups in a shuffled order, largest first, each to the fold with the
    fewest windows so far.
    """
    names, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    order = rng.permutation(len(names))
    order = order[np.argsort(-counts[order], kind="stable")]
    sizes = np.zeros(k, dtype=np.int64)
    group_fold = np.empty(len(names), dtype=np.int64)
    for g in order:
        f = int(np.argmin(sizes))
        group_fold[g] = f
        sizes[f] += counts[g]
    return group_fold[inverse]


def validation_split(
    idx: np.ndarray, y: np.ndarray, groups: np.ndarray, kind: str, fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Split training indices ``idx`` into (fit, validation) for early stopping.

    Grouped: whole participants are held out, so early stopping judges unseen people as the test
    fold will; with fewer than two participants it falls back to a stratified window split.
    """
    if kind == "grouped":
        names = np.unique(groups[idx])
        if len(names) >= 2:
            names = names[rng.permutation(len(names))]
            counts = np.array([(groups[idx] == n).sum() for n in names])
            target = fraction * len(idx)
            # At least one participant out, at least one kept.
            n_out = int(np.clip(np.searchsorted(np.cumsum(counts), target) + 1, 1, len(names) - 1))
            held = np.isin(groups[idx], names[:n_out])
            return idx[~held], idx[held]
    val = []
    for c in np.unique(y[idx]):
        members = idx[y[idx] == c]
        members = members[rng.permutation(len(members))]
        n_val = int(round(fraction * len(members)))
        val.append(members[: min(n_val, len(members) - 1)])
    val_idx = np.sort(np.concatenate(val))
    return np.setdiff1d(idx, val_idx), val_idx
