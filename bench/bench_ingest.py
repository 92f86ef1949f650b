"""Ingest throughput on the default demo dataset: E4 samples/s, OpenPose frames/s, wall time.

    .venv/bin/python bench/bench_ingest.py              # synth the default demo in a temp folder
    .venv/bin/python bench/bench_ingest.py --raw-dir data/raw
    .venv/bin/python bench/bench_ingest.py --difficulty   # also: how separable the windows are

Target (issue 2): the default demo dataset ingests in under 30 s on 2 CPU cores. ``--difficulty``
prints participant-grouped 5-fold accuracy of a small MLP on hand-made window features, a quick
proxy for how hard the demo is for a recognizer (the paper: 97.4% wearable, 93.2% camera).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import torch
from approach_rl import ingest, runner, synth
from approach_rl.console import set_verbosity
from approach_rl.ingest import e4, manifest, openpose
from approach_rl.paths import Paths
from approach_rl.settings import Settings


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--raw-dir", type=Path, help="an existing raw folder (default: synth one)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--difficulty", action="store_true", help="also run the separability proxy")
    args = ap.parse_args()
    torch.set_num_threads(1)
    set_verbosity(-1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        raw = args.raw_dir
        if raw is None:
            raw = tmp / "raw"
            t0 = time.perf_counter()
            runner.run_stage(synth.STAGE, Settings(), paths=Paths(raw=raw, processed=tmp / "synth-lock"))
            print(f"synth (default demo): {time.perf_counter() - t0:.1f} s")
        paths = Paths(raw=raw, processed=tmp / "processed")
        cfg = Settings()
        segs = manifest.read(paths.manifest, raw, cfg.ingest.activities, cfg.ingest.default_fps)
        samples = sum(
            e4.read_acc(e4.acc_file(raw / r)).xyz_g.shape[0]
            for r in dict.fromkeys(s.recording for s in segs if s.modality == "wearable")
        )
        frames = sum(
            len(openpose.frame_files(raw / r))
            for r in dict.fromkeys(s.recording for s in segs if s.modality == "camera")
        )
        for i in range(args.repeats):
            t0 = time.perf_counter()
            res = runner.run_stage(ingest.STAGE, cfg, paths=paths, force=True).result
            wall = time.perf_counter() - t0
            print(
                f"ingest run {i + 1}: {wall:.1f} s wall for {samples:,} E4 samples and {frames:,} OpenPose "
                f"frames -> {res.windows['wearable']:,} wearable + {res.windows['camera']:,} camera windows"
            )
        for name, modality, n in (("E4 samples/s", "wearable", samples), ("OpenPose frames/s", "camera", frames)):
            t0 = time.perf_counter()
            _only(paths, cfg, modality, tmp)
            print(f"{name}: {n / (time.perf_counter() - t0):,.0f} (ingest of the {modality} rows alone)")
        t0 = time.perf_counter()
        runner.run_stage(ingest.STAGE, cfg, paths=paths)
        print(f"cached re-run (hashing every input): {time.perf_counter() - t0:.1f} s")
        if args.difficulty:
            for modality in ("wearable", "camera"):
                accs = difficulty(paths.processed / f"{modality}.h5", modality)
                print(f"difficulty proxy, {modality}: grouped 5-fold accuracy "
                      f"{100 * np.mean(accs):.1f}% +- {100 * np.std(accs):.1f}%")


def _only(paths: Paths, cfg: Settings, modality: str, tmp: Path) -> None:
    """Ingest one modality's manifest rows alone (a filtered copy of the manifest)."""
    sub = tmp / f"only-{modality}"
    sub.mkdir(exist_ok=True)
    lines = paths.manifest.read_text(encoding="utf-8").splitlines()
    keep = [lines[0]] + [ln for ln in lines[1:] if f",{modality}," in ln]
    (sub / "manifest.csv").write_text("\n".join(keep) + "\n", encoding="utf-8")
    for child in paths.raw.iterdir():
        link = sub / child.name
        if child.name != "manifest.csv" and not link.exists():
            link.symlink_to(child.resolve())
    runner.run_stage(ingest.STAGE, cfg, paths=Paths(raw=sub, processed=tmp / f"processed-{modality}"),
                     force=True)


def _features(X: np.ndarray, modality: str) -> np.ndarray:
    S = X.reshape(len(X), 1024, 3) if modality == "wearable" else X.reshape(len(X), 100, 36)
    F = [S.mean(1), S.std(1), np.abs(np.diff(S, axis=1)).mean(1),
         np.percentile(S, 10, axis=1), np.percentile(S, 90, axis=1)]
    if modality == "wearable":
        sp = np.abs(np.fft.rfft(S - S.mean(1, keepdims=True), axis=1))
        F += [sp[:, a:b].mean(1) for a, b in ((1, 16), (16, 48), (48, 128), (128, 513))]
    return np.concatenate(F, 1).astype(np.float32)


def difficulty(path: Path, modality: str, folds: int = 5, seed: int = 0) -> list[float]:
    """Per-fold accuracy of a 64-unit MLP on window features, folds grouped by participant."""
    with h5py.File(path) as f:
        X, y, part = f["X"][:], f["y"][:], f["participant"].asstr()[:]
    F = _features(X, modality)
    ids = np.unique(part)
    np.random.default_rng(seed).shuffle(ids)
    accs = []
    for held in np.array_split(ids, folds):
        te = np.isin(part, held)
        mu, sd = F[~te].mean(0), F[~te].std(0) + 1e-6
        A, Y = torch.tensor((F - mu) / sd), torch.tensor(y)
        g = torch.Generator().manual_seed(seed)
        net = torch.nn.Sequential(torch.nn.Linear(A.shape[1], 64), torch.nn.ReLU(), torch.nn.Linear(64, int(y.max()) + 1))
        for p in net.parameters():
            torch.nn.init.normal_(p, std=0.1, generator=g)
        opt = torch.optim.Adam(net.parameters(), 1e-2, weight_decay=1e-4)
        for _ in range(300):
            opt.zero_grad()
            torch.nn.functional.cross_entropy(net(A[~te]), Y[~te]).backward()
            opt.step()
        accs.append(float((net(A[te]).argmax(1) == Y[te]).float().mean()))
    return accs


if __name__ == "__main__":
    main()
