"""What `train-ar` does once its spec (:mod:`approach_rl.ar.stage`) says it is stale:
cross-validate each modality's recognizer, write the prediction cache, fit and save the final
models, write reports/ar/."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np
import torch
from approach_rl import atomic, config, errors, executors
from approach_rl.ar import grid
from approach_rl.ar.config import MODALITIES, WHERE_IT_RUNS, ArConfig
from approach_rl.ar.cv import CvResult, cross_validate
from approach_rl.ar.data import Windows, as_sequence, load_windows, reading
from approach_rl.ar.model import Recognizer, predict_logits, softmax
from approach_rl.ar.report import write_grid, write_reports
from approach_rl.ar.stage import (
    ArResult,
    input_path,
    modalities_to_train,
    report_dir,
)
from approach_rl.ar.train import check_machine, cpu_threads, deterministic, fit, resolve_device
from approach_rl.console import info, progress, warn
from approach_rl.paths import Paths

if TYPE_CHECKING:
    from approach_rl.settings import Settings

N_CHECK_WINDOWS = 4
"""Windows whose final-fit probabilities are stored in the model file, so a reload can be
checked against them (``Recognizer.info["check"]``)."""


class _Bar:
    """One progress task per modality and split kind, advanced per epoch of any fold (folds may
    run side by side, so each fold's epochs are counted separately)."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar
        self.tasks: dict[str, int] = {}
        self.done: dict[str, dict[str, int]] = {}
        self.lock = threading.Lock()

    def start(self, label: str, total: int) -> None:
        self.tasks[label] = self.bar.add_task(label, total=total, status="")
        self.done[label] = {}

    def __call__(self, label: str, epoch: int, planned: int, stats: dict[str, float]) -> None:
        task_label, fold = label.rsplit(" fold ", 1)
        with self.lock:
            done = self.done[task_label]
            # epoch 0: the fit ended, maybe early; count its whole share
            done[fold] = planned if epoch == 0 else epoch
            update: dict[str, Any] = {"completed": sum(done.values())}
            if epoch:
                acc = f"val acc {stats['val_acc']:.3f}" if "val_acc" in stats else f"train acc {stats['train_acc']:.3f}"
                update["status"] = f"fold {fold} epoch {epoch}  {acc}"
            self.bar.update(self.tasks[task_label], **update)


def _remove_stale(paths: Paths, *, trained: set[str]) -> None:
    """An earlier run's files of a modality this run did not train: beside this run's they
    read as its own (a camera model and confusion matrices after a wearable-only run). A
    modality trained without a final fit (``final_fit = false``) keeps its earlier model."""
    for m in set(MODALITIES) - trained:
        for f in [paths.ar_model(m), *report_dir(paths).glob(f"*_{m}_*"), *report_dir(paths).glob(f"*_{m}.*")]:
            f.unlink(missing_ok=True)


def _kinds_in_order(cfg: ArConfig) -> list[str]:
    # The grouped folds run first: the random folds may reuse their median best epoch.
    return sorted(cfg.split_kinds, key=lambda k: k != "grouped")


def fold_epochs(cfg: ArConfig, kind: str, done: dict[str, CvResult]) -> int | None:
    """The fixed epoch count of ``kind``'s folds given the split kinds ``done`` before it, or
    None for early stopping (bench/bench_ar_real.py uses it too, so both train alike)."""
    if not cfg.early_stopping:
        return cfg.epochs_max
    if kind == "random" and cfg.random_epochs == "from_grouped" and "grouped" in done:
        return done["grouped"].median_best_epoch
    return None


def _final_fit(w: Windows, seqs: np.ndarray, cfg: ArConfig, epochs: int, device: torch.device,
               steps: int, features: int, bar: _Bar) -> Recognizer:
    label = f"{w.modality} final"
    bar.start(label, epochs)
    res = fit(seqs, w.y, len(w.activities), cfg, stream=("ar", w.modality, "final"), device=device,
              epochs=epochs, on_epoch=lambda e, s: bar(f"{label} fold 1/1", e, epochs, s), modality=w.modality)
    check = np.unique(np.linspace(0, len(w) - 1, N_CHECK_WINDOWS).round().astype(np.int64))
    proba = softmax(predict_logits(res.net, seqs[check], device))
    meta = {"epochs": epochs, "n_windows": len(w), "history": res.history, "source": str(w.path),
            "check": {"index": check.tolist(), "proba": proba.tolist()}}
    return Recognizer(res.net.cpu(), modality=w.modality, activities=w.activities, config=config.to_dict(cfg),
                      steps=steps, features=features, info=meta)


NOT_IN_CACHE = ("final_fit", "grid", "grid_units", "grid_split", *WHERE_IT_RUNS)
"""[ar] fields that never change an out-of-fold probability: left out of the cache file, whose
bytes the policy stages hash, so `train-ar --grid` does not re-train both policies."""


def cache_config(cfg: ArConfig) -> dict:
    return {k: v for k, v in config.to_dict(cfg).items() if k not in NOT_IN_CACHE}


def write_cache(target: Path, results: dict[str, CvResult], windows: dict[str, Windows], cfg: ArConfig) -> Path:
    """data/processed/ar_predictions.h5: per modality, one out-of-fold probability vector per
    window, in the input file's order."""
    activities = next(iter(windows.values())).activities
    with atomic.atomic_path(target) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["activities"] = list(activities)
            f.attrs["config"] = json.dumps(cache_config(cfg))
            f.attrs["split"] = cfg.cache_split
            for m, r in results.items():
                w = windows[m]
                g = f.create_group(m)
                g.create_dataset("proba", data=r.proba.astype(np.float32))
                g.create_dataset("y", data=w.y.astype(np.int64))
                g.create_dataset("participant", data=w.participant.astype(object), dtype=h5py.string_dtype("utf-8"))
                g.create_dataset("fold", data=r.fold.astype(np.int64))
                g.attrs["activities"] = list(w.activities)
                g.attrs["split"] = r.kind
    return target


def _check_same_activities(windows: dict[str, Windows]) -> None:
    names = {m: w.activities for m, w in windows.items()}
    if len(set(names.values())) > 1:
        detail = "; ".join(f"{m}: {list(a)}" for m, a in names.items())
        raise errors.InputError(f"expected the same activity list in every dataset, got {detail}: rerun `approach-rl ingest`")


def execute(settings: Settings, paths: Paths) -> ArResult:
    """Cross-validate, cache out-of-fold predictions, fit the final models, report."""
    cfg = settings.ar
    check_machine(cfg)
    readings = {}
    for m in cfg.modalities:
        try:
            readings[m] = reading(m, cfg.steps(m))
        except ValueError as exc:
            raise errors.ConfigError(f"[ar] {exc}") from None
    modalities, skipped = modalities_to_train(cfg, paths)
    if skipped:
        info(f"train-ar: training {' and '.join(modalities)} only; skipped "
             + "; ".join(f"{m} ({why})" for m, why in skipped.items())
             + ": the simulation uses its stand-in recognizer there")
    windows = {m: load_windows(input_path(paths, m), m) for m in modalities}
    _check_same_activities(windows)
    device = resolve_device(cfg.device)
    results: dict[str, dict[str, CvResult]] = {}
    finals: dict[str, Recognizer] = {}
    grids: dict[str, list[dict[str, Any]]] = {}
    with deterministic(device, cpu_threads(cfg.cpu_threads)), progress() as p:
        bar = _Bar(p)
        for m in modalities:
            w = windows[m]
            steps, features = readings[m]
            seqs = as_sequence(w.X, steps, features)
            results[m] = {}
            for kind in _kinds_in_order(cfg):
                fixed = fold_epochs(cfg, kind, results[m])
                bar.start(f"{m} {kind}", cfg.folds * (fixed or cfg.epochs_max))
                results[m][kind] = cross_validate(w, seqs, cfg, kind, device=device, fixed_epochs=fixed, progress=bar)
                _warn_lacking(results[m][kind], w, paths)
            if cfg.final_fit:
                epochs = results[m][cfg.cache_split].median_best_epoch
                finals[m] = _final_fit(w, seqs, cfg, epochs, device, steps, features, bar)
            if cfg.grid:
                grids[m] = _grid(w, cfg, input_path(paths, m), device, bar)
    outputs = [write_cache(paths.ar_predictions, {m: r[cfg.cache_split] for m, r in results.items()}, windows, cfg)]
    for m, rec in finals.items():
        outputs.append(rec.save(paths.ar_model(m)))
    for m, rows in grids.items():
        outputs.append(write_grid(report_dir(paths), m, rows))
    _remove_stale(paths, trained=set(results))
    final_meta = {m: {"epochs": r.info["epochs"], "n_windows": r.info["n_windows"]} for m, r in finals.items()}
    activities = {m: w.activities for m, w in windows.items()}
    outputs.append(write_reports(report_dir(paths), results, activities, config.to_dict(cfg), final_meta,
                                 skipped=skipped))
    metrics = json.loads((report_dir(paths) / "metrics.json").read_text())
    for m, by_kind in metrics.items():
        for k, v in by_kind.items():
            info(f"train-ar: {m} {k} folds: accuracy {v['accuracy_mean']:.2%} +- {v['accuracy_std']:.2%}, "
                 f"macro F1 {v['macro_f1']:.3f} ({v['n_windows']} windows, {v['n_participants']} participants)")
    return ArResult(metrics=metrics, outputs=outputs)


def _warn_lacking(r: CvResult, w: Windows, paths: Paths) -> None:
    """A class in fewer participants than folds leaves some test sets without it: say which,
    since those folds' accuracies do not cover it."""
    lacking = r.folds_lacking()
    if lacking:
        which = "; ".join(f"fold {f + 1} has no {', '.join(w.activities[c] for c in cs)}" for f, cs in lacking.items())
        warn(f"train-ar: {w.modality} {r.kind} folds: {which} in its test set (too few participants "
             f"of them): see {report_dir(paths) / f'folds_{w.modality}_{r.kind}.csv'}")


def _grid(w: Windows, cfg: ArConfig, h5: Path, device: torch.device, bar: _Bar) -> list[dict[str, Any]]:
    """The units grid, each (pair, fold) fit a task on ``[ar] grid_executor``."""
    n = len(grid.pairs(cfg)) * cfg.folds
    ex = executors.make(cfg.grid_executor, grid.fold_task, workers=cfg.grid_workers, tasks=n,
                        address=cfg.grid_address or None, cpus=cpu_threads(cfg.cpu_threads),
                        gpus=1.0 if device.type == "cuda" else 0.0, asked_by=("[ar] cpu_threads =", "--device cuda"))
    label = f"{w.modality} grid"
    bar.start(label, n)
    task = bar.tasks[label]

    def done(r: dict[str, Any]) -> None:
        bar.bar.update(task, advance=1, status=f"{r['units'][0]}x{r['units'][1]} fold {r['fold'] + 1} "
                                                f"({r['seconds']:.0f} s)")

    rows = grid.run(w, cfg, h5, ex, on_done=done)
    best = max(rows, key=lambda r: r["accuracy_mean"])
    info(f"train-ar: {w.modality} grid: best units {best['units1']}, {best['units2']} "
         f"({best['accuracy_mean']:.2%}) of {len(rows)} pairs x {cfg.folds} folds on {cfg.grid_executor}; "
         "set [ar] units to use them")
    return rows
