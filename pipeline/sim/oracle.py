"""The exact last-step oracle: the expected r2 of every last step from a handover state.

Given the state, the geometry after a step is deterministic, so a step either surely fails
(reward ``p2_failure_reward``) or surely succeeds; then A(t) and disengagement(t) are
independent draws, so E[r2] follows from E[A] (the pool's mean max probability x the
distance factor of Eq. 7) and E[disengagement] (the midpoint of the range in use).
"""

from __future__ import annotations

import numpy as np
from approach_rl.sim import core
from approach_rl.sim.last_step import HandoverStates


def expected_last_step_rewards(states: HandoverStates, *, world: core.World) -> np.ndarray:
    """(n, n_last_steps) expected r2 of each last step; ``argmax(axis=1)`` is the oracle."""
    w = world
    out = np.empty((len(states), len(w.last_steps)))
    act = states.activity
    for j, step_m in enumerate(w.last_steps):  # a loop over the last steps, not over states
        x = states.x - step_m
        d = core.distance(x, states.y)
        code = w.stop_code(x, states.y, states.fx, states.fy, d, np.arctan2(states.y, x), act)
        wear, scale = w.a_scale(d)
        e_a = w.pools.mean_max_proba[wear.astype(np.int64), act] * scale
        idx = w.dis_index(d, act)
        # r2 is linear in A and in disengagement, which are drawn independently
        e_r = w.r2(e_a, w.dis_lo[idx] + 0.5 * w.dis_span[idx])
        out[:, j] = np.where(code == core.SUCCESS, e_r, w.cfg.p2_failure_reward)
    return out


def oracle_actions(states: HandoverStates, *, world: core.World) -> np.ndarray:
    """The last step with the highest expected r2 (ties: the shorter step)."""
    return expected_last_step_rewards(states, world=world).argmax(axis=1)
