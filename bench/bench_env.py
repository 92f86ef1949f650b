"""Env-steps per second: the single env, the vector twin at N = 1, 64, 4096, and
LastStepVectorEnv. Target (issue 10, 2 CPU cores): at least 5 million env-steps/s at N = 4096.

Times are CPU time of this process (``time.process_time``), best of 5 runs: the machine is
shared, and wall time would also count other processes' turns on the cores.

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


def _timed(step, n: int, seconds: float, start: int = 0) -> tuple[float, int]:
    """env-steps/s of ``step`` over about ``seconds`` of CPU time, and the next action row."""
    i = start
    steps = 0
    t0 = time.process_time()
    while (elapsed := time.process_time() - t0) < seconds:
        for _ in range(20):
            step(i % ACTION_TABLE)
            i += 1
            steps += 1
    return steps * n / elapsed, i


def _rate(step, n: int, seconds: float) -> float:
    best = 0.0
    i = 0
    for _ in range(REPEATS):
        rate, i = _timed(step, n, seconds / REPEATS, i)
        best = max(best, rate)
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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    s = p.parse_args().seconds
    print(f"{'what':<40}{'env-steps/s':>14}")
    print(f"{'ApproachEnv (single)':<40}{bench_single(s):>14,.0f}")
    for n in (1, 64, 4096):
        rate = bench_vector(n, s)
        verdict = f"   target >= 5M: {'met' if rate >= 5e6 else 'NOT met'}" if n == 4096 else ""
        print(f"{f'ApproachVectorEnv N={n}':<40}{rate:>14,.0f}{verdict}")
    print(f"{'LastStepVectorEnv N=4096':<40}{bench_last_step(4096, s):>14,.0f}   (each step re-runs the navigator)")


if __name__ == "__main__":
    main()
