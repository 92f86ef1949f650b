"""Ingest throughput on the default demo dataset: E4 samples/s, OpenPose frames/s, wall time.

    .venv/bin/python bench/bench_ingest.py              # synth the default demo in a temp folder
    .venv/bin/python bench/bench_ingest.py --raw-dir data/raw

Target (issue 2): the default demo dataset ingests in under 30 s on 2 CPU cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch
from approach_rl import ingest, synth
from approach_rl.console import set_verbosity
from approach_rl.ingest import e4, manifest, openpose
from approach_rl.paths import Paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--raw-dir", type=Path, help="an existing raw folder (default: synth one)")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    set_verbosity(-1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        raw = args.raw_dir
        if raw is None:
            raw = tmp / "raw"
            t0 = time.perf_counter()
            synth.run(synth.SynthConfig(), paths=Paths(raw=raw, processed=tmp / "synth-lock"))
            print(f"synth (default demo): {time.perf_counter() - t0:.1f} s")
        paths = Paths(raw=raw, processed=tmp / "processed")
        cfg = ingest.IngestConfig()
        segs = manifest.read(paths.manifest, raw, cfg.activities, cfg.default_fps)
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
            res = ingest.run(cfg, paths=paths, force=True)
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
        ingest.run(cfg, paths=paths)
        print(f"cached re-run (hashing every input): {time.perf_counter() - t0:.1f} s")


def _only(paths: Paths, cfg: ingest.IngestConfig, modality: str, tmp: Path) -> None:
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
    ingest.run(cfg, paths=Paths(raw=sub, processed=tmp / f"processed-{modality}"), force=True)


if __name__ == "__main__":
    main()
