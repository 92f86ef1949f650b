"""Would a last-step shield keep P1+P2 at P1's success, and what would it cost? (issue 11)

A shield forbids a last step that would end outside the stopping range (or view) of an
activity P2 cannot rule out. Two rules are measured on the test hand-overs of
``approach-rl evaluate`` (P1 greedy, test seed 1), with the exact expected r2 of every step:

- ``geometry``: every activity whose stopping range holds the hand-over distance (the true
  activity always does, so no shielded step can fail);
- ``p >= tau``: those of them the recognizer gives at least ``tau`` (no guarantee: the true
  activity may get less).

For each it prints the shielded oracle's and the shielded trained P2's mean expected r2, their
failures, and the shares of the best-constant-to-oracle and lookup-to-Bayes gaps (the baselines and
ceilings unshielded, as in headline.json). Run in a project folder after ``approach-rl evaluate``:

    python bench/p2_shield.py [--taus 0.01,0.02,0.05,0.1]
"""

from __future__ import annotations

import argparse

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.paths import Paths
from approach_rl.policy.net import load_policy
from approach_rl.policy.world import load_world
from approach_rl.sim import core, oracle, rollout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--taus", default="0.01,0.02,0.05,0.1")
    ap.add_argument("--episodes", type=int, default=9000)
    ap.add_argument("--test-seed", type=int, default=1)
    args = ap.parse_args()
    paths = Paths(".")
    world = load_world(paths, quiet=True)
    w = world.sim
    p1, p2 = load_policy(paths.models / "p1.pt"), load_policy(paths.models / "p2.pt")
    keys = rollout.seed_keys(rollout.eval_reset_seed(args.test_seed), args.episodes)
    ep = rollout.play(w, keys, lambda o: p1.act(o, greedy=True))
    st = ep.final.take(np.flatnonzero(ep.success))
    n, rows = len(st), np.arange(len(st))
    # expected r2 of every step as if each activity were the true one: fails where it equals
    # the failure reward (a success earns at least 0 under product, above it under literal)
    as_a = []
    for a in range(core.N_ACT):
        s = st.take(rows)
        s.activity = np.full(n, a, np.int64)
        as_a.append(oracle.expected_last_step_rewards(s, world=w))
    e_true = np.stack(as_a)[st.activity, rows]
    fails = np.stack([e == w.cfg.last_step_failure_reward for e in as_a])  # (act, n, steps)
    d = st.distance
    in_range = ((d[:, None] >= w.stop_lo) & (d[:, None] <= w.stop_hi)).T  # (act, n)
    probs = st.obs[:, 6:].astype(float).T  # (act, n)
    p2_probs = p2.probs(st.obs)

    def mean_r(a: np.ndarray) -> float:
        return float(e_true[rows, a].mean())

    def n_fail(a: np.ndarray) -> int:
        return int(fails[st.activity, rows, a].sum())

    best_const = max(mean_r(np.full(n, j)) for j in range(len(w.last_steps)))
    r_oracle = mean_r(e_true.argmax(1))
    p2_a = p2_probs.argmax(1)

    pred = probs.argmax(0)
    lookup = np.zeros(n, np.int64)  # the best constant per predicted activity (Table 4's Lookup)
    for k in np.unique(pred):
        lookup[pred == k] = e_true[pred == k].mean(axis=0).argmax()
    r_lookup, r_bayes = mean_r(lookup), mean_r(oracle.bayes_actions(st, world=w))

    def share(r: float) -> str:
        return (f"{(r - best_const) / (r_oracle - best_const):>6.3f} "
                f"{(r - r_lookup) / (r_bayes - r_lookup):>6.3f}")

    print(f"{n} hand-overs; best constant {best_const:.4f}, oracle {r_oracle:.4f}; "
          f"lookup {r_lookup:.4f}, Bayes {r_bayes:.4f}; P2 greedy {mean_r(p2_a):.4f} "
          f"({n_fail(p2_a)} fail, shares {share(mean_r(p2_a))})")
    for i in np.flatnonzero(fails[st.activity, rows, p2_a]):
        print(f"  P2 fails: true {ACTIVITIES[st.activity[i]]} at {d[i]:.2f} m, step "
              f"{w.last_steps[p2_a[i]]:g} m, recognizer "
              + ", ".join(f"{ACTIVITIES[k]} {probs[k, i]:.3f}" for k in np.argsort(-probs[:, i])[:3]))
    print("shares: of the best-constant-to-oracle gap, then of the lookup-to-Bayes gap")
    print(f"{'shield':<14} {'unprotected':>11} {'oracle':>8} {'shares':>13} {'P2':>8} {'fail':>5} {'shares':>13}")
    rules = [("geometry", in_range)] + [
        (f"p >= {t:g}", in_range & (probs >= t)) for t in map(float, args.taus.split(","))]
    for name, plausible in rules:
        safe = ~(fails & plausible[:, :, None]).any(axis=0)  # (n, steps); step 0 is always safe
        o = np.where(safe, e_true, -np.inf).argmax(1)
        q = np.where(safe, p2_probs, -np.inf).argmax(1)
        unprotected = int((~plausible[st.activity, rows]).sum())
        print(f"{name:<14} {unprotected:>11} {mean_r(o):>8.4f} {share(mean_r(o))} "
              f"{mean_r(q):>8.4f} {n_fail(q):>5} {share(mean_r(q))}")


if __name__ == "__main__":
    main()
