"""K-fold cross-validation of one recognizer: out-of-fold probabilities for every window."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from approach_rl import seeding
from approach_rl.ar import folds as foldlib
from approach_rl.ar.config import ArConfig
from approach_rl.ar.data import Windows
from approach_rl.ar.metrics import summarise
from approach_rl.ar.model import predict_logits, softmax
from approach_rl.ar.train import FitResult, fit, fold_workers, parallel_map

Progress = Callable[[str, int, int, dict[str, float]], None]
"""(label, epoch, epochs planned, stats) after each epoch; epoch 0 with no stats after a fit."""


@dataclass
class CvResult:
    kind: str
    proba: np.ndarray
    """float32 (N, n_activities): each window's probabilities from the fold that held it out."""
    fold: np.ndarray
    """int64 (N,): the fold that held each window out."""
    best_epochs: list[int] = field(default_factory=list)
    histories: list[dict[str, list[float]]] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    fold_windows: np.ndarray | None = None
    """int64 (folds + 1, n_activities + 1): test windows per fold (then all) and class (then the
    total), :func:`folds.fold_counts`."""
    fold_participants: np.ndarray | None = None
    """The same for participants."""

    def folds_lacking(self) -> dict[int, list[int]]:
        """{fold: classes its test set has no window of}, for classes the dataset has."""
        w = self.fold_windows
        if w is None:
            return {}
        return {f: missing for f in range(len(w) - 1)
                if (missing := [c for c in range(w.shape[1] - 1) if w[-1, c] and not w[f, c]])}

    @property
    def median_best_epoch(self) -> int:
        # half up: Python's round() sends 2.5 to 2 and 3.5 to 4
        return max(1, int(np.floor(float(np.median(self.best_epochs)) + 0.5)))


def assign_folds(w: Windows, cfg: ArConfig, kind: str) -> np.ndarray:
    foldlib.check_foldable(w.y, w.participant, w.activities, cfg.folds, kind, str(w.path))
    rng = seeding.rng(cfg.seed, "ar", w.modality, kind, "folds")
    if kind == "grouped":
        fold = foldlib.grouped_folds(w.y, w.participant, cfg.folds, rng)
        foldlib.check_covered(w.y, fold, cfg.folds, w.activities, str(w.path))
        return fold
    return foldlib.stratified_folds(w.y, cfg.folds, rng)


def fit_fold(w: Windows, seqs: np.ndarray, cfg: ArConfig, kind: str, fold: np.ndarray, f: int, *,
             device: torch.device, units: tuple[int, int] | None = None, fixed_epochs: int | None = None,
             on_epoch: Callable[[int, dict[str, float]], None] | None = None) -> tuple[FitResult, np.ndarray, np.ndarray]:
    """Fold ``f``'s fit on the other folds (less a validation hold-out for early stopping, unless
    ``fixed_epochs``): the fit, the held-out windows' indices and their probabilities. Every fit
    draws from its own seeded stream, so where and in which order the folds run does not matter."""
    train = np.flatnonzero(fold != f)
    stream = ("ar", w.modality, kind, f, *(units or ()))
    X_val = y_val = None
    if fixed_epochs is None and cfg.model != "gb":  # the trees keep scikit-learn's own stopping rule
        rng = seeding.rng(cfg.seed, *stream, "validation")
        train, val = foldlib.validation_split(train, w.y, w.participant, kind, cfg.validation_fraction, rng)
        X_val, y_val = seqs[val], w.y[val]
    res = fit(seqs[train], w.y[train], len(w.activities), cfg, stream=stream, device=device, units=units,
              X_val=X_val, y_val=y_val, epochs=fixed_epochs, on_epoch=on_epoch, modality=w.modality)
    test = np.flatnonzero(fold == f)
    return res, test, softmax(predict_logits(res.net, seqs[test], device))


def cross_validate(
    w: Windows,
    seqs: np.ndarray,
    cfg: ArConfig,
    kind: str,
    *,
    device: torch.device,
    units: tuple[int, int] | None = None,
    fixed_epochs: int | None = None,
    progress: Progress | None = None,
) -> CvResult:
    """Train one model per fold on the other folds and predict the held-out fold.

    ``fixed_epochs``: train each fold for exactly that many epochs on the whole training fold
    (no validation hold-out, no early stopping).
    """
    fold = assign_folds(w, cfg, kind)
    n_classes = len(w.activities)
    proba = np.full((len(w), n_classes), np.nan, dtype=np.float32)
    result = CvResult(kind=kind, proba=proba, fold=fold)
    result.fold_windows, result.fold_participants = foldlib.fold_counts(
        w.y, w.participant, fold, cfg.folds, n_classes)
    planned = cfg.epochs_max if fixed_epochs is None else fixed_epochs

    def one_fold(f: int) -> FitResult:
        label = f"{w.modality} {kind} fold {f + 1}/{cfg.folds}"
        on_epoch = None if progress is None else (lambda e, s: progress(label, e, planned, s))
        res, test, p = fit_fold(w, seqs, cfg, kind, fold, f, device=device, units=units,
                                fixed_epochs=fixed_epochs, on_epoch=on_epoch)
        proba[test] = p
        if progress is not None:
            progress(label, 0, planned, {})
        return res

    for res in parallel_map(one_fold, range(cfg.folds), fold_workers(cfg, device)):
        result.best_epochs.append(res.best_epoch)
        result.histories.append(res.history)
    result.metrics = summarise(w.y, proba, fold, w.participant, w.activities)
    result.metrics["best_epochs"] = list(result.best_epochs)
    result.metrics["epochs_trained"] = [len(h["train_loss"]) for h in result.histories]
    result.metrics["early_stopping"] = fixed_epochs is None
    return result
