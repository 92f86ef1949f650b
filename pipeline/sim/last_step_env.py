"""``approach_rl/LastStep-v0``: P2's task, one last step toward the user (Sects. 3.2, 3.4.2).

## Description
Each episode starts where a navigator (the scripted one by default, or a trained P1 passed as
``navigator``) handed over after a successful approach: the robot is inside the activity's
stopping range, the user in view and in front. A failed approach is retried, so every
episode starts from a success (P2 only ever runs after P1 succeeded). One step ends it.

## Observation
The same Box(12,) float32 as ``approach_rl/Approach-v0`` (see its docstring), at the handover.

## Actions: Discrete(4)
A last step forward of ``last_steps_m`` = 0.0, 0.3, 0.6 or 0.9 m (actions 0..3).

## Reward: r2
After the step, A(t) and disengagement(t) are drawn at the new distance. If the robot is still
inside the stopping range, the user in view and the robot not behind them:
``product`` (default) A x disengagement, or ``literal`` -(1 - A) x disengagement (Eq. 6).
Otherwise ``p2_failure_reward`` (default -0.5 under ``product``, -10 under ``literal``: never
above a success reward, see docs/simulation.md) and ``end_reason`` says why (``too_close``,
``too_far``, ``out_of_view``, ``behind``).

## Arguments
As Approach-v0 (``project_dir`` included), plus ``navigator``. ``info``: ``end_reason``,
``activity``, ``activity_name``, ``distance``, ``A``, ``disengagement``; after reset
``end_reason`` "", ``activity``, ``activity_name`` and ``distance`` at the handover.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.sim import core
from approach_rl.sim.approach_env import WorldEnv
from approach_rl.sim.last_step import HandoverStates, apply_last_step
from approach_rl.sim.navigator import Navigator, resolve_navigator
from approach_rl.sim.rollout import generate_handovers


class LastStepEnv(WorldEnv):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, *, navigator: str | Navigator = "scripted", **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.navigator = resolve_navigator(navigator, self.world.cfg)
        self.action_space = gym.spaces.Discrete(len(self.world.last_steps))
        self._state: HandoverStates | None = None
        self._result: dict[str, np.ndarray] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        keys = self._episodes.next(seed, self.np_random)
        act = core.reset_activity(options, 1)
        self._state = generate_handovers(self.world, keys, self.navigator, activity=act)
        self._result = None
        act = int(self._state.activity[0])
        info = {"end_reason": "", "activity": act, "activity_name": ACTIVITIES[act],
                "distance": float(self._state.distance[0])}
        return self._state.obs[0].copy(), info

    def step(self, action):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if self._result is not None:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected 0..{self.action_space.n - 1}, got {action!r}")
        out = apply_last_step(self._state, np.array([int(action)]), world=self.world)
        self._result = out
        info = {
            "end_reason": core.END_REASONS[int(out["end_code"][0])],
            "activity": int(self._state.activity[0]),
            "activity_name": ACTIVITIES[int(self._state.activity[0])],
            "distance": float(out["distance"][0]),
            "A": float(out["A"][0]),
            "disengagement": float(out["disengagement"][0]),
        }
        return out["obs"][0].copy(), float(out["reward"][0]), True, False, info

    def render(self):
        if self.render_mode != "rgb_array" or self._state is None:
            return None
        from approach_rl.sim.render import figure_to_array, plot_handover

        return figure_to_array(plot_handover(self.world, self._state, self._result))
