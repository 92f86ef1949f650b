"""train-ar's fold metrics on a hand-made fold assignment, worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from approach_rl.ar.metrics import summarise


def test_summarise_by_hand():
    # six windows, two folds; the predictions get fold 0 two of three right and fold 1 all
    y = np.array([0, 0, 1, 1, 2, 2])
    pred = np.array([0, 1, 1, 1, 2, 2])
    fold = np.array([0, 0, 0, 1, 1, 1])
    proba = np.full((6, 4), 0.1)
    proba[np.arange(6), pred] = 0.7  # the fourth activity is never true and never predicted
    m = summarise(y, proba, fold, np.array(list("ppqqrs")), ("a", "b", "c", "d"))
    assert m["fold_accuracy"] == pytest.approx([2 / 3, 1.0])
    assert m["accuracy_mean"] == pytest.approx(5 / 6) and m["accuracy_std"] == pytest.approx(1 / 6)
    assert m["pooled_accuracy"] == pytest.approx(5 / 6)
    assert m["confusion"] == [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 0]]
    # precision 1, 2/3, 1; recall 1/2, 1, 1: F1 2/3, 0.8, 1; "d" has no windows, so it is not
    # part of the macro mean
    assert m["macro_f1"] == pytest.approx((2 / 3 + 0.8 + 1) / 3)
    assert m["per_class"]["a"] == pytest.approx({"precision": 1.0, "recall": 0.5, "f1": 2 / 3, "support": 2})
    assert m["per_class"]["b"]["precision"] == pytest.approx(2 / 3)
    assert m["per_class"]["d"] == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 0}
    assert m["n_windows"] == 6 and m["n_participants"] == 4
