"""P2 tuning harness (bench/FINDINGS-p2tune.md): train P2 once with overrides, score it on the
test hand-overs exactly as ``train-policy p2`` / ``evaluate`` do, and locate its failures.

Run from inside a project folder (its approach-rl.toml, user model, models/p1.pt):

    python /path/to/bench/p2tune.py --label base
    python /path/to/bench/p2tune.py --label ent0 --p2 entropy_coef_end=0.0 --sim r2_form=literal
    python /path/to/bench/p2tune.py --hidden 128,64 ...

Prints one JSON line (appended to ``--out``): training wall/CPU seconds (train_loop alone,
hand-over generation included; the CLI adds import, test and writes), both shares, failed
last steps (and the Oracle's), Impact, the distance gain, and per failure: activity,
distance to the activity's near edge before the step, the step taken, the expected reward
the failure lost (the best step's expected reward).
"""

from __future__ import annotations

import argparse
import ast
import json
import resource
import sys
import time
from pathlib import Path


def _kv(items: list[str]) -> dict:
    out = {}
    for it in items:
        k, v = it.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--label", required=True)
    ap.add_argument("--p2", nargs="*", default=[], help="[policy.p2] key=value")
    ap.add_argument("--sim", nargs="*", default=[], help="[sim] key=value")
    ap.add_argument("--hidden", default="", help="hidden widths, e.g. 128,64 (default the paper's 64,32)")
    ap.add_argument("--logp", type=float, default=0.0,
                    help="> 0: feed log(max(p, this)) instead of p (input-scaling experiment)")
    ap.add_argument("--out", default="p2tune.jsonl")
    args = ap.parse_args()

    import numpy as np
    from approach_rl import ACTIVITIES, settings
    from approach_rl.paths import Paths
    from approach_rl.policy import net as netmod
    from approach_rl.policy import scoring
    from approach_rl.policy.collect import P2Collector
    from approach_rl.policy.net import load_policy
    from approach_rl.policy.trainer import train_loop
    from approach_rl.policy.world import load_world
    from approach_rl.sim import oracle, rollout

    p2 = _kv(args.p2)
    sim = _kv(args.sim)
    cfg = settings.load(policy={"p2": {**p2, "checkpoint_every_updates": 0}}, sim=sim or None)
    pcfg = cfg.policy.p2
    paths = Paths()
    world = load_world(paths, sim_cfg=cfg.sim, quiet=True)
    nav = load_policy(paths.policy_model("p1")).act
    w = world.sim
    from approach_rl.policy import trainer as trainermod

    hidden = tuple(int(x) for x in args.hidden.split(",")) if args.hidden else netmod.HIDDEN
    floor = args.logp

    class P2Net(netmod.PolicyNet):
        """Only P2's net: width and input experiments (P1, the navigator, stays the paper's)."""

        def __init__(self, n_actions, obs_size=netmod.OBS_SIZE, **kw):
            super().__init__(n_actions, obs_size, **kw)
            if hidden != netmod.HIDDEN:
                import torch.nn as nn
                self.l1 = nn.Linear(obs_size, hidden[0])
                self.l2 = nn.Linear(hidden[0], hidden[1])
                self.l3 = nn.Linear(hidden[1], n_actions)

        def _tf(self, obs):
            import torch
            obs = torch.as_tensor(obs, dtype=torch.float32)
            if floor > 0:
                obs = obs.clone()
                obs[:, 6:] = torch.log(obs[:, 6:].clamp_min(floor))
            return obs

        def forward(self, obs):
            return super().forward(self._tf(obs))

        def set_normalization(self, obs, min_std=netmod.STD_FLOOR):
            super().set_normalization(self._tf(np.asarray(obs, np.float32).reshape(-1, self.obs_size)).numpy(), min_std)

    trainermod.PolicyNet = P2Net

    t0, c0 = time.perf_counter(), time.process_time()
    res = train_loop(P2Collector(w, pcfg, nav), len(w.last_steps), pcfg, which="p2")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = scoring.score_p2(res.net, pcfg, world, nav)

    # failures on the test hand-overs (the same P1 episodes score_p2 plays)
    keys = rollout.seed_keys(rollout.eval_reset_seed(pcfg.test_seed), pcfg.test_episodes)
    ep = rollout.play(w, keys, nav)
    st = ep.final.take(np.flatnonzero(ep.success))
    exp = oracle.expected_last_step_rewards(st, world=w)
    fail_r = w.cfg.last_step_failure_reward
    a_p2 = res.net.act(st.obs, greedy=True)
    a_or = exp.argmax(axis=1)
    rows = np.arange(len(st))
    d = st.distance
    lo = w.stop_lo[st.activity]
    steps = w.last_steps
    failed = exp[rows, a_p2] == fail_r  # a failing step is a sure failure (oracle.py)
    fails = [{"activity": ACTIVITIES[st.activity[i]], "d_minus_near_edge_m": round(float(d[i] - lo[i]), 3),
              "step_m": float(steps[a_p2[i]]),
              "predicted": ACTIVITIES[int(st.obs[i, 6:].argmax())], "p_true": round(float(st.obs[i, 6 + st.activity[i]]), 3), "lost_expected_reward": round(float(exp[i, a_or[i]] - fail_r), 3)}
             for i in np.flatnonzero(failed)]
    loss = exp[rows, a_or] - exp[rows, a_p2]
    regret = float(loss.mean())
    misrec = st.obs[:, 6:].argmax(1) != st.activity
    gap = float(loss.sum())  # the expected-reward gap to the oracle, split three ways
    regret_split = {"failures": round(float(loss[failed].sum()) / gap, 3) if gap else 0.0,
                    "misrecognised_no_failure": round(float(loss[misrec & ~failed].sum()) / gap, 3) if gap else 0.0,
                    "recognised_no_failure": round(float(loss[~misrec & ~failed].sum()) / gap, 3) if gap else 0.0}
    out = {"label": args.label, "p2": p2, "sim": sim, "hidden": list(hidden), "logp": args.logp,
           "r2_form": w.cfg.r2_form, "seed": pcfg.seed, "updates": res.updates,
           "train_wall_s": round(wall, 2), "train_cpu_s": round(cpu, 2),
           "share_best_constant_to_oracle": round(m["p2_share_best_constant_to_oracle"], 4),
           "share_lookup_to_bayes": round(m["p2_share_lookup_to_bayes"], 4),
           "sampled_share_best_constant_to_oracle": round(m["p2_sampled_share_best_constant_to_oracle"], 4),
           "failed_last_steps": int(failed.sum()), "oracle_failed": int((exp[rows, a_or] == fail_r).sum()),
           "handovers": int(len(st)),
           "p1_success_pct": round(100 * float(ep.success.mean()), 3),
           "p1p2_success_pct": round(m["p1p2_success_rate_pct"], 3),
           "impact_pct": round(m["impact_pct"], 2), "p2_closer_m": round(m["p2_closer_m"], 3),
           "expected_regret_vs_oracle": round(regret, 5), "regret_split": regret_split,
           "actions_pct": [round(100 * float((a_p2 == j).mean()), 1) for j in range(len(steps))],
           "oracle_actions_pct": [round(100 * float((a_or == j).mean()), 1) for j in range(len(steps))],
           "failures": fails[:40],
           "failures_by_activity": {a: sum(f["activity"] == a for f in fails) for a in ACTIVITIES},
           "misrecognised_handovers_pct": round(100 * float((st.obs[:, 6:].argmax(1) != st.activity).mean()), 2),
           "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024}
    line = json.dumps(out)
    print(line)
    with Path(args.out).open("a") as f:
        f.write(line + "\n")


if __name__ == "__main__":
    sys.exit(main())
