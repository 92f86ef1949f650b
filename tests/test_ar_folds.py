from __future__ import annotations

import numpy as np
import pytest
from approach_rl import ACTIVITIES, errors, seeding
from approach_rl.ar import folds


def _data(participants=7, per=(3, 5, 2, 4, 6, 3)):
    y, g = [], []
    for p in range(participants):
        for c, n in enumerate(per):
            y += [c] * (n + p % 2)
            g += [f"P{p}"] * (n + p % 2)
    return np.array(y), np.array(g)


def test_grouped_folds_never_share_a_participant():
    y, g = _data()
    fold = folds.grouped_folds(y, g, 5, seeding.rng(0, "t"))
    assert set(fold) == set(range(5))
    for p in np.unique(g):
        assert len(np.unique(fold[g == p])) == 1
    sizes = np.bincount(fold)
    assert sizes.max() - sizes.min() <= np.bincount(np.unique(g, return_inverse=True)[1]).max()


def test_stratified_folds_spread_each_class():
    y, _ = _data()
    fold = folds.stratified_folds(y, 5, seeding.rng(0, "t"))
    for c in np.unique(y):
        counts = np.bincount(fold[y == c], minlength=5)
        assert counts.max() - counts.min() <= 1
    assert np.bincount(fold).max() - np.bincount(fold).min() <= 1


def test_grouped_validation_holds_out_whole_participants():
    y, g = _data()
    idx = np.flatnonzero(g != "P0")
    fit, val = folds.validation_split(idx, y, g, "grouped", 0.15, seeding.rng(0, "v"))
    assert len(val) and len(fit) and not set(g[fit]) & set(g[val])
    assert sorted(np.concatenate([fit, val])) == sorted(idx)
    fit, val = folds.validation_split(idx, y, g, "random", 0.2, seeding.rng(0, "v"))
    assert not set(fit) & set(val) and set(y[val]) == set(y)


def test_too_few_participants_or_windows_is_a_clear_error():
    y, g = _data(participants=3)
    with pytest.raises(errors.InputError, match="expected at least 5 participants for 5 grouped folds, got 3"):
        folds.check_foldable(y, g, ACTIVITIES, 5, "grouped", "w.h5")
    y, g = _data(participants=6)
    g[(y == 4)] = "P0"  # Iron recorded by one participant only
    with pytest.raises(errors.InputError, match="class 'Iron' has 1 participant, fewer than the 2 grouped folds need"):
        folds.check_foldable(y, g, ACTIVITIES, 5, "grouped", "w.h5")
    y = np.array([0] * 10 + [1] * 3)
    with pytest.raises(errors.InputError, match="w.h5: class 'Phone' has 3 windows, fewer than the 5 random folds"):
        folds.check_foldable(y, np.array(["a"] * 13), ACTIVITIES, 5, "random", "w.h5")
