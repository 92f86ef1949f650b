"""Env-steps per second: the single env, the vector twin at N = 1, 64, 4096, and the bound.

The bound is a minimal numpy move-and-rotate kernel of the same batch size: the robot-pose
update alone (forward move along the heading, rotation of the heading by the action's turn),
with nothing else the environment does. Targets (issue 4, 2 CPU cores): at N = 4096, at
least 2 million env-steps/s and within 3x of the bound.

Run: `.venv/bin/python bench/bench_env.py [--seconds 1.0]`
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from approach_rl import seeding
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv

ACTION_TABLE = 64
"""Pre-drawn action rows, cycled, so drawing actions is not timed."""


def _actions(n: int) -> np.ndarray:
    # mostly FWD so episodes end (success or failure) and auto-resets are part of the timing
    g = seeding.rng(0, "bench actions", n)
    return np.where(g.random((ACTION_TABLE, n)) < 0.6, 0, g.integers(1, 3, (ACTION_TABLE, n)))


REPEATS = 5
"""Each figure is the best of this many timed runs: the machine is shared, and the fastest
run is the one least disturbed by other processes."""


def _rate(step, n: int, seconds: float) -> float:
    best = 0.0
    i = 0
    for _ in range(REPEATS):
        steps = 0
        t0 = time.perf_counter()
        while (elapsed := time.perf_counter() - t0) < seconds / REPEATS:
            for _ in range(20):
                step(i % ACTION_TABLE)
                i += 1
                steps += 1
        best = max(best, steps * n / elapsed)
    return best


def bench_single(seconds: float) -> float:
    env = ApproachEnv()
    env.reset(seed=0)
    acts = _actions(1)[:, 0].tolist()

    def step(i: int) -> None:
        _, _, term, trunc, _ = env.step(acts[i])
        if term or trunc:
            env.reset()

    return _rate(step, 1, seconds)


def bench_vector(n: int, seconds: float) -> float:
    env = ApproachVectorEnv(n)
    env.reset(seed=0)
    acts = _actions(n)
    return _rate(lambda i: env.step(acts[i]), n, seconds)


def bench_last_step(n: int, seconds: float) -> float:
    env = LastStepVectorEnv(n)
    env.reset(seed=0)
    acts = seeding.rng(0, "bench last step").integers(0, 4, (ACTION_TABLE, n))
    return _rate(lambda i: env.step(acts[i]), n, seconds)


def bench_bound(n: int, seconds: float) -> float:
    move = np.array([0.4, 0.0, 0.0])
    c_tab = np.array([1.0, np.cos(np.pi / 6), np.cos(np.pi / 6)])
    s_tab = np.array([0.0, np.sin(np.pi / 6), -np.sin(np.pi / 6)])
    x, y, ch, sh = np.zeros(n), np.zeros(n), np.ones(n), np.zeros(n)
    acts = _actions(n)

    def step(i: int) -> None:
        nonlocal ch, sh
        a = acts[i]
        mv, c, s = move[a], c_tab[a], s_tab[a]
        x.__iadd__(mv * ch)
        y.__iadd__(mv * sh)
        ch, sh = ch * c - sh * s, sh * c + ch * s

    return _rate(step, n, seconds)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    args = p.parse_args()
    s = args.seconds
    print(f"{'what':<34}{'env-steps/s':>14}")
    print(f"{'ApproachEnv (single)':<34}{bench_single(s):>14,.0f}")
    for n in (1, 64, 4096):
        vec = bench_vector(n, s)
        bound = bench_bound(n, s)
        print(f"{f'ApproachVectorEnv N={n}':<34}{vec:>14,.0f}")
        print(f"{f'move-and-rotate bound N={n}':<34}{bound:>14,.0f}   ratio bound/vector {bound / vec:.2f}x")
    print(f"{'LastStepVectorEnv N=4096':<34}{bench_last_step(4096, s):>14,.0f}   (each step re-runs the navigator)")


if __name__ == "__main__":
    main()
