"""Benchmark: a 4-variant sweep that changes only P2's config, --workers 1 against --workers 2,
each on a store already holding the shared stages (synth .. train-policy p1). The variants run
the demo's default stages (about 25 s each; the whole script about 5 min); ``--quick`` runs
``sweep --quick`` instead (about 4 s a variant, where the sweep's fixed cost weighs most).

Prints both wall times, their ratio (target, issue 12: >= 1.7x on 2 cores), the per-variant
overhead (process start, config, hashing, linking, summary: wall time less the stages' own
seconds, per variant; target <= 2 s locally, 5 s on Ray) and whether the summary rows agree.

    .venv/bin/python bench/bench_sweep.py [--quick] [--ray] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

AXIS = "policy.p2.lr=0.005,0.01,0.02,0.04"
BIN = Path(sys.executable).with_name("approach-rl")


QUICK: list[str] = []
"""``--quick`` sets it to ``["--quick"]``: each variant's stages shrink from ~25 s to ~4 s."""


def sweep(folder: Path, name: str, *extra: str) -> float:
    cmd = [str(BIN), "-q", "sweep", *QUICK, "--set", AXIS, "--name", name, *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=folder, check=True)
    return time.perf_counter() - t0


def measure(folder: Path, label: str, *extra: str) -> dict:
    folder.mkdir(parents=True)
    sweep(folder, "warm", "--until", "train-policy p1", "--workers", "1")  # the shared stages
    wall = sweep(folder, label, *extra)
    results = json.loads((folder / "runs" / label / "sweep.json").read_text())["results"]
    stage_s = sum(r["stage_seconds"] for r in results.values())
    rows = json.loads((folder / "reports" / "sweep" / label / "summary.json").read_text())
    return {"wall": wall, "stage_seconds": stage_s, "n": len(results),
            "in_worker_overhead": max(r["overhead_seconds"] for r in results.values()),
            "rows": [{k: v for k, v in r.items() if k != "report"} for r in rows["per_seed"]]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ray", action="store_true", help="also the Ray executor (local instance)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the folders here")
    ap.add_argument("--quick", action="store_true",
                    help="`sweep --quick` variants (about 1 min in all) instead of the demo's defaults")
    args = ap.parse_args()
    if args.quick:
        QUICK.append("--quick")
    base = args.keep or Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    runs = {"w1": measure(base / "w1", "w1", "--workers", "1"),
            "w2": measure(base / "w2", "w2", "--workers", "2")}
    if args.ray:
        runs["ray"] = measure(base / "ray", "ray", "--executor", "ray")
    for k, m in runs.items():
        # serial: what the sweep adds to the stages; per variant
        over = (m["wall"] - m["stage_seconds"]) / m["n"] if k == "w1" else None
        print(f"{k}: {m['wall']:.1f} s wall for {m['n']} variants, stages {m['stage_seconds']:.1f} s"
              + (f", overhead {over:.2f} s per variant" if over is not None else "")
              + f", in-worker overhead at most {m['in_worker_overhead']:.2f} s")
    print(f"speed-up workers 2 over 1: {runs['w1']['wall'] / runs['w2']['wall']:.2f}x (target >= 1.7x)")
    for k in runs:
        if k != "w1":
            same = runs[k]["rows"] == runs["w1"]["rows"]
            print(f"summary rows {k} == w1: {same}")
    if args.keep is None:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
