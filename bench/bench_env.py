"""Env-steps per second: the single env, the vector twin at N = 1, 64, 4096 on both
backends (numpy, numba), and the bound.

The bound is a minimal numpy move-and-rotate kernel of the same batch size: the robot-pose
update alone, with nothing else the environment does, in two spellings: ``recurrence``
(heading kept as cos/sin and rotated by the action's turn: no trigonometry, 13 numpy calls)
and ``trig`` (heading angle, then cos and sin of it). Targets (issue 4, 2 CPU cores): at
N = 4096, at least 2 million env-steps/s and within 3x of the bound. The 3x target is judged
against the ``recurrence`` (trig-free) bound, the stricter one; ``trig`` is printed beside it.

Times are CPU time of this process (``time.process_time``), best of 5 runs: the machine is
shared, and wall time would also count other processes' turns on the cores. The target
line re-measures the fastest twin and the recurrence bound at N = 4096 in turns (ten short
runs each, alternating, best of each), so that a change in load moves both alike.

Run: `.venv/bin/python bench/bench_env.py [--seconds 1.0]`
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from approach_rl import seeding
from approach_rl.sim import fused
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


def _interleaved(steps: dict, n: int, seconds: float) -> dict[str, float]:
    """Best rate of each step function, timed in turns (a, b, a, b, ...) so that a change in
    the machine's load between measurements moves all of them alike: for the ratio."""
    best = dict.fromkeys(steps, 0.0)
    pos = dict.fromkeys(steps, 0)
    for _ in range(2 * REPEATS):
        for name, step in steps.items():
            rate, pos[name] = _timed(step, n, seconds / (2 * REPEATS), pos[name])
            best[name] = max(best[name], rate)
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


def bench_vector(n: int, seconds: float, backend: str = "numpy") -> float:
    return _rate(_vector_step(n, backend), n, seconds)


def bench_last_step(n: int, seconds: float) -> float:
    env = LastStepVectorEnv(n)
    env.reset(seed=0)
    acts = seeding.rng(0, "bench last step").integers(0, 4, (ACTION_TABLE, n))
    return _rate(lambda i: env.step(acts[i]), n, seconds)


def bench_bound_trig(n: int, seconds: float) -> float:
    return _rate(_bound_trig_step(n), n, seconds)


def _bound_trig_step(n: int):
    move = np.array([0.4, 0.0, 0.0])
    turn = np.array([0.0, np.pi / 6, -np.pi / 6])
    x, y, th = np.zeros(n), np.zeros(n), np.zeros(n)
    acts = _actions(n)

    def step(i: int) -> None:
        a = acts[i]
        th.__iadd__(turn[a])
        mv = move[a]
        x.__iadd__(mv * np.cos(th))
        y.__iadd__(mv * np.sin(th))

    return step


def bench_bound(n: int, seconds: float) -> float:
    return _rate(_bound_step(n), n, seconds)


def _bound_step(n: int):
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

    return step


def _vector_step(n: int, backend: str):
    env = ApproachVectorEnv(n, backend=backend)
    env.reset(seed=0)
    acts = _actions(n)
    env.step(acts[0])  # the numba kernel loads (or compiles) on the first step: not timed
    return lambda i: env.step(acts[i])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    args = p.parse_args()
    s = args.seconds
    backends = ["numpy"]
    t0 = time.perf_counter()
    if fused.resolve_backend("auto") == "numba":
        warm = ApproachVectorEnv(8, backend="numba")
        warm.reset(seed=0)
        warm.step(np.zeros(8, dtype=np.int64))
        backends.append("numba")
        print(f"numba: import + first step (kernel cache load, or compile) {time.perf_counter() - t0:.2f} s wall")
    else:
        print("numba not installed: numpy backend only")
    print(f"{'what':<40}{'env-steps/s':>14}")
    print(f"{'ApproachEnv (single)':<40}{bench_single(s):>14,.0f}")
    for n in (1, 64, 4096):
        vec = {b: bench_vector(n, s, b) for b in backends}
        for b, rate in vec.items():
            print(f"{f'ApproachVectorEnv N={n} ({b})':<40}{rate:>14,.0f}")
        best = max(vec.values())
        for name, fn in (("recurrence", bench_bound), ("trig", bench_bound_trig)):
            bound = fn(n, s)
            label = f"bound ({name}) N={n}"
            print(f"{label:<40}{bound:>14,.0f}   bound / fastest vector {bound / best:.1f}x")
        if n == 4096:
            fastest = max(vec, key=vec.get)
            both = _interleaved({"env": _vector_step(n, fastest), "bound": _bound_step(n)}, n, 2 * s)
            ratio = both["bound"] / both["env"]
            verdict = "met" if ratio <= 3.0 else "NOT met"
            print(f"target (N=4096, {fastest} twin and recurrence bound re-measured in turns: "
                  f"{both['env']:,.0f} and {both['bound']:,.0f}): {ratio:.2f}x, "
                  f"within 3x {verdict}; >= 2M env-steps/s: {'met' if both['env'] >= 2e6 else 'NOT met'}")
    print(f"{'LastStepVectorEnv N=4096':<40}{bench_last_step(4096, s):>14,.0f}   (each step re-runs the navigator)")


if __name__ == "__main__":
    main()
