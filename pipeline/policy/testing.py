"""Test a trained policy on 9,000 greedy episodes of worlds it never trained on.

P1 is compared with the scripted navigator in the same worlds. P2 is compared, on the same
handover states, with a uniform-random last step and the exact oracle of the user model.
"""

from __future__ import annotations

from typing import Any

from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.evaluation import one_hot, play, summary
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.trainer import eval_reset_seed
from approach_rl.policy.world import World, approach_env

P1_TARGETS = {"success_rate": 0.98, "per_activity": 0.95, "points_below_scripted": 1.0}


def evaluate_p1(net: PolicyNet, cfg: PolicyConfig, world: World) -> dict[str, Any]:
    """Greedy P1 and the scripted navigator on the same ``test_episodes`` worlds."""
    from approach_rl.sim import END_REASONS
    from approach_rl.sim.navigator import scripted_actions

    seed = eval_reset_seed(cfg.test_seed)
    n = cfg.test_episodes
    ep = play(approach_env(world, n), net.probs, seed=seed, max_steps=cfg.max_steps)
    out = {"policy": "p1", "test_seed": cfg.test_seed, **summary(ep, END_REASONS)}
    ref = play(approach_env(world, n), one_hot(scripted_actions, 3), seed=seed,
               max_steps=cfg.max_steps)
    ref_summary = summary(ref, END_REASONS)
    below = 100.0 * (ref_summary["success_rate"] - out["success_rate"])
    worst = min(v for v in out["per_activity"].values() if v is not None)
    out["scripted"] = ref_summary
    out["points_below_scripted"] = below
    out["targets"] = {
        "success_rate>=0.98": out["success_rate"] >= P1_TARGETS["success_rate"],
        "every_activity>=0.95": worst >= P1_TARGETS["per_activity"],
        "within_1_point_of_scripted": below <= P1_TARGETS["points_below_scripted"],
    }
    return out


def evaluate_policy(which: str, net: PolicyNet, cfg: PolicyConfig, world: World,
                navigator: Any = None) -> dict[str, Any]:
    if which == "p1":
        return evaluate_p1(net, cfg, world)
    from approach_rl.policy.testing_p2 import evaluate_p2

    return evaluate_p2(net, cfg, world, navigator)


def headline(which: str, m: dict[str, Any]) -> str:
    """One line for the console after training."""
    if which == "p1":
        return (f"train-policy p1: test success {100 * m['success_rate']:.2f}% on "
                f"{m['episodes']} episodes (scripted {100 * m['scripted']['success_rate']:.2f}%), "
                f"mean distance {m['mean_distance']:.2f} m")
    return (f"train-policy p2: mean reward {m['mean_reward']:.4f} (random "
            f"{m['random_mean_reward']:.4f}, oracle {m['oracle_mean_reward']:.4f}), gap closed "
            f"{100 * m['gap_closed']:.1f}%")
