"""Issue 11 item 5: the learned P1's turn threshold just outside an activity's stopping range.

    python bench/p1_boundary.py PROJECT_DIR [--activity PC] [--d 1.55]

For every models/p1*.pt: the user at distance d, bearing alpha (a grid over +-30 deg), facing
the robot; 64 recognizer draws per alpha. Prints, per side, the smallest |alpha| at which the
greedy action is a turn toward the user in the majority of draws (theta*). The scripted
navigator uses exactly 15 deg on both sides. A 30-deg turn moves alpha by 30 deg: in general a user at alpha > theta*(left) is turned to
alpha - 30, which is turned back when 30 - alpha > theta*(right): the greedy policy has a
2-cycle band of width 30 - (theta*(left) + theta*(right)) deg when that is positive.
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.paths import Paths
from approach_rl.policy.net import load_policy
from approach_rl.policy.world import load_world
from approach_rl.sim import core, rollout


def probe(net, world, act: int, d: float, draws: int = 64):
    alphas = np.arange(-30.0, 30.01, 0.25)
    n = len(alphas) * draws
    keys = rollout.seed_keys(12345, n)
    b, _, _, _ = core.start(world, keys, act)
    al = np.deg2rad(np.repeat(alphas, draws))
    b.x, b.y = d * np.cos(al), d * np.sin(al)
    b.fx, b.fy = -np.cos(al), -np.sin(al)  # facing the robot
    b.d, b.alpha = core.distance(b.x, b.y), np.arctan2(b.y, b.x)
    obs = core.observe(world, b)[0]
    a = net.act(obs, greedy=True).reshape(len(alphas), draws)
    fwd = (a == 0).mean(1)
    left = (a == 1).mean(1)   # L turns toward a user at alpha > 0
    right = (a == 2).mean(1)
    pos = alphas > 0
    th_pos = alphas[pos & (left > 0.5)].min(initial=np.inf)
    th_neg = -alphas[~pos & (right > 0.5)].max(initial=-np.inf)
    return th_pos, th_neg, fwd[np.argmin(np.abs(alphas))]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("project")
    ap.add_argument("--activity", default="PC")
    ap.add_argument("--d", type=float, default=1.55)
    a = ap.parse_args()
    paths = Paths(**{k: Path(a.project) / getattr(Paths(), k) for k in ("raw", "processed", "models", "reports")})
    world = load_world(paths, quiet=True).sim
    act = ACTIVITIES.index(a.activity)
    for p in sorted(glob.glob(str(paths.models / "p1*.pt"))):
        net = load_policy(p)
        tp, tn, f0 = probe(net, world, act, a.d)
        band = 30.0 - (tp + tn)
        cyc = f"2-cycle band {band:.2f} deg" if band > 0 else f"margin {-band:.2f} deg"
        print(f"{a.project} seed {net.meta['config']['seed']}: {a.activity} d={a.d} "
              f"theta*(left) {tp:.2f} deg, theta*(right) {tn:.2f} deg, FWD at alpha=0 {f0:.2f} {cyc}")


if __name__ == "__main__":
    main()
