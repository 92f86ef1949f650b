"""reports/ar/: metrics.json (the fixed schema), CSV tables, confusion matrices, training
curves and a markdown summary with the paper's figures beside ours."""

from __future__ import annotations

import csv
import io
import json
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from approach_rl import atomic, plotting
from approach_rl.ar.cv import CvResult

METRIC_KEYS = ("accuracy_mean", "accuracy_std", "macro_f1", "n_windows", "n_participants")
"""The keys of reports/ar/metrics.json per modality and split kind (fixed by the issue)."""


def paper_accuracy() -> dict[str, dict[str, float]]:
    """The paper's fivefold accuracy (percent): {"wearable": {"mean": 97.40, "std": 0.36}, ...}."""
    text = resources.files("approach_rl.data").joinpath("paper_results.json").read_text(encoding="utf-8")
    return json.loads(text)["text"]["ar_accuracy_pct"]


def _csv(target: Path, header: list[str], rows: list[list[Any]]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic.write_text(target, buf.getvalue())


def _plot_confusion(cm: np.ndarray, activities: tuple[str, ...], title: str, target: Path) -> None:
    rates = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig, ax = plotting.subplots(figsize=(5.2, 4.4))
    from matplotlib.colors import PowerNorm

    # a power scale: on a linear one an 11% confusion is near white and the errors vanish
    im = ax.imshow(rates, norm=PowerNorm(0.4, vmin=0, vmax=1), cmap="Blues")
    n = len(activities)
    ax.set_xticks(range(n), activities, rotation=45, ha="right")
    ax.set_yticks(range(n), activities)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    for i in range(n):
        for j in range(n):
            ax.text(j, i, f"{cm[i, j]}", ha="center", va="center", fontsize=7,
                    color="white" if rates[i, j] > 0.5 else "black")
    ax.set_title(title + "\n(numbers: windows; colour: share of the true class)", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046, label="share of true class")
    plotting.save(fig, target)


def _plot_curves(res: CvResult, title: str, target: Path) -> None:
    fig, (ax_loss, ax_acc) = plotting.subplots(1, 2, figsize=(9, 3.4))
    for f, h in enumerate(res.histories):
        epochs = np.arange(1, len(h["train_loss"]) + 1)
        ax_loss.plot(epochs, h["train_loss"], label=f"fold {f + 1}")
        (line,) = ax_acc.plot(epochs, h["train_acc"], ls="--", lw=0.8)
        if "val_acc" in h:
            ax_acc.plot(epochs, h["val_acc"], color=line.get_color(), label=f"fold {f + 1}, early-stopping hold-out")
    ax_loss.set_xlabel("epoch")
    ax_loss.set_ylabel("training cross-entropy")
    ax_acc.set_xlabel("epoch")
    ax_acc.set_ylabel("accuracy (dashed: training)")
    for ax in (ax_loss, ax_acc):
        ax.xaxis.get_major_locator().set_params(integer=True)  # epochs, not 1.2, 1.4, ...
    ax_loss.legend(fontsize=7)
    if any("val_acc" in h for h in res.histories):
        ax_acc.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    plotting.save(fig, target)


def write_reports(out: Path, results: dict[str, dict[str, CvResult]], activities: dict[str, tuple[str, ...]],
                  config: dict[str, Any], final: dict[str, dict[str, Any]],
                  skipped: dict[str, str] | None = None) -> Path:
    """Write every report file for ``results[modality][kind]``; returns metrics.json's path.
    ``skipped``: configured modalities that were not trained, and why."""
    out.mkdir(parents=True, exist_ok=True)
    paper = paper_accuracy()
    metrics = {m: {k: {key: r.metrics[key] for key in METRIC_KEYS} for k, r in by_kind.items()}
               for m, by_kind in results.items()}
    details = {m: {k: r.metrics for k, r in by_kind.items()} for m, by_kind in results.items()}
    summary_rows, fold_rows = [], []
    for m, by_kind in results.items():
        acts = activities[m]
        for k, r in by_kind.items():
            mt = r.metrics
            summary_rows.append([m, k, f"{mt['accuracy_mean']:.4f}", f"{mt['accuracy_std']:.4f}",
                                 f"{mt['macro_f1']:.4f}", mt["n_windows"], mt["n_participants"],
                                 f"{paper[m]['mean'] / 100:.4f}", f"{paper[m]['std'] / 100:.4f}"])
            for f, acc in enumerate(mt["fold_accuracy"]):
                fold_rows.append([m, k, f + 1, f"{acc:.4f}", mt["best_epochs"][f], mt["epochs_trained"][f],
                                  int((r.fold == f).sum())])
            _csv(out / f"per_class_{m}_{k}.csv", ["activity", "precision", "recall", "f1", "support"],
                 [[a, f"{v['precision']:.4f}", f"{v['recall']:.4f}", f"{v['f1']:.4f}", v["support"]]
                  for a, v in mt["per_class"].items()])
            _fold_table(out / f"folds_{m}_{k}.csv", r, acts)
            cm = np.asarray(mt["confusion"])
            _csv(out / f"confusion_{m}_{k}.csv", ["true \\ predicted", *acts],
                 [[a, *map(int, cm[i])] for i, a in enumerate(acts)])
            # the figure may be copied alone: it says what +- is, and that random folds flatter
            flatters = "; overlapping windows in train and test flatter it" if k == "random" else ""
            title = (f"{m}, {k} folds: accuracy {mt['accuracy_mean']:.2%} +- {mt['accuracy_std']:.2%} "
                     f"(mean +- sd over {len(mt['fold_accuracy'])} folds{flatters})")
            _plot_confusion(cm, acts, title, out / f"confusion_{m}_{k}.png")
            _plot_curves(r, f"{m}, {k} folds", out / f"curves_{m}_{k}.png")
    _csv(out / "summary.csv", ["modality", "split", "accuracy_mean", "accuracy_std", "macro_f1", "n_windows",
                               "n_participants", "paper_accuracy_mean", "paper_accuracy_std"], summary_rows)
    _csv(out / "folds.csv", ["modality", "split", "fold", "accuracy", "best_epoch", "epochs_trained", "n_test"], fold_rows)
    atomic.write_json(out / "details.json", {"config": config, "metrics": details, "final_fit": final,
                                             "skipped": skipped or {}})
    atomic.write_text(out / "report.md", _markdown(results, paper, config, final, skipped or {}))
    return atomic.write_json(out / "metrics.json", metrics)


def _model_text(config: dict[str, Any]) -> str:
    """What ``[ar] model`` trained, and what it read, in words."""
    model = config.get("model", "lstm")
    if model == "cnn":
        return (f"A 1D convolutional net ({config.get('cnn_channels')} channels) and a softmax layer per "
                "modality, reading every sample (wearable 1024 x 3, camera 100 frames)")
    if model == "gb":
        return ("Window features (level, spread, percentiles and band powers per axis) and gradient-"
                "boosted trees (scikit-learn's HistGradientBoostingClassifier) per modality, reading "
                "every sample (wearable 1024 x 3, camera 100 frames)")
    return (f"Two stacked LSTMs ({config['units'][0]} and {config['units'][1]} units) and a softmax layer per "
            f"modality. Readings: wearable {config['wearable_steps']} steps"
            f"{' of step summaries' if config.get('wearable_reading') == 'summary' else ''}, "
            f"camera {config['camera_steps']} steps")


def _markdown(results: dict[str, dict[str, CvResult]], paper: dict[str, dict[str, float]],
              config: dict[str, Any], final: dict[str, dict[str, Any]], skipped: dict[str, str]) -> str:
    lines = [
        "# Activity recognition",
        "",
        f"{_model_text(config)}, {config['folds']}-fold cross-validation.",
        "",
        "| modality | split | accuracy (mean +- std over folds) | macro F1 | windows | participants | paper |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, by_kind in results.items():
        for k, r in by_kind.items():
            mt = r.metrics
            lines.append(
                f"| {m} | {k} | {mt['accuracy_mean']:.2%} +- {mt['accuracy_std']:.2%} | {mt['macro_f1']:.3f} | "
                f"{mt['n_windows']} | {mt['n_participants']} | {paper[m]['mean']:.2f}% +- {paper[m]['std']:.2f} (fivefold CV; random folds are our reading) |"
            )
    lines += [
        "",
        "The paper's figures come from random folds over windows. Windows of one recording overlap, so "
        "a random split puts near-copies of test windows in the training set; the **grouped** figure "
        "(no participant in both training and test) is the honest estimate of accuracy on a new person, "
        "and it is the one the simulation's prediction cache uses"
        f" (cache split: {config['cache_split']}).",
        "",
    ]
    for m, by_kind in results.items():
        for k, r in by_kind.items():
            if not r.metrics["early_stopping"]:
                why = ("`early_stopping = false`" if not config["early_stopping"]
                       else "the grouped folds' median best epoch")
                lines.append(f"- {m}, {k} folds: trained for {r.metrics['best_epochs'][0]} epochs each ({why}), "
                             "without early stopping.")
    lines += [f"- {m}: not trained ({why}); the simulation uses its stand-in recognizer for that "
              "distance band." for m, why in skipped.items()]
    lines.append("")
    if final:
        lines += ["Final fits (models/ar_<modality>.pt, all windows):", ""]
        lines += [f"- {m}: {v['epochs']} epochs on {v['n_windows']} windows" for m, v in final.items()]
        lines.append("")
    lines += ["Per-class tables: `per_class_<modality>_<split>.csv`; confusion matrices: `confusion_*.csv|png`; "
              "training curves: `curves_*.png`; per-fold figures: `folds.csv`.", ""]
    return "\n".join(lines)


def _fold_table(target: Path, r: CvResult, activities: tuple[str, ...]) -> None:
    """folds_<modality>_<split>.csv: per fold's test set, then over all windows ("all"), the
    windows and the participants of each class; shows how evenly an unbalanced cohort split."""
    if r.fold_windows is None or r.fold_participants is None:
        return
    rows = []
    for f, (windows, people) in enumerate(zip(r.fold_windows, r.fold_participants, strict=True)):
        name = "all" if f == len(r.fold_windows) - 1 else f + 1
        rows += [[name, "windows", *windows.tolist()], [name, "participants", *people.tolist()]]
    _csv(target, ["fold", "count", *activities, "total"], rows)


def write_grid(out: Path, modality: str, rows: list[dict[str, Any]]) -> Path:
    """reports/ar/grid_<modality>.csv: one row per (units1, units2), best first."""
    rows = sorted(rows, key=lambda r: -r["accuracy_mean"])
    target = out / f"grid_{modality}.csv"
    _csv(target, ["units1", "units2", "accuracy_mean", "accuracy_std", "macro_f1"],
         [[r["units1"], r["units2"], f"{r['accuracy_mean']:.4f}", f"{r['accuracy_std']:.4f}", f"{r['macro_f1']:.4f}"]
          for r in rows])
    return target
