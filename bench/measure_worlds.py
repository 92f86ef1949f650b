"""Measure P1, P2 and the scripted navigator in each world of issue 11 item 6.

For one combination of ``[sim] start`` x ``[sim] view_check`` (and a seed, and optionally
P1's episode count) this copies a finished demo project, writes its approach-rl.toml, runs
``train-policy p1 --force``, ``train-policy p2 --force`` and ``evaluate`` there, and appends
one JSON line of the figures docs/simulation.md's table needs to ``--out``.

    python bench/measure_worlds.py --demo /tmp/demo2 --start room --view-check every_step \
        --seed 0 [--p1-episodes 400000] [--p1-only] --out /tmp/worlds.jsonl

``--table FILE.jsonl`` prints the markdown table of every line measured so far instead.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

CLI = Path(__file__).resolve().parents[1] / ".venv" / "bin" / "approach-rl"
PAPER = {"p1_train": 82.11, "p1p2": 82.46, "impact": 64.59, "closer_m": 0.26}


def run_combo(a: argparse.Namespace) -> dict:
    name = f"w-{a.start}-{a.view_check}-s{a.seed}" + (f"-e{a.p1_episodes}" if a.p1_episodes else "")
    work = Path(a.work) / name
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(a.demo, work)
    toml = [f'[sim]\nstart = "{a.start}"\nview_check = "{a.view_check}"\n',
            f"[policy.p1]\nseed = {a.seed}\n" + (f"episodes = {a.p1_episodes}\n" if a.p1_episodes else ""),
            f"[policy.p2]\nseed = {a.seed}\n"]
    (work / "approach-rl.toml").write_text("\n".join(toml))
    times = {}
    stages = [["train-policy", "p1", "--force"]] + ([] if a.p1_only else [["train-policy", "p2", "--force"], ["evaluate"]])
    for stage in stages:
        t0 = time.perf_counter()
        with open(work / "measure.log", "a") as log:
            rc = subprocess.run([str(CLI), *stage], cwd=work, stdout=log, stderr=subprocess.STDOUT).returncode
        times[" ".join(stage[:2])] = round(time.perf_counter() - t0, 1)
        if rc:
            sys.exit(f"{name}: {' '.join(stage)} failed (rc {rc}), see {work / 'measure.log'}")
    p1 = json.loads((work / "reports/policy/p1_test.json").read_text())
    head = {} if a.p1_only else json.loads((work / "reports/tables/headline.json").read_text())
    row = {
        "combo": name, "start": a.start, "view_check": a.view_check, "seed": a.seed,
        "p1_episodes": p1["training"]["episodes"],
        "p1_test_pct": 100 * p1["success_rate"],
        "p1_per_activity_pct": {k: 100 * v for k, v in p1["per_activity"].items()},
        "p1_end_reasons": p1["end_reasons"],
        "p1_train_pct": 100 * p1["training"]["success_rate"],
        "p1_final_train_pct": 100 * p1["training"]["final_train_success_rate"],
        "scripted_pct": 100 * p1["scripted"]["success_rate"],
        "scripted_per_activity_pct": {k: 100 * v for k, v in p1["scripted"]["per_activity"].items()},
        "scripted_end_reasons": p1["scripted"]["end_reasons"],
        "p1_mean_length": p1["mean_length"], "scripted_mean_length": p1["scripted"]["mean_length"],
        "p1p2_pct": head.get("p1p2_success_rate_pct"), "impact_pct": head.get("impact_pct"),
        "closer_m": head.get("p2_closer_m"),
        "p2_share_best_constant_to_oracle": head.get("p2_share_best_constant_to_oracle"),
        "p2_share_lookup_to_bayes": head.get("p2_share_lookup_to_bayes"),
        "seconds": times,
    }
    with open(a.out, "a") as f:
        f.write(json.dumps(row) + "\n")
    return row


def pct(v) -> str:
    return "- (P1 only)" if v is None else f"{v:.2f}%"


def table(path: str) -> str:
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    out = ["| start | view_check | seed | P1 episodes | P1 test success (worst activity) | P1 training success | "
           "scripted success (worst) | P1+P2 success | Impact | P2 closer by |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        worst = min(r["p1_per_activity_pct"].items(), key=lambda kv: kv[1])
        sworst = min(r["scripted_per_activity_pct"].items(), key=lambda kv: kv[1])
        out.append(f"| {r['start']} | {r['view_check']} | {r['seed']} | {r['p1_episodes']:,} | "
                   f"{r['p1_test_pct']:.2f}% ({worst[0]} {worst[1]:.2f}%) | {r['p1_train_pct']:.2f}% | "
                   f"{r['scripted_pct']:.2f}% ({sworst[0]} {sworst[1]:.2f}%) | {pct(r['p1p2_pct'])} | "
                   f"{pct(r['impact_pct'])} | {'-' if r['closer_m'] is None else format(r['closer_m'], '.2f') + ' m'} |")
    out.append(f"| paper | | | 180,000 | (not reported) | {PAPER['p1_train']}% | | {PAPER['p1p2']}% | "
               f"{PAPER['impact']}% | {PAPER['closer_m']} m |")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demo", default="/tmp/demo2")
    p.add_argument("--work", default="/tmp")
    p.add_argument("--start", choices=["constrained", "room"], default="constrained")
    p.add_argument("--view-check", choices=["end", "every_step"], default="end")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--p1-episodes", type=int, default=0, help="0: the config's default")
    p.add_argument("--p1-only", action="store_true", help="train and test P1 only (no P2, no evaluate)")
    p.add_argument("--out", default="/tmp/worlds.jsonl")
    p.add_argument("--table", metavar="JSONL", help="print the table of a results file and exit")
    a = p.parse_args()
    if a.table:
        print(table(a.table))
        return
    print(json.dumps(run_combo(a), indent=1))


if __name__ == "__main__":
    main()
