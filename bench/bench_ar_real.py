"""Recognizers against two feature baselines on real windows, on the folds train-ar uses.

    python bench/bench_ar_real.py --data <project>/data/processed [--options lstm-paper,lstm,cnn]

Reads ``wearable.h5`` as ingest wrote it, assigns the grouped and random folds exactly as
``train-ar`` does (pipeline/ar/cv.py ``assign_folds``: same seed, same streams), and reports
per split kind the mean +- std over folds of:

- ``features+logreg`` / ``features+hgb``: per axis and the magnitude, mean, std, 10/50/90th
  percentiles and the log power in 8 equal bands of 0-16 Hz (52 features); standardised
  logistic regression, and scikit-learn's HistGradientBoostingClassifier (defaults, seed 0);
- each recognizer option, through ``cross_validate`` as train-ar runs it (random folds trained
  for the grouped folds' median best epoch, the default ``random_epochs``).

Options are named ``[ar]`` overrides (OPTIONS below); ``--set key=value`` adds to all of them
and wins over an option's own value for that key.
``--set early_stopping=false --set epochs_max=N`` trains every fold for N epochs without early
stopping (how far the LSTM gets when a one-person validation hold-out does not stop it:
docs/activity_recognition.md).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from approach_rl.ar.config import ArConfig
from approach_rl.ar.cv import assign_folds, cross_validate
from approach_rl.ar.data import as_sequence, load_windows, reading
from approach_rl.ar.features import window_features
from approach_rl.ar.run import fold_epochs
from approach_rl.ar.train import deterministic
from approach_rl.config import load_toml

NO_AUGMENT = {"augment_rotation_deg": 0.0, "augment_scale": 0.0, "augment_jitter_g": 0.0, "augment_shift_samples": 0}
OPTIONS: dict[str, dict] = {
    "lstm-paper": {"model": "lstm", **NO_AUGMENT},
    "lstm": {"model": "lstm"},
    "lstm-summary": {"model": "lstm", "wearable_reading": "summary", "lstm_output": "mean"},
    "lstm-rot30": {"model": "lstm", "augment_rotation_deg": 30.0},
    "cnn": {"model": "cnn", "augment_rotation_deg": 30.0},
    "cnn-noaug": {"model": "cnn", **NO_AUGMENT},
    "gb": {"model": "gb"},
}
"""``lstm-paper``: the LSTM's training before issue 13 (no augmentation; constant rate, the
default); ``lstm``: the current default; ``lstm-summary``: the LSTM reading step summaries,
the steps' mean to the softmax; ``lstm-rot30`` and ``cnn``: rotation augmentation up to
30 degrees (the rows of docs/activity_recognition.md); ``cnn-noaug``: the CNN without it;
``gb``: ``[ar] model = "gb"``, the features+hgb baseline as a recognizer (through train-ar's
folds and model file);
``real-wrist``: the ``[ar]`` table of configs/real-wrist.toml."""

REAL_WRIST = Path(__file__).resolve().parents[1] / "configs" / "real-wrist.toml"


def _real_wrist() -> dict:
    """``configs/real-wrist.toml``'s ``[ar]`` table (its ``modalities`` aside: the bench reads
    the wearable windows only), so the option and the file cannot drift apart."""
    table = dict(load_toml(REAL_WRIST)["ar"])
    table.pop("modalities", None)
    return table


OPTIONS["real-wrist"] = _real_wrist()

def features(X: np.ndarray) -> np.ndarray:
    """(N, 3072) sample-major windows -> (N, 52): the features ``[ar] model = "gb"`` reads
    (pipeline/ar/features.py), so the baselines and the option cannot drift apart."""
    return window_features(torch.as_tensor(X.reshape(len(X), -1, 3)), accelerometer=True).numpy()


def baseline(name: str, F: np.ndarray, y: np.ndarray, fold: np.ndarray, k: int) -> list[float]:
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    accs = []
    for f in range(k):
        tr, te = fold != f, fold == f
        if name == "features+logreg":
            clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=3000))
        else:
            clf = HistGradientBoostingClassifier(random_state=0)
        clf.fit(F[tr], y[tr])
        accs.append(float((clf.predict(F[te]) == y[te]).mean()))
    return accs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="a project's data/processed folder")
    ap.add_argument("--options", default=";".join(OPTIONS),
                    help="';'-separated names from OPTIONS or JSON [ar] overrides, or none")
    ap.add_argument("--kinds", default="grouped,random")
    ap.add_argument("--set", action="append", default=[], help="[ar] key=value (JSON value) for every option")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", type=Path, help="also write the rows here")
    args = ap.parse_args()
    common = {k: json.loads(v) if v[:1] in "[{0123456789-tf\"" else v
              for k, v in (s.split("=", 1) for s in args.set)}
    base = ArConfig(modalities=("wearable",), cpu_threads=args.threads, **common)
    w = load_windows(args.data / "wearable.h5", "wearable")
    kinds = [k for k in ("grouped", "random") if k in args.kinds.split(",")]
    print(f"# {args.data}: {len(w)} windows, {len(set(w.participant))} participants, "
          f"{base.folds} folds, torch {torch.__version__}, {args.threads} thread(s)")
    rows = []
    F = features(w.X)
    for name in ("features+logreg", "features+hgb"):
        t0, row = time.perf_counter(), {"option": name}
        for kind in kinds:
            acc = baseline(name, F, w.y, assign_folds(w, base, kind), base.folds)
            row[kind] = (float(np.mean(acc)), float(np.std(acc)))
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
        print(_fmt(row, kinds), flush=True)
    for name in [o for o in args.options.split(";") if o and o != "none"]:
        # the command line's --set wins: `--options real-wrist --set epochs_max=25` trains 25
        cfg = replace(base, **{**(OPTIONS[name] if name in OPTIONS else json.loads(name)), **common})
        steps, feats = reading("wearable", cfg.steps("wearable"))
        seqs = as_sequence(w.X, steps, feats)
        t0, row, done = time.perf_counter(), {"option": name}, {}
        with deterministic(torch.device("cpu"), args.threads):
            for kind in sorted(kinds, key=lambda k: k != "grouped"):
                r = done[kind] = cross_validate(w, seqs, cfg, kind, device=torch.device("cpu"),
                                                fixed_epochs=fold_epochs(cfg, kind, done))
                row[kind] = (r.metrics["accuracy_mean"], r.metrics["accuracy_std"])
                row[f"{kind}_epochs"] = r.metrics["best_epochs"]
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
        print(_fmt(row, kinds), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


def _fmt(row: dict, kinds: list[str]) -> str:
    cells = [f"{100 * row[k][0]:.2f}% +- {100 * row[k][1]:.2f}" for k in kinds]
    return f"| {row['option']} | " + " | ".join(cells) + f" | {row['wall_s']:.0f} s | {row.get('grouped_epochs', '')}"


if __name__ == "__main__":
    main()
