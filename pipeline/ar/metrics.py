"""Classification metrics over cross-validation folds (no scikit-learn in the dependencies)."""

from __future__ import annotations

from typing import Any

import numpy as np


def confusion(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int) -> np.ndarray:
    """Counts (n_classes, n_classes): row = true activity, column = predicted."""
    return np.bincount(y_true * n_classes + y_pred, minlength=n_classes * n_classes).reshape(n_classes, n_classes)


def per_class(cm: np.ndarray) -> dict[str, np.ndarray]:
    """Precision, recall, F1 and support per class; 0 where a ratio has no denominator."""
    tp = np.diag(cm).astype(float)
    predicted, actual = cm.sum(axis=0), cm.sum(axis=1)
    precision = np.divide(tp, predicted, out=np.zeros_like(tp), where=predicted > 0)
    recall = np.divide(tp, actual, out=np.zeros_like(tp), where=actual > 0)
    denom = precision + recall
    f1 = np.divide(2 * precision * recall, denom, out=np.zeros_like(tp), where=denom > 0)
    return {"precision": precision, "recall": recall, "f1": f1, "support": actual}


def summarise(y: np.ndarray, proba: np.ndarray, fold: np.ndarray, participant: np.ndarray,
              activities: tuple[str, ...]) -> dict[str, Any]:
    """The issue's metrics for one modality and split kind, from out-of-fold probabilities.

    Accuracy mean and standard deviation are over folds (population std, ddof=0, as
    scikit-learn's cross_val_score users report); macro F1, per-class figures and the
    confusion matrix pool all out-of-fold predictions.
    """
    pred = proba.argmax(axis=1)
    folds = np.unique(fold)
    fold_acc = np.array([(pred[fold == f] == y[fold == f]).mean() for f in folds])
    cm = confusion(y, pred, len(activities))
    pc = per_class(cm)
    present = pc["support"] > 0
    return {
        "accuracy_mean": float(fold_acc.mean()),
        "accuracy_std": float(fold_acc.std()),
        "macro_f1": float(pc["f1"][present].mean()),
        "n_windows": int(len(y)),
        "n_participants": int(len(np.unique(participant))),
        "fold_accuracy": [float(a) for a in fold_acc],
        "pooled_accuracy": float((pred == y).mean()),
        "per_class": {
            a: {k: (int(pc[k][i]) if k == "support" else float(pc[k][i])) for k in pc}
            for i, a in enumerate(activities)
        },
        "confusion": cm.tolist(),
    }
