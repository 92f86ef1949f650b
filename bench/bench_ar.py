"""Activity-recognition benchmarks: training and inference windows/s per modality and input
reading on CPU, grouped-fold accuracy per reading on a dataset, and the whole `train-ar` stage.

    python bench/bench_ar.py                      # speed per reading (about a minute)
    python bench/bench_ar.py --data /tmp/ardemo/data/processed --accuracy
    python bench/bench_ar.py --data /tmp/ardemo/data/processed --stage
    python bench/bench_ar.py --data /tmp/paper/data/processed --epoch-time --batch 64 512

--accuracy cross-validates every reading on grouped folds (the 1024-step reading takes most of
an hour on 2 cores; --readings picks a subset). --stage times `approach-rl train-ar` with the
default config on a copy of the dataset. --epoch-time trains grouped fold 0 of each modality for
one epoch per --batch size, one torch thread (what each of train-ar's fold workers gets), and
prints seconds per epoch: at the paper's size (configs/paper-size.toml) a whole stage takes too
long to time for every setting. Figures are printed; docs/activity_recognition.md
records the ones measured for the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from approach_rl import ACTIVITIES, ar, runner
from approach_rl.ar import ArConfig
from approach_rl.ar.cv import cross_validate
from approach_rl.ar.data import as_sequence, load_windows, reading
from approach_rl.ar.model import ArNet, predict_logits
from approach_rl.ar.train import bf16_fails, deterministic
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from torch import nn

READINGS = {"wearable": [1024, 256, 128, 64, 32], "camera": [100, 50, 25]}
"""Time steps per reading benchmarked, per modality."""


def train_rate(steps: int, features: int, cfg: ArConfig, seconds: float, bf16: bool = False) -> float:
    """Training windows/s: RMSprop steps on random batches for about ``seconds``."""
    net = ArNet(features, cfg.units, len(ACTIVITIES))
    opt = torch.optim.RMSprop(net.parameters(), lr=cfg.learning_rate, alpha=cfg.rmsprop_rho, eps=1e-7)
    g = torch.Generator().manual_seed(0)
    x = torch.randn(cfg.batch_size, steps, features, generator=g)
    y = torch.randint(0, len(ACTIVITIES), (cfg.batch_size,), generator=g)

    def step() -> None:
        opt.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = net(x)
        nn.functional.cross_entropy(out.float(), y).backward()
        opt.step()

    step()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or n == 0:
        step()
        n += cfg.batch_size
    return n / (time.perf_counter() - t0)


def infer_rate(steps: int, features: int, cfg: ArConfig, seconds: float, threads: int) -> float:
    net = ArNet(features, cfg.units, len(ACTIVITIES))
    X = np.random.default_rng(0).standard_normal((1024, steps, features)).astype(np.float32)
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        predict_logits(net, X[:64], torch.device("cpu"))
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds or n == 0:
            predict_logits(net, X, torch.device("cpu"))
            n += len(X)
        return n / (time.perf_counter() - t0)
    finally:
        torch.set_num_threads(old)


def bench_speed(cfg: ArConfig, seconds: float, threads: int, readings: dict[str, list[int]]) -> None:
    print(f"# speed: torch {torch.__version__}, {threads} threads, batch {cfg.batch_size}, units {cfg.units}")
    print(f"{'modality':9} {'reading':>12} {'train w/s':>10} {'bf16 train':>10} {'infer 1 thr':>11} {'infer {0} thr':>11}".format(threads))
    torch.set_num_threads(threads)
    no_bf16 = bf16_fails("lstm", torch.device("cpu"))
    if no_bf16:
        print(f"# no bf16 column: {no_bf16}")
    for m, steps_list in readings.items():
        for steps in steps_list:
            s, f = reading(m, steps)
            tr = train_rate(s, f, cfg, seconds)
            bf = "n/a" if no_bf16 else f"{train_rate(s, f, cfg, seconds, bf16=True):.0f}"
            i1 = infer_rate(s, f, cfg, seconds, 1)
            i2 = infer_rate(s, f, cfg, seconds, threads)
            print(f"{m:9} {f'{s} x {f}':>12} {tr:10.0f} {bf:>10} {i1:11.0f} {i2:11.0f}", flush=True)


def bench_accuracy(cfg: ArConfig, data: Path, readings: dict[str, list[int]]) -> None:
    print(f"# grouped {cfg.folds}-fold accuracy per reading on {data} (epochs_max {cfg.epochs_max}, "
          f"patience {cfg.patience_epochs}, bf16 {cfg.autocast_bf16})")
    print(f"{'modality':9} {'reading':>12} {'accuracy':>17} {'macro F1':>8} {'epochs':>16} {'wall s':>7}")
    device = torch.device("cpu")
    for m, steps_list in readings.items():
        w = load_windows(data / f"{m}.h5", m)
        for steps in steps_list:
            s, f = reading(m, steps)
            c = dataclasses.replace(cfg, **{f"{m}_steps": steps})
            t0 = time.perf_counter()
            with deterministic(device, torch.get_num_threads()):
                r = cross_validate(w, as_sequence(w.X, s, f), c, "grouped", device=device)
            mt = r.metrics
            print(f"{m:9} {f'{s} x {f}':>12} {mt['accuracy_mean']:8.2%} +- {mt['accuracy_std']:5.2%} "
                  f"{mt['macro_f1']:8.3f} {str(r.best_epochs):>16} {time.perf_counter() - t0:7.0f}", flush=True)


def bench_epoch(cfg: ArConfig, data: Path, batches: list[int]) -> None:
    from approach_rl.ar.cv import assign_folds, fit_fold

    torch.set_num_threads(1)
    device = torch.device("cpu")
    print(f"# one training epoch of grouped fold 0 on {data}, 1 thread, units {cfg.units}")
    for m in cfg.modalities:
        t0 = time.perf_counter()
        w = load_windows(data / f"{m}.h5", m)
        s, f = reading(m, getattr(cfg, f"{m}_steps"))
        seqs = as_sequence(w.X, s, f)
        fold = assign_folds(w, cfg, "grouped")
        load = time.perf_counter() - t0
        for b in batches:
            c = dataclasses.replace(cfg, batch_size=b)
            t0 = time.perf_counter()
            with deterministic(device, 1):
                _, test, proba = fit_fold(w, seqs, c, "grouped", fold, 0, device=device, fixed_epochs=1)
            sec = time.perf_counter() - t0
            n_train = int((fold != 0).sum())
            acc = float((proba.argmax(1) == w.y[test]).mean())
            print(f"{m:9} {len(w.y):6d} windows (load {load:.0f} s), batch {b:4d}: {sec:6.1f} s an epoch "
                  f"of {n_train} windows ({n_train / sec:5.0f} windows/s); fold-0 accuracy after it "
                  f"{acc:.2%}", flush=True)


def bench_stage(cfg: ArConfig, data: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        paths = Paths(raw=Path(tmp) / "raw", processed=Path(tmp) / "processed",
                      models=Path(tmp) / "models", reports=Path(tmp) / "reports")
        paths.processed.mkdir(parents=True)
        for m in cfg.modalities:
            shutil.copy(data / f"{m}.h5", paths.processed / f"{m}.h5")
        t0 = time.perf_counter()
        res = runner.run_stage(ar.STAGE, Settings(ar=cfg), paths=paths, force=True).result
        wall = time.perf_counter() - t0
    print(f"# whole train-ar stage on {data}: {wall:.0f} s wall ({wall / 60:.1f} min), "
          f"threads {torch.get_num_threads()}")
    for m, by_kind in res.metrics.items():
        for k, v in by_kind.items():
            print(f"{m:9} {k:8} accuracy {v['accuracy_mean']:.2%} +- {v['accuracy_std']:.2%}  macro F1 "
                  f"{v['macro_f1']:.3f}  windows {v['n_windows']}  participants {v['n_participants']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, help="folder with wearable.h5 and camera.h5 (for --accuracy, --stage, --epoch-time)")
    ap.add_argument("--accuracy", action="store_true", help="grouped-fold accuracy per reading")
    ap.add_argument("--stage", action="store_true", help="time the whole stage with the default config")
    ap.add_argument("--epoch-time", action="store_true", help="seconds per training epoch, fold 0")
    ap.add_argument("--batch", type=int, nargs="*", default=[64], help="batch sizes for --epoch-time")
    ap.add_argument("--readings", nargs="*", default=None, help="e.g. wearable:128 wearable:1024 camera:100")
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds per speed measurement")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--epochs", type=int, default=None, help="epochs_max override for --accuracy")
    ap.add_argument("--bf16", action="store_true", help="train under bf16 autocast in --accuracy")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    readings = READINGS
    if args.readings:
        readings = {}
        for item in args.readings:
            m, steps = item.split(":")
            readings.setdefault(m, []).append(int(steps))
    cfg = ArConfig(device="cpu", cpu_threads=args.threads)
    if args.epochs:
        cfg = dataclasses.replace(cfg, epochs_max=args.epochs)
    if args.bf16:
        cfg = dataclasses.replace(cfg, autocast_bf16=True)
    if (args.accuracy or args.stage or args.epoch_time) and args.data is None:
        ap.error("--accuracy, --stage and --epoch-time need --data")
    if args.epoch_time:
        bench_epoch(cfg, args.data, args.batch)
    elif args.stage:
        bench_stage(cfg, args.data)
    elif args.accuracy:
        bench_accuracy(cfg, args.data, readings)
    else:
        bench_speed(cfg, args.seconds, args.threads, readings)


if __name__ == "__main__":
    main()
