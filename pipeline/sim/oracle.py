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
        out[:, j] = np.where(code == core.SUCCESS, e_r, w.cfg.last_step_failure_reward)
    return out


def oracle_actions(states: HandoverStates, *, world: core.World) -> np.ndarray:
    """The last step with the highest expected r2 (ties: the shorter step)."""
    return expected_last_step_rewards(states, world=world).argmax(axis=1)


def activity_posterior(states: HandoverStates, *, world: core.World) -> np.ndarray:
    """(n, 6) P(activity | what P2 observes), exact under the simulator.

    P2 sees the geometry (so the stopping rule and the modality in use) and one probability
    vector drawn uniformly from the pool of the true activity. The likelihood of activity a is
    the vector's multiplicity in pool (modality, a) over that pool's size; the prior is uniform
    over the activities whose stopping range holds the hand-over distance (a hand-over is
    inside its activity's range). Where pools share no vector, which is the case for real
    out-of-fold predictions, the posterior is certain and this rule is the oracle.
    """
    w, pools = world, world.pools
    d = states.distance
    wear, _ = w.a_scale(d)
    lik = np.zeros((len(states), core.N_ACT))
    members = pools.members
    for i, row in enumerate(np.ascontiguousarray(states.obs[:, 6:])):
        for pool, count in members.get(row.tobytes(), {}).items():
            m, a = divmod(pool, core.N_ACT)
            if m == wear[i]:
                lik[i, a] = count / pools.count[m, a]
    lik *= (d[:, None] >= w.stop_lo) & (d[:, None] <= w.stop_hi)
    total = lik.sum(axis=1, keepdims=True)
    if (total == 0).any():
        raise ValueError("a hand-over whose probability vector is in no pool of this world")
    return lik / total


def bayes_actions(states: HandoverStates, *, world: core.World) -> np.ndarray:
    """The last step of highest expected r2 given only P2's observation: the ceiling of any
    learner with P2's inputs (the oracle also knows the true activity)."""
    post = activity_posterior(states, world=world)
    expected = np.zeros((len(states), len(world.last_steps)))
    for a in np.flatnonzero(post.any(axis=0)):
        as_a = states.take(np.arange(len(states)))
        as_a.activity = np.full(len(states), a, dtype=np.int64)
        expected += post[:, a:a + 1] * expected_last_step_rewards(as_a, world=world)
    return expected.argmax(axis=1)
