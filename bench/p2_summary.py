"""Issue 11 item 7: one P2 run's figures from a project folder after train-policy p2 + evaluate.

    python bench/p2_summary.py PROJECT_DIR NAME SECONDS [--out results.jsonl]

Reads reports/tables/{headline,table4}.json, reports/tables/episodes.csv (per-hand-over rewards
of every last-step method on the same hand-overs) and reports/policy/p2_curves.csv. The share
(R_P2 - R_best_constant) / (R_oracle - R_best_constant) gets a paired bootstrap 95% CI over the
hand-overs (2,000 resamples), so budgets can be compared against it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd


def share(p2, best, oracle):
    return (p2.mean() - best.mean()) / (oracle.mean() - best.mean())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("project")
    ap.add_argument("name")
    ap.add_argument("seconds", type=float)
    ap.add_argument("--out", default=None)
    ap.add_argument("--cpu", type=float, default=None, help="user+sys CPU seconds of train-policy p2")
    a = ap.parse_args()
    root = Path(a.project)
    head = json.loads((root / "reports/tables/headline.json").read_text())
    df = pd.read_csv(root / "reports/tables/episodes.csv")
    df = df[df["p1_success"].astype(str).isin(["True", "1", "true"])]
    consts = [c for c in df.columns if c.startswith("ls_a") and c.endswith("_reward")]
    means = {c: df[c].mean() for c in consts}
    best = max(means, key=means.get)
    p2, orc, bc, rnd = (df[c].to_numpy(float) for c in ("ls_p2_reward", "ls_oracle_reward", best, "ls_random_reward"))
    s = share(p2, bc, orc)
    g = np.random.default_rng(0)
    boots = []
    for _ in range(2000):
        i = g.integers(0, len(p2), len(p2))
        boots.append(share(p2[i], bc[i], orc[i]))
    lo, hi = np.percentile(boots, [2.5, 97.5])
    curve = pd.read_csv(root / "reports/policy/p2_curves.csv")
    fails = int((~df["ls_p2_success"].astype(str).isin(["True", "1", "true"])).sum())
    row = {"name": a.name, "train_p2_s": a.seconds, "train_p2_cpu_s": a.cpu, "updates": int(len(curve)),
           "episodes": int(curve["episodes"].iloc[-1]),
           "R_p2": float(p2.mean()), "R_best_constant": float(bc.mean()),
           "best_constant": best.replace("ls_", "").replace("_reward", ""),
           "R_oracle": float(orc.mean()), "R_random": float(rnd.mean()),
           "share_best_constant_to_oracle": float(s), "share_ci95": [float(lo), float(hi)],
           "share_random_to_oracle": float(head["p2_share_random_to_oracle"]),
           "share_lookup_to_bayes": float(head["p2_share_lookup_to_bayes"]),
           "impact_pct": float(head["impact_pct"]), "p2_closer_m": float(head["p2_closer_m"]),
           "p1p2_success_pct": float(head["p1p2_success_rate_pct"]), "p2_failed_last_steps": fails}
    print(json.dumps(row))
    if a.out:
        with open(a.out, "a") as f:
            f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
