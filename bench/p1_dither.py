"""Issue 11 item 5: where and why a trained P1 times out (measurement only, no training).

    python bench/p1_dither.py PROJECT_DIR [--episodes 9000] [--test-seed 1]

For every ``models/p1*.pt`` in PROJECT_DIR: greedy test success per activity (the same keys
as train-policy's test when --episodes 9000 --test-seed 1), the timeout share per activity,
and for the timed-out episodes the state the robot ends up cycling in: d and alpha at the
last step, the action pattern of the last 10 steps, and the policy's probabilities there.
Also the same episodes played with the policy *sampled* (what training sees).
"""

from __future__ import annotations

import argparse
import glob
import json
from collections import Counter
from pathlib import Path

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.paths import Paths
from approach_rl.policy.net import load_policy
from approach_rl.policy.world import load_world
from approach_rl.sim import core, rollout


def analyse(net, world, keys, letters):
    ep = rollout.play(world, keys, lambda o: net.act(o, greedy=True), trace=True)
    to = ep.end_code == core.TIMEOUT
    out = {"success": float(ep.success.mean()),
           "per_activity": {a: float(ep.success[ep.activity == k].mean()) for k, a in enumerate(ACTIVITIES)},
           "timeout_per_activity": {a: float(to[ep.activity == k].mean()) for k, a in enumerate(ACTIVITIES)},
           "end_reasons": {core.END_REASONS[i]: int(c) for i, c in enumerate(np.bincount(ep.end_code)) if c}}
    idx = np.flatnonzero(to)
    if idx.size:
        T = ep.actions.shape[0]
        last_obs = ep.obs[T - 1, idx]  # the observation of the 50th action
        d, alpha = last_obs[:, 0], np.rad2deg(last_obs[:, 1])
        pats = Counter("".join(letters[a] for a in ep.actions[T - 10:, i]) for i in idx)
        p = net.probs(last_obs)
        # how many forward steps before the cycle; the d where the last FWD left it
        n_fwd = (ep.actions[:, idx] == 0).sum(0)
        out["timeouts"] = {
            "n": int(idx.size),
            "activities": dict(Counter(ACTIVITIES[a] for a in ep.activity[idx])),
            "d_last": [float(np.min(d)), float(np.median(d)), float(np.max(d))],
            "alpha_last_deg": [float(np.min(alpha)), float(np.median(alpha)), float(np.max(alpha))],
            "abs_alpha_deg_median": float(np.median(np.abs(alpha))),
            "last10_patterns": dict(pats.most_common(4)),
            "fwd_steps": [int(np.min(n_fwd)), int(np.max(n_fwd))],
            "probs_at_last_obs_mean": [float(x) for x in p.mean(0)],
            "start_d": [float(np.min(ep.start_obs[idx, 0])), float(np.max(ep.start_obs[idx, 0]))],
        }
        # what the same states look like one FWD later: does FWD end the episode in range?
        st_lo = world.stop_lo[ep.activity[idx]]
        st_hi = world.stop_hi[ep.activity[idx]]
        out["timeouts"]["d_minus_stop_hi"] = [float(np.min(d - st_hi)), float(np.max(d - st_hi))]
        out["timeouts"]["d_after_fwd_in_range"] = float(np.mean((d - 0.4 >= st_lo) & (d - 0.4 <= st_hi)))
        out["timeouts"]["in_view_after_fwd"] = float(np.mean(np.abs(last_obs[:, 1]) <= world.half_fov))
    g = np.random.default_rng(0)
    es = rollout.play(world, keys, lambda o: net.act(o, greedy=False, rng=g))
    out["sampled_success"] = float(es.success.mean())
    out["sampled_timeout_PC"] = float((es.end_code == core.TIMEOUT)[es.activity == 0].mean())
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("project")
    ap.add_argument("--episodes", type=int, default=9000)
    ap.add_argument("--test-seed", type=int, default=1)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    paths = Paths(**{k: Path(a.project) / getattr(Paths(), k) for k in ("raw", "processed", "models", "reports")})
    world = load_world(paths, quiet=True).sim
    letters = world.cfg.action_letters
    keys = rollout.seed_keys(rollout.eval_reset_seed(a.test_seed), a.episodes)
    res = {}
    for p in sorted(glob.glob(str(paths.models / "p1*.pt"))):
        net = load_policy(p)
        seed = net.meta["config"]["seed"]
        res[seed] = r = analyse(net, world, keys, letters)
        print(f"seed {seed}: success {100 * r['success']:.2f}%  PC {100 * r['per_activity']['PC']:.2f}%  "
              f"min activity {100 * min(r['per_activity'].values()):.2f}%  sampled {100 * r['sampled_success']:.2f}%")
        if "timeouts" in r:
            print("   ", json.dumps(r["timeouts"]))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
