"""Fold assignment: stratified random folds over windows, participant-grouped folds, and the
validation split inside a training fold. Every draw comes from a generator passed in."""

from __future__ import annotations

import numpy as np
from approach_rl import errors


def check_foldable(y: np.ndarray, groups: np.ndarray, activities: tuple[str, ...], k: int, kind: str, where: str) -> None:
    """Raise an InputError naming the class (or the dataset) that cannot be split ``k`` ways.

    Grouped folds need ``k`` participants and every class in at least 2 of them (one to train
    on, one to test on); a class in fewer participants than folds is spread as far as it goes
    (:func:`grouped_folds`), and the folds whose test set lacks it are reported, not refused."""
    if kind == "grouped":
        n_groups = len(np.unique(groups))
        if n_groups < k:
            raise errors.InputError(
                f"{where}: expected at least {k} participants for {k} grouped folds, got {n_groups}: "
                "lower [ar] folds or use split_kinds = [\"random\"] with cache_split = \"random\""
            )
        for c in np.unique(y):
            n = len(np.unique(groups[y == c]))
            if n < 2:
                raise errors.InputError(
                    f"{where}: class '{activities[c]}' has {n} participant, fewer than the 2 grouped "
                    "folds need (one to train on, one to test on): record it with another participant "
                    "or use [ar] split_kinds = [\"random\"] with cache_split = \"random\""
                )
        return
    for c in np.unique(y):
        count = int((y == c).sum())
        if count < k:
            raise errors.InputError(
                f"{where}: class '{activities[c]}' has {count} windows, fewer than the {k} {kind} folds: "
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


def grouped_folds(y: np.ndarray, groups: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Fold index per window such that no group (participant) spans two folds and each class
    is spread over the folds as evenly as whole participants allow (stratified group folds,
    the greedy of scikit-learn's StratifiedGroupKFold).

    Groups in a shuffled order, those with the most uneven class counts first, each to the fold
    that minimises the mean over classes of the spread (std over folds) of the class's share
    per fold; ties go to the fold with fewer windows, then the lower index. Two hard rules:
    every fold gets a participant, and no class ends in one fold only (its training set
    would lack it) while another fold could take it.
    """
    names, inverse = np.unique(groups, return_inverse=True)
    n_classes = int(y.max()) + 1
    per_group = np.zeros((len(names), n_classes), dtype=np.int64)
    np.add.at(per_group, (inverse, y), 1)
    order = rng.permutation(len(names))
    order = order[np.argsort(-per_group[order].std(axis=1), kind="stable")]
    totals = np.maximum(per_group.sum(axis=0), 1)
    in_fold = np.zeros((k, n_classes), dtype=np.int64)
    group_fold = np.empty(len(names), dtype=np.int64)
    left = (per_group > 0).sum(axis=0)  # participants per class not placed yet
    for i, g in enumerate(order):
        has = per_group[g] > 0
        left -= has
        candidates = np.arange(k)
        empty = np.flatnonzero(in_fold.sum(axis=1) == 0)
        if len(order) - i <= len(empty):
            candidates = empty
        alone = has & (left == 0) & ((in_fold > 0).sum(axis=0) == 1)
        allowed = np.setdiff1d(candidates, np.flatnonzero((in_fold[:, alone] > 0).any(axis=1)))
        if len(allowed):
            candidates = allowed
        trial = in_fold[None, :, :] + np.eye(k, dtype=np.int64)[:, :, None] * per_group[g]
        cost = (trial[candidates] / totals).std(axis=1).mean(axis=1)
        # rounded: float noise must not break a tie differently on another machine
        pick = np.lexsort((candidates, in_fold[candidates].sum(axis=1), np.round(cost, 12)))[0]
        f = int(candidates[pick])
        group_fold[g] = f
        in_fold[f] += per_group[g]
    return _improve(group_fold, per_group, k, totals)[inverse]


def _cost(in_fold: np.ndarray, totals: np.ndarray) -> float:
    # rounded: float noise must not decide a comparison differently on another machine
    return round(float((in_fold / totals).std(axis=0).mean()), 12)


def _improve(group_fold: np.ndarray, per_group: np.ndarray, k: int, totals: np.ndarray,
             rounds: int = 20) -> np.ndarray:
    """Single moves and pairwise swaps of participants that lower the greedy's cost, until none
    does: the greedy alone can leave a class several participants' worth off where another
    class's earlier placement boxed it in. Keeps every fold non-empty; a class in fewer than
    min(2, its participants) folds (its training set would lack it) counts before the cost, so
    a move that spreads such a class is taken even at a higher cost (the greedy can box one in
    on a small cohort). Deterministic: participants in index order."""
    group_fold = group_fold.copy()
    in_fold = np.zeros((k, per_group.shape[1]), dtype=np.int64)
    np.add.at(in_fold, group_fold, per_group)
    members = np.bincount(group_fold, minlength=k)
    need = np.minimum((per_group > 0).sum(axis=0), 2)

    def score(fold_counts: np.ndarray) -> tuple[int, float]:
        return int(((fold_counts > 0).sum(axis=0) < need).sum()), _cost(fold_counts, totals)

    cost = score(in_fold)

    def attempt(new: np.ndarray, new_members: np.ndarray) -> bool:
        nonlocal cost
        if new_members.min() < 1:
            return False
        c = score(new)
        if c >= cost:
            return False
        cost = c
        in_fold[:] = new
        members[:] = new_members
        return True

    for _ in range(rounds):
        changed = False
        for g in range(len(per_group)):
            for f in range(k):
                a = group_fold[g]
                if f == a:
                    continue
                new, new_members = in_fold.copy(), members.copy()
                new[a] -= per_group[g]
                new[f] += per_group[g]
                new_members[a] -= 1
                new_members[f] += 1
                if attempt(new, new_members):
                    group_fold[g], changed = f, True
        for g1 in range(len(per_group)):
            for g2 in range(g1 + 1, len(per_group)):
                a, b = group_fold[g1], group_fold[g2]
                if a == b:
                    continue
                new = in_fold.copy()
                delta = per_group[g2] - per_group[g1]
                new[a] += delta
                new[b] -= delta
                if attempt(new, members):
                    group_fold[g1], group_fold[g2], changed = b, a, True
        if not changed:
            break
    return group_fold


def check_covered(y: np.ndarray, fold: np.ndarray, k: int, activities: tuple[str, ...], where: str) -> None:
    """Every fold's training set (the other folds) holds every class: else that fold's model
    never sees the class and scores it near 0 without a word. No assignment of whole
    participants may allow it (a class in 2 participants who share another class's only
    two): then one line says what to do."""
    for c in np.unique(y):
        folds_with = np.unique(fold[y == c])
        if len(folds_with) < 2:
            raise errors.InputError(
                f"{where}: class '{activities[c]}' lands in grouped fold {int(folds_with[0]) + 1} only: its "
                f"participants cannot be spread over {k} folds with every other class's, so that fold's "
                "model would never see it; lower [ar] folds, record it with more participants, or use "
                "[ar] split_kinds = [\"random\"] with cache_split = \"random\"")


def fold_counts(y: np.ndarray, groups: np.ndarray, fold: np.ndarray, k: int, n_classes: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """(windows, participants), each int64 (k + 1, n_classes + 1): a row per fold's test set,
    then one over all windows; a column per class, then the total (participants counted once,
    however many classes or folds hold them)."""
    windows = np.zeros((k + 1, n_classes + 1), dtype=np.int64)
    people = np.zeros((k + 1, n_classes + 1), dtype=np.int64)
    for row in range(k + 1):
        in_row = fold == row if row < k else np.ones(len(y), dtype=bool)
        for c in range(n_classes + 1):
            mask = in_row & (y == c) if c < n_classes else in_row
            windows[row, c] = mask.sum()
            people[row, c] = len(np.unique(groups[mask]))
    return windows, people


def validation_split(
    idx: np.ndarray, y: np.ndarray, groups: np.ndarray, kind: str, fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Split training indices ``idx`` into (fit, validation) for early stopping.

    Grouped: whole participants are held out, so early stopping judges unseen people as the test
    fold will; where no participant can be held out without taking a class's last one from the
    fit set (fewer than two participants, an unbalanced cohort), it falls back to a stratified
    window split.
    """
    if kind == "grouped":
        held = _held_out_participants(idx, y, groups, fraction, rng)
        if held is not None:
            return idx[~held], idx[held]
    val = []
    for c in np.unique(y[idx]):
        members = idx[y[idx] == c]
        members = members[rng.permutation(len(members))]
        n_val = int(round(fraction * len(members)))
        val.append(members[: min(n_val, len(members) - 1)])
    val_idx = np.sort(np.concatenate(val))
    return np.setdiff1d(idx, val_idx), val_idx


def _held_out_participants(idx: np.ndarray, y: np.ndarray, groups: np.ndarray, fraction: float,
                           rng: np.random.Generator) -> np.ndarray | None:
    """Mask over ``idx`` of the validation participants: in a shuffled order, taken until they
    hold ``fraction`` of the windows, skipping any whose loss would leave a class of the
    training fold without a participant to fit on. None where none can be taken."""
    names = np.unique(groups[idx])
    if len(names) < 2:
        return None
    names = names[rng.permutation(len(names))]
    g, c = groups[idx], y[idx]
    classes = [set(c[g == n].tolist()) for n in names]
    fit_people = {k: sum(k in s for s in classes) for k in set(c.tolist())}
    target, held, taken = fraction * len(idx), 0, []
    for n, cls, size in zip(names, classes, (np.sum(g == n) for n in names), strict=True):
        if held >= target:
            break
        if any(fit_people[k] == 1 for k in cls) or len(taken) == len(names) - 1:
            continue
        taken.append(n)
        held += size
        for k in cls:
            fit_people[k] -= 1
    return np.isin(g, taken) if taken else None
