"""Stratified grouped folds for unbalanced cohorts (issue 13, item 2)."""

from __future__ import annotations

import csv
import itertools

import h5py
import numpy as np
import pytest
from _ar_data import tiny_config, write_windows
from approach_rl import ACTIVITIES, ar, errors, runner, seeding
from approach_rl.ar import folds
from approach_rl.paths import Paths
from approach_rl.settings import Settings


def _cohort(participants=8, rare=(0, 3, 5), seed=0, equal=False):
    """Every participant does every activity (4-12 windows each, or 2 + class index with
    ``equal``) except PC (class 0), which only the ``rare`` participants recorded."""
    g = np.random.default_rng(seed)
    y, groups = [], []
    for p in range(participants):
        for c in range(len(ACTIVITIES)):
            if c == 0 and p not in rare:
                continue
            n = 2 + c if equal else int(g.integers(4, 13))
            y += [c] * n
            groups += [f"P{p:02d}"] * n
    return np.array(y), np.array(groups)


def _per_fold(y, fold, k):
    """(k, classes) window counts of each fold's test set."""
    return np.array([np.bincount(fold[y == c], minlength=k) for c in np.unique(y)]).T


@pytest.mark.parametrize("seed", range(6))
def test_a_class_in_3_participants_and_5_folds_is_spread_as_whole_participants_allow(seed):
    # equal windows per participant and class: whole participants force at most one
    # participant's worth of difference between folds, and that is what each class gets
    y, groups = _cohort(seed=seed, equal=True)
    folds.check_foldable(y, groups, ACTIVITIES, 5, "grouped", "w.h5")  # no refusal
    fold = folds.grouped_folds(y, groups, 5, seeding.rng(seed, "t"))
    for p in np.unique(groups):
        assert len(np.unique(fold[groups == p])) == 1
    assert set(fold) == set(range(5))
    counts = _per_fold(y, fold, 5)
    per_participant = 2 + np.arange(6)
    assert (counts.max(axis=0) - counts.min(axis=0) <= per_participant).all(), counts
    assert (counts[:, 0] > 0).sum() == 3  # PC's three participants in three test folds


@pytest.mark.parametrize("seed", range(8))
def test_unequal_participants_get_a_near_optimal_split(seed):
    """Against every assignment of 7 participants to 3 folds: the class-share spread (the
    greedy's cost) within 5% of the best possible."""
    y, groups = _cohort(participants=7, seed=seed)
    names, inverse = np.unique(groups, return_inverse=True)
    fold = folds.grouped_folds(y, groups, 3, seeding.rng(seed, "t"))

    def cost(f):
        counts = _per_fold(y, f, 3)
        return folds._cost(counts, counts.sum(axis=0))

    best = min(cost(np.array(a)[inverse]) for a in itertools.product(range(3), repeat=len(names))
               if len(set(a)) == 3)
    assert cost(fold) <= 1.05 * best


def test_grouped_folds_are_deterministic_given_the_seed():
    y, groups = _cohort(participants=12, rare=(1, 4, 7, 9), equal=True)
    a = folds.grouped_folds(y, groups, 5, seeding.rng(3, "t"))
    np.testing.assert_array_equal(a, folds.grouped_folds(y, groups, 5, seeding.rng(3, "t")))
    # ties (equal participants) are broken by the seed
    assert any(not np.array_equal(a, folds.grouped_folds(y, groups, 5, seeding.rng(s, "t")))
               for s in range(4, 10))


def test_a_class_in_2_participants_stays_in_every_training_set():
    y, groups = _cohort(participants=6, rare=(0, 1))
    for seed in range(10):
        fold = folds.grouped_folds(y, groups, 5, seeding.rng(seed, "t"))
        for f in range(5):
            assert set(y[fold != f]) == set(range(6)), (seed, f)


def test_a_class_in_one_participant_refuses_in_one_line():
    y, groups = _cohort(rare=(2,))
    with pytest.raises(errors.InputError) as exc:
        folds.check_foldable(y, groups, ACTIVITIES, 5, "grouped", "data/processed/wearable.h5")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("data/processed/wearable.h5: class 'PC' has 1 participant")
    assert "record it with another participant" in msg and 'split_kinds = ["random"]' in msg


