"""The exact last-step oracle: the expected r2 of every last step from a handover state.

Given the state, the geometry after a step is deterministic, so a step either surely fails
(reward ``p2_failure_reward``) or surely succeeds; then A(t) and disengagement(t) are
independent draws, so E[r2] follows from E[A] (the pool's mean max probability x the
distance factor of Eq. 7) and E[disengagement] (the midpoint of the range in use).
"""

from __future__ import annotations

import numpy as np
from approach_rl.sim import core
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import HandoverStates, end_codes
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.user_model import UserModel


def expected_last_step_rewards(
    states: HandoverStates,
    *,
    config: SimConfig | None = None,
    user_model: UserModel | str | None = None,
    predictions: PredictionPools | str | None = None,
    world: core.World | None = None,
) -> np.ndarray:
    """(n, n_last_steps) expected r2 of each last step; ``argmax(axis=1)`` is the oracle."""
    w = world or core.World.build(config, user_model, predictions)
    cfg = w.cfg
    mean_max = w.pools.mean_max_proba
    out = np.empty((len(states), len(w.last_steps)))
    act = states.activity
    for j, step_m in enumerate(w.last_steps):  # a loop over the 4 actions, not over states
        x = states.x - step_m
        d = core.distance(x, states.y)
        code = end_codes(w, x, states.y, states.fx, states.fy, d, np.arctan2(states.y, x), act)
        wear = d > cfg.wearable_above_m
        scale = np.where(wear, cfg.wearable_scale, 1.0 - d / cfg.camera_falloff_m)
        e_a = mean_max[wear.astype(np.int64), act] * scale
        idx = act * 2 + (d >= w.threshold[act])
        e_dis = w.dis_lo[idx] + 0.5 * w.dis_span[idx]
        e_r = -(1.0 - e_a) * e_dis if cfg.r2_form == "literal" else e_a * e_dis
        out[:, j] = np.where(code == core.SUCCESS, e_r, cfg.p2_failure_reward)
    return out


def oracle_actions(states: HandoverStates, **kwargs) -> np.ndarray:
    """The last step with the highest expected r2 (ties: the shorter step)."""
    return expected_last_step_rewards(states, **kwargs).argmax(axis=1)
