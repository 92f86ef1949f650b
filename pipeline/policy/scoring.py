"""A trained policy's test on greedy episodes of worlds it never trained on.

P1 is compared with the scripted navigator on the same test episodes. P2 is tested by the
same code as ``approach-rl evaluate`` (``evaluate.rollout`` then ``evaluate.tables``): on the
same test seed and count the two print the same figures for the same model.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.evaluate import paper, tables
from approach_rl.evaluate import rollout as test_episodes
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet
from approach_rl.sim import core, rollout
from approach_rl.sim.navigator import resolve_navigator

P1_TARGETS = {"success_rate": 0.98, "per_activity": 0.95, "points_below_scripted": 1.0}


def _mean(x: np.ndarray) -> float | None:
    return float(np.mean(x)) if x.size else None


def summary(ep: rollout.Played) -> dict[str, Any]:
    """Success, distances, rewards and end reasons, overall and per activity."""
    success = ep.success
    counts = np.bincount(ep.end_code, minlength=len(core.END_REASONS))
    return {
        "episodes": int(success.size),
        "success_rate": float(success.mean()),
        "per_activity": {a: _mean(success[ep.activity == k].astype(float))
                         for k, a in enumerate(ACTIVITIES)},
        "per_activity_episodes": {a: int((ep.activity == k).sum()) for k, a in enumerate(ACTIVITIES)},
        "mean_distance": _mean(ep.distance),
        "success_distance": _mean(ep.distance[success]),
        "mean_reward": float(ep.total_reward.mean()),
        "mean_length": float(ep.steps.mean()),
        "end_reasons": {core.END_REASONS[i]: int(c) for i, c in enumerate(counts) if c},
    }


def score_p1(net: PolicyNet, cfg: PolicyConfig, world: Any) -> dict[str, Any]:
    """Greedy P1 and the scripted navigator on the same ``test_episodes`` worlds."""
    w = world.sim
    keys = rollout.seed_keys(rollout.eval_reset_seed(cfg.test_seed), cfg.test_episodes)
    out = {"policy": "p1", "test_seed": cfg.test_seed,
           **summary(rollout.play(w, keys, lambda obs: net.act(obs, greedy=True)))}
    ref = summary(rollout.play(w, keys, resolve_navigator("scripted", w.cfg)))
    below = 100.0 * (ref["success_rate"] - out["success_rate"])
    worst = min(v for v in out["per_activity"].values() if v is not None)
    out |= {"scripted": ref, "points_below_scripted": below, "targets": {
        "success_rate>=0.98": out["success_rate"] >= P1_TARGETS["success_rate"],
        "every_activity>=0.95": worst >= P1_TARGETS["per_activity"],
        "within_1_point_of_scripted": below <= P1_TARGETS["points_below_scripted"]}}
    return out


class _Actor:
    """A navigator callable behind the ``act(obs, greedy, rng)`` of a loaded policy."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def act(self, obs: np.ndarray, greedy: bool = True, rng: Any = None) -> np.ndarray:
        return self.fn(obs)


def score_p2(net: PolicyNet, cfg: PolicyConfig, world: Any, navigator: Any) -> dict[str, Any]:
    """The test episodes of ``approach-rl evaluate`` on P2's test seed: the headline (Table 3,
    Table 4 and the gap P2 closes) and Table 4's rows, from one computation."""
    nav = resolve_navigator(navigator, world.sim_config)
    ecfg = EvaluateConfig(episodes=cfg.test_episodes, seed=cfg.test_seed,
                          batch_episodes=cfg.test_episodes, trajectories=0)
    df = test_episodes.play(ecfg, world=world, p1=_Actor(nav), p2=net).episodes
    t3 = tables.table3(df).set_index("activity")
    t4 = tables.table4(df).set_index("last_step")
    head = tables.headline(df)
    rate = t3["p1p2_success_rate_pct"] / 100
    return {"policy": "p2", "test_seed": cfg.test_seed, "r2_form": world.sim_config.r2_form, **head,
            "success_rate": float(rate["All"]),
            "per_activity": {a: (float(rate[a]) if a in rate.index else None) for a in ACTIVITIES},
            "mean_distance": float(t3.loc["All", "p1p2_mean_distance_m"]),
            "success_distance": float(t3.loc["All", "p1p2_success_distance_m"]),
            "mean_reward": head["p2_mean_reward"],
            "last_step_success_rate": float(t4.loc["P2", "last_step_success_rate_pct"]) / 100,
            "mean_disengagement": float(t4.loc["P2", "mean_disengagement"]),
            "table4": {m: {c: float(t4.loc[m, c]) for c in ("mean_reward", "mean_distance_m",
                                                            "success_rate_pct")}
                       for m in t4.index}}


def score(which: str, net: PolicyNet, cfg: PolicyConfig, world: Any,
          navigator: Any = None) -> dict[str, Any]:
    return score_p1(net, cfg, world) if which == "p1" else score_p2(net, cfg, world, navigator)


def headline(which: str, m: dict[str, Any], stage: str = "") -> str:
    """One line for the console after training (``stage``: the name it starts with)."""
    stage = stage or f"train-policy {which}"
    if which == "p1":
        return (f"{stage}: test success {100 * m['success_rate']:.2f}% on "
                f"{m['episodes']} episodes (scripted {100 * m['scripted']['success_rate']:.2f}%), "
                f"mean final distance {m['mean_distance']:.2f} m")
    return (f"{stage} ({m['r2_form']} r2): mean reward {m['mean_reward']:.4f} (best constant step "
            f"{m['best_constant_mean_reward']:.4f}, oracle {m['oracle_mean_reward']:.4f}): "
            f"share of that gap closed {m['p2_share_best_constant_to_oracle']:.3f}, "
            f"of lookup-to-Bayes {m['p2_share_lookup_to_bayes']:.3f}")


def paper_training_success(which: str) -> float | None:
    """The paper's success over its training episodes, a fraction (P1: 82.11%, Sect. 4.2); it
    gives none for P2."""
    if which != "p1":
        return None
    return paper.load()["text"]["p1_final_training_success_rate_pct"] / 100.0
