"""Benchmark: where `approach-rl train-policy p2` spends its time, part by part.

Run in a project folder where `approach-rl run` (or train-policy p1) has run, e.g. the demo's.
Prints the seconds of the imports, building the hand-over pool, the training loop (per update
too), the test and the curves figure; the stage's own command adds the CLI, the lock's hashes
and the model file. Issue 11's target: the whole command at most 15 s on the demo.

    cd demo && python /path/to/approach-rl/bench/bench_p2_parts.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def main() -> None:
    t0 = time.perf_counter()
    from approach_rl import settings
    from approach_rl.paths import Paths
    from approach_rl.policy import curves, scoring, training
    from approach_rl.policy.net import action_names
    from approach_rl.policy.trainer import train_loop
    from approach_rl.policy.world import load_world

    t1 = time.perf_counter()
    cfg, paths = settings.load(), Paths()
    world = load_world(paths, sim_cfg=cfg.sim)
    pcfg = cfg.policy.get("p2")
    navigator = training._navigator("p2", cfg.policy.navigator, paths, cfg.sim)
    collect = training._collector("p2", pcfg, world, navigator)
    for k in range(pcfg.handover_pool_updates):
        collect.states(k)
    t2 = time.perf_counter()
    result = train_loop(collect, len(action_names("p2", world.sim_config)), pcfg, which="p2")
    t3 = time.perf_counter()
    scoring.score("p2", result.net, pcfg, world, navigator)
    t4 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        curves.write_png(result.curve, Path(tmp) / "p2_curves.png", "P2")
    t5 = time.perf_counter()
    n = len(result.curve)
    print(f"imports {t1 - t0:.2f} s, world and hand-over pool {t2 - t1:.2f} s, loop {t3 - t2:.2f} s "
          f"({n} updates, {(t3 - t2) / n * 1e3:.2f} ms each), test {t4 - t3:.2f} s, curves figure {t5 - t4:.2f} s; total {t5 - t0:.2f} s")


if __name__ == "__main__":
    main()
