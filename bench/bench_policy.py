"""Benchmark: REINFORCE P1 at the paper's scale (180,000 episodes) on the batch kernel.

Prints episodes/s, wall time and peak memory (process max RSS) of training alone, and the
time of the 9,000-episode greedy test. Target (issue 5): <= 30 s and <= 2 GB on 2 CPU cores.

    .venv/bin/python bench/bench_policy.py [--episodes 180000] [--episodes-per-update 2048]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=180_000)
    ap.add_argument("--episodes-per-update", type=int, default=None)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()

    import torch
    from approach_rl.policy.collect import P1Collector
    from approach_rl.policy.config import PolicyConfig
    from approach_rl.policy.trainer import train_loop
    from approach_rl.sim import core
    from approach_rl.sim.rollout import eval_reset_seed, play, seed_keys
    from approach_rl.sim.user_model import UserModel

    cfg = PolicyConfig()
    changes = {"episodes": args.episodes, "checkpoint_every_updates": 0}
    if args.episodes_per_update:
        changes["episodes_per_update"] = args.episodes_per_update
    if args.threads:
        changes["num_threads"] = args.threads
    cfg = dataclasses.replace(cfg, **changes)
    world = core.World.build(user_model=UserModel.paper())
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    result = train_loop(P1Collector(world, cfg), 3, cfg, which="p1", label="bench p1")
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    steps = sum(r["mean_length"] for r in result.curve) * cfg.episodes_per_update
    t1 = time.perf_counter()
    ep = play(world, seed_keys(eval_reset_seed(cfg.test_seed), cfg.test_episodes),
              lambda obs: result.net.act(obs, greedy=True))
    test_wall = time.perf_counter() - t1
    rss_test = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    print(f"machine: {os.cpu_count()} cores visible, torch threads {torch.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.2f} (shared machine: timings are pessimistic)")
    print(f"P1 training: {result.episodes} episodes in {result.updates} updates of "
          f"{cfg.episodes_per_update}, {steps:,.0f} env steps")
    print(f"  wall time      {wall:8.2f} s   (target <= 30 s)")
    print(f"  episodes/s     {result.episodes / wall:8.0f}")
    print(f"  env steps/s    {steps / wall:8.0f}")
    print(f"  peak RSS       {rss:8.0f} MiB (before training {rss0:.0f} MiB; target <= 2048 MiB)")
    print(f"  final train success rate {result.curve[-1]['success_rate']:.4f}")
    print(f"P1 greedy test: {ep.success.size} episodes in {test_wall:.2f} s, success rate "
          f"{ep.success.mean():.4f}, peak RSS {rss_test:.0f} MiB")
    ok = wall <= 30 and rss <= 2048
    print("targets met" if ok else "targets NOT met")
    sys.exit(0)


if __name__ == "__main__":
    main()