def test_validation_split_keeps_every_class_in_the_fit_set():
    y, groups = _cohort(participants=6, rare=(0, 1))
    train = np.flatnonzero(groups != "P00")  # PC left in one participant of the training fold
    for seed in range(10):
        fit, val = folds.validation_split(train, y, groups, "grouped", 0.3, seeding.rng(seed, "v"))
        assert set(y[fit]) == set(range(6)) and len(val)
        assert not set(groups[fit]) & set(groups[val])
        assert sorted(np.concatenate([fit, val])) == sorted(train)


def test_fold_counts_per_fold_and_overall():
    y, groups = _cohort()
    fold = folds.grouped_folds(y, groups, 5, seeding.rng(0, "t"))
    windows, people = folds.fold_counts(y, groups, fold, 5, 6)
    assert windows.shape == people.shape == (6, 7)
    np.testing.assert_array_equal(windows[:5].sum(axis=0), windows[5])
    assert windows[5, 6] == len(y) and people[5, 0] == 3 and people[5, 6] == 8
    np.testing.assert_array_equal(people[:5, 6], [len(set(groups[fold == f])) for f in range(5)])


def test_train_ar_runs_with_a_class_in_fewer_participants_than_folds(tmp_path, capsys):
    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed", models=tmp_path / "models",
                  reports=tmp_path / "reports")
    src = write_windows(paths.processed / "wearable.h5", "wearable", participants=5, per_class=2)
    with h5py.File(src, "a") as f:  # PC recorded by P01, P02 and P03 only
        y, part = f["y"][()], f["participant"].asstr()[()]
        keep = ~((y == 0) & np.isin(part, ["P04", "P05"]))
        data = {k: f[k][()][keep] for k in ("X", "y", "participant", "recording", "start_s")}
        for k, v in data.items():
            del f[k]
            f.create_dataset(k, data=v, dtype=h5py.string_dtype("utf-8") if v.dtype == object else None)
    cfg = Settings(ar=tiny_config(folds=5, modalities=("wearable",), final_fit=False))
    runner.run_stage(ar.STAGE, cfg, paths=paths)
    err = "".join(capsys.readouterr().err.split())
    assert "wearablegroupedfolds:fold" in err and "hasnoPCinitstestset" in err
    with (paths.reports / "ar" / "folds_wearable_grouped.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["fold"] for r in rows] == [str(f) for f in (1, 1, 2, 2, 3, 3, 4, 4, 5, 5)] + ["all", "all"]
    total = {r["count"]: r for r in rows if r["fold"] == "all"}
    assert total["participants"]["PC"] == "3" and total["participants"]["total"] == "5"
    assert total["windows"]["PC"] == "6" and int(total["windows"]["total"]) == 5 * 6 * 2 - 4
    pc = [int(r["PC"]) for r in rows if r["count"] == "windows" and r["fold"] != "all"]
    assert sorted(pc) == [0, 0, 2, 2, 2]
    assert (paths.reports / "ar" / "folds_wearable_random.csv").exists()


def test_a_class_the_greedy_boxes_into_one_fold_is_spread_by_the_improvement():
    # 4 participants, 5 classes, 3 folds (review, 2026-12-22): the greedy put p0 and p1 in
    # one fold, which then held every window of class 2, so that fold's training set had none
    # of it, though p0 -> 0, p1 -> 1, p2 -> 1, p3 -> 2 spreads every class
    from approach_rl.ar.folds import check_covered, grouped_folds

    cnt = np.array([[0, 17, 12, 21, 14], [32, 0, 29, 0, 0], [25, 38, 0, 24, 0], [34, 0, 0, 0, 13]])
    y = np.concatenate([np.repeat(c, n) for p in cnt for c, n in enumerate(p)])
    g = np.concatenate([np.repeat(f"p{i}", p.sum()) for i, p in enumerate(cnt)])
    fold = grouped_folds(y, g, 3, np.random.default_rng(1682))
    for f in range(3):
        assert set(y[fold != f]) == set(range(5)), f
    check_covered(y, fold, 3, tuple("abcde"), "x")


def test_a_cohort_no_assignment_can_cover_is_refused_in_one_line():
    # an assignment that leaves class "a" in one fold only (its model would never see it) is
    # refused, not trained into a recognizer that scores the class near 0
    from approach_rl.ar.folds import check_covered

    y = np.array([0, 0, 1, 2])
    fold = np.array([0, 0, 0, 1])
    with pytest.raises(errors.InputError, match=r"x: class 'a' lands in grouped fold 1 only: .*lower \[ar\] folds"):
        check_covered(y, fold, 2, tuple("abc"), "x")
