"""The oracle last step: the action of best expected r2 under the user model, exactly.

Used when the simulation ships no ``approach_rl.sim.oracle``. The expectation is closed-form:
the last step's geometry is deterministic, and A(t) and disengagement(t) are drawn from
independent uniforms, so E[r2] = -(1 - E[A]) E[dis] (literal) or E[A] E[dis] (product), with
E[A] the recognizer pool's mean max probability times Eq. 7's scale and E[dis] the middle of the
near or far range.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def expected_last_step_rewards(states: Any, *, world: Any) -> np.ndarray:
    """(N, n_actions) expected reward of each last step from each hand-over state."""
    from approach_rl.sim import core
    from approach_rl.sim.last_step import end_codes

    cfg = world.cfg
    mean_max = world.pools.mean_max_proba  # (2, activities): camera row 0, wearable row 1
    act = np.asarray(states.activity, dtype=np.int64)
    out = np.empty((len(act), len(world.last_steps)))
    for k, step in enumerate(world.last_steps):
        x, y = states.x - step, states.y
        d = np.hypot(x, y)
        code = end_codes(world, x, y, states.fx, states.fy, d, np.arctan2(y, x), act)
        wear = d > cfg.wearable_above_m
        scale = np.where(wear, cfg.wearable_scale, 1.0 - d / cfg.camera_falloff_m)
        e_a = mean_max[wear.astype(np.int64), act] * scale
        idx = act * 2 + (d >= world.threshold[act])
        e_dis = world.dis_lo[idx] + 0.5 * world.dis_span[idx]
        e_r2 = -(1.0 - e_a) * e_dis if cfg.r2_form == "literal" else e_a * e_dis
        out[:, k] = np.where(code == core.SUCCESS, e_r2, cfg.p2_failure_reward)
    return out
