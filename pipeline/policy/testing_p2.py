"""P2's test: every last-step method on the same handover states of the same test approaches.

The navigator (trained P1 or scripted) approaches the user in ``test_episodes`` test worlds;
where it succeeds, its final state is a handover state. On those states the last step is taken
by P2 (greedy), by each fixed action (their mean is the exact expectation of a uniform-random
last step), and by the oracle that picks the best expected r2 from the user model. The last
step's random draws are a function of the state (common random numbers), so the methods
differ only by their choices. "P1 alone" is the approach without a last step.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.trainer import eval_reset_seed
from approach_rl.policy.world import World, approach_env

P2_TARGET_GAP = 0.95


def approach_outcomes(world: World, navigator: Any, n: int, seed: int,
                      max_steps: int = 10_000) -> dict[str, Any]:
    """One approach per test world: end codes, final distances, activities, and the final
    state of every episode (valid as a handover state where it succeeded)."""
    from approach_rl.sim.last_step import HandoverStates
    from approach_rl.sim.navigator import resolve_navigator

    env = approach_env(world, n)
    nav = resolve_navigator(navigator, env.world.cfg)
    obs, info = env.reset(seed=seed)
    activity = np.asarray(info["activity"]).copy()
    alive = np.ones(n, dtype=bool)
    code = np.zeros(n, dtype=np.int64)
    dist = np.full(n, np.nan)
    ret = np.zeros(n)
    parts, rows = [], []
    for _ in range(max_steps):
        obs, reward, term, trunc, info = env.step(nav(obs))
        ret += np.where(alive, reward, 0.0)
        ended = alive & (np.asarray(term) | np.asarray(trunc))
        if ended.any():
            idx = np.flatnonzero(ended)
            code[idx] = info["end_code"][idx]
            dist[idx] = info["distance"][idx]
            parts.append(info["final_state"].take(idx))
            rows.append(idx)
            alive &= ~ended
        if not alive.any():
            break
    states = HandoverStates.concat(parts).take(np.argsort(np.concatenate(rows), kind="stable"))
    return {"end_code": code, "distance": dist, "activity": activity, "total_reward": ret,
            "states": states, "core_world": env.world}


def _rates(success: np.ndarray, activity: np.ndarray) -> dict[str, float | None]:
    return {name: (float(success[activity == k].mean()) if (activity == k).any() else None)
            for k, name in enumerate(ACTIVITIES)}


def _block(success: np.ndarray, distance: np.ndarray, activity: np.ndarray) -> dict[str, Any]:
    return {
        "success_rate": float(success.mean()),
        "per_activity": _rates(success, activity),
        "mean_distance": float(distance.mean()),
        "success_distance": float(distance[success].mean()) if success.any() else None,
        "per_activity_success_distance": {
            name: (float(distance[success & (activity == k)].mean())
                   if (success & (activity == k)).any() else None)
            for k, name in enumerate(ACTIVITIES)
        },
    }


def evaluate_p2(net: PolicyNet, cfg: PolicyConfig, world: World, navigator: Any) -> dict[str, Any]:
    """The p2_test.json metrics (see module docstring)."""
    from approach_rl.sim import END_REASONS
    from approach_rl.sim.last_step import apply_last_step
    from approach_rl.sim.oracle import expected_last_step_rewards

    seed = eval_reset_seed(cfg.test_seed)
    app = approach_outcomes(world, navigator, cfg.test_episodes, seed)
    w = app["core_world"]
    p1_success = app["end_code"] == END_REASONS.index("success")
    activity = app["activity"]
    hand = app["states"].take(np.flatnonzero(p1_success))
    n_act = int(len(w.last_steps))
    fixed = [apply_last_step(hand, np.full(len(hand), k), world=w) for k in range(n_act)]
    p2_actions = net.act(hand.obs, greedy=True)
    p2 = apply_last_step(hand, p2_actions, world=w)
    expected = expected_last_step_rewards(hand, world=w)
    oracle_actions = expected.argmax(axis=1)
    oracle = apply_last_step(hand, oracle_actions, world=w)
    # The information P2 lacks: the oracle knows the true activity; this one takes the activity
    # the recognizer's arg-max shows (geometry is fully observed), evaluated in the true world.
    seen = dataclasses.replace(hand, activity=np.asarray(hand.obs[:, 6:].argmax(axis=1), np.int64))
    seen_oracle = apply_last_step(hand, expected_last_step_rewards(seen, world=w).argmax(axis=1), world=w)
    r_seen = float(seen_oracle["reward"].mean())
    r_p2 = float(p2["reward"].mean())
    r_random = float(np.mean([f["reward"].mean() for f in fixed]))
    r_oracle = float(oracle["reward"].mean())
    gap = (r_p2 - r_random) / (r_oracle - r_random) if r_oracle != r_random else float("nan")

    both_success = p1_success.copy()
    both_success[p1_success] = p2["success"]
    both_distance = app["distance"].copy()
    both_distance[p1_success] = p2["distance"]
    combined = _block(both_success, both_distance, activity)
    alone = _block(p1_success, app["distance"], activity)
    closer = (alone["success_distance"] - combined["success_distance"]
              if alone["success_distance"] is not None and combined["success_distance"] is not None
              else None)
    steps = np.asarray(w.last_steps)
    out: dict[str, Any] = {
        "policy": "p2",
        "test_seed": cfg.test_seed,
        "episodes": int(len(p1_success)),
        "handovers": int(len(hand)),
        **combined,
        "mean_reward": r_p2,
        "random_mean_reward": r_random,
        "oracle_mean_reward": r_oracle,
        "always_mean_reward": {f"{s:.1f}m": float(f["reward"].mean()) for s, f in zip(steps, fixed, strict=True)},
        "gap_closed": gap,
        "argmax_activity_oracle_mean_reward": r_seen,
        "argmax_activity_oracle_gap_closed": ((r_seen - r_random) / (r_oracle - r_random)
                                              if r_oracle != r_random else float("nan")),
        "argmax_activity_oracle_success_rate": float(seen_oracle["success"].mean()),
        "recognizer_accuracy_at_handover": float((seen.activity == hand.activity).mean()),
        "oracle_agreement": float((p2_actions == oracle_actions).mean()),
        "last_step_success_rate": float(p2["success"].mean()),
        "impact": float((p2_actions > 0).mean()),
        "action_share": {f"{s:.1f}m": float((p2_actions == k).mean()) for k, s in enumerate(steps)},
        "mean_disengagement": float(p2["disengagement"].mean()),
        "p1_alone": alone,
        "closer_than_p1_alone_m": closer,
    }
    out["targets"] = {
        "gap_closed>=0.95": bool(gap >= P2_TARGET_GAP),
        "closer_than_p1_alone": bool(closer is not None and closer > 0),
        "success_not_lower_than_p1_alone": bool(combined["success_rate"] >= alone["success_rate"]),
    }
    return out
