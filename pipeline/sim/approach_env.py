"""``approach_rl/Approach-v0``: P1's task, approaching a user doing an activity (Sect. 3.2).

## Description
A 2-D world seen from above. The robot sits at the origin of its own frame, facing +x; the
user stands still, given by two shoulder points, doing one of six activities. Each episode has
a target activity; at every step a window of it is drawn from the recognizer in use (the
wearable beyond 2.5 m, the camera otherwise) and its out-of-fold probability vector is part
of the observation.

## Observation: Box(12,) float32
| index | meaning                                          | min        | max       | unit |
|-------|--------------------------------------------------|------------|-----------|------|
| 0     | d, distance to the user's shoulder centre         | 0          | too_far_m + step_m | m |
| 1     | alpha, bearing of the user; > 0 to the left       | -pi        | pi        | rad  |
| 2, 3  | R_s x, R_s y: user's right shoulder, robot frame  | -(d_max + w) | d_max + w | m  |
| 4, 5  | L_s x, L_s y: user's left shoulder, robot frame   | -(d_max + w) | d_max + w | m  |
| 6-11  | p_1..p_6: recognizer probabilities (PC, Phone, TV, Coffee, Iron, Couch) | 0 | 1 | - |

x points ahead of the robot, y to its left; d_max = too_far_m + step_m, w = shoulder_width_m.

## Actions: Discrete(3)
0 FWD (step_m = 0.4 m ahead), 1 L (turn_deg = 30 deg counter-clockwise, toward positive
alpha), 2 R (30 deg clockwise).

## Reward: r1, Eq. 5
+10 at the last step of a success, -10 at the last step of a failure; otherwise 0 when d did
not increase, else -A(t) - |D(t)| with A(t) = max p x (1 - d/10) (camera) or max p x 0.75
(wearable) (Eq. 7) and |D(t)| the distance gained (``r1_distance_term``); minus
``r1_step_cost`` (0.5) at every step but the last (a departure from Eq. 5, docs/simulation.md).

## Starting state
``start = "constrained"`` (default): the user's centre at distance stopping-range far edge +
U(start_gap_m), bearing U(+-start_bearing_deg), facing the robot +- U(start_facing_spread_deg);
never inside the stopping range. ``start = "room"``: uniform over a disc of ``room_radius_m``
around the robot, any bearing, any facing.

## Episode end (``info["end_reason"]``)
Terminated when the robot enters the activity's stopping range (Table 2): ``success`` if the
user is within the field of view (|alpha| <= fov_deg / 2) and the robot is not ``behind``
them, else ``out_of_view`` / ``behind``; ``too_far`` when d > too_far_m; with
``view_check = "every_step"`` also ``out_of_view`` on the step the user leaves the view. Truncated after
max_steps (``timeout``, rewarded as a failure). ``too_close``: a step that brings the robot
closer while it is nearer than the stopping range (only room starts begin there) or a last step.
The limit lives in the env (the vector twin needs it too); the registration's
``max_episode_steps`` is the same number, so under ``gym.make``'s TimeLimit both end the same
step (reward -10, ``timeout``). A success or too_far on that last step is terminated, and the
TimeLimit marks it truncated as well. With another ``max_steps`` pass
``max_episode_steps=config.max_steps`` to ``gym.make`` too.

## Arguments
``config`` (SimConfig), ``user_model`` (UserModel or user_model.json path; default the
paper's tables), ``predictions`` (PredictionPools or ar_predictions.h5 path; default the
stand-in recognizer), ``project_dir`` (a project folder: its approach-rl.toml's ``[sim]``,
data/processed/user_model.json and ar_predictions.h5, where present, in place of those
defaults: ``sim.project``), ``render_mode``
(``"rgb_array"``). ``reset(options={"activity": k})`` fixes the activity. ``info``:
``end_reason``, ``activity``, ``activity_name``, ``distance``, ``A``, ``disengagement``,
``steps``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.sim import core, project, rng
from approach_rl.sim.config import SimConfig
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.user_model import UserModel


class WorldEnv(gym.Env):
    """What both single envs share: the world their arguments resolve to, its observation
    space, the render mode and the stream of episode keys."""

    def __init__(
        self,
        *,
        config: SimConfig | None = None,
        user_model: UserModel | str | Path | None = None,
        predictions: PredictionPools | str | Path | None = None,
        project_dir: str | Path | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.world = project.build_world(config, user_model, predictions, project_dir)
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(*core.obs_bounds(self.world.cfg), dtype=np.float32)
        self._episodes = rng.EpisodeStream()


class ApproachEnv(WorldEnv):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.action_space = gym.spaces.Discrete(len(self.world.move))
        self._batch: core.Batch | None = None
        self._user: tuple[complex, complex] = (0j, 1 + 0j)
        self._path: list[tuple[float, float, float]] = []
        self._end_reason = ""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        keys = self._episodes.next(seed, self.np_random)
        act = core.reset_activity(options, 1)
        self._batch, obs, a, dis = core.start(self.world, keys, act)
        # at the start the robot's frame is the world frame: keep the user there for pictures
        b = self._batch
        self._user = (complex(b.x[0], b.y[0]), complex(b.fx[0], b.fy[0]))
        self._path = [(0.0, 0.0, 0.0)]
        self._end_reason = ""
        return obs[0], self._info(a, dis)

    def step(self, action):
        if self._batch is None:
            raise RuntimeError("call reset() before step()")
        if self._end_reason:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected 0..{self.action_space.n - 1} ({', '.join(self.world.cfg.actions)}), got {action!r}")
        obs, reward, code, a, dis = core.step(self.world, self._batch, np.array([int(action)]))
        self._path.append(self._pose(int(action)))
        c = int(code[0])
        self._end_reason = core.END_REASONS[c]
        truncated = c == core.TIMEOUT
        info = self._info(a, dis)
        return obs[0], float(reward[0]), c != 0 and not truncated, truncated, info

    def _pose(self, action: int) -> tuple[float, float, float]:
        """The robot's world pose after ``action`` (for pictures only)."""
        x, y, th = self._path[-1]
        move, turn = list(self.world.cfg.actions.values())[action]
        return x + move * np.cos(th), y + move * np.sin(th), th + np.deg2rad(turn)

    def _info(self, a: np.ndarray, dis: np.ndarray) -> dict[str, Any]:
        b = self._batch
        return {
            "end_reason": self._end_reason,
            "activity": int(b.activity[0]),
            "activity_name": ACTIVITIES[int(b.activity[0])],
            "distance": float(b.d[0]),
            "A": float(a[0]),
            "disengagement": float(dis[0]),
            "steps": int(b.t[0]),
        }

    def episode(self) -> dict[str, Any]:
        """The current episode for :func:`approach_rl.sim.render.plot_episode`."""
        z, f = self._user
        act = int(self._batch.activity[0])
        return {
            "path": np.array(self._path),
            "user": (z.real, z.imag),
            "facing": (f.real, f.imag),
            "stopping_range_m": (float(self.world.stop_lo[act]), float(self.world.stop_hi[act])),
            "activity": act,
            "end_reason": self._end_reason,
            "shoulder_width_m": self.world.cfg.shoulder_width_m,
            "fov_deg": self.world.cfg.fov_deg,
        }

    def render(self):
        if self.render_mode != "rgb_array" or self._batch is None:
            return None
        from approach_rl.sim.render import figure_to_array, plot_episode

        return figure_to_array(plot_episode(**self.episode()))
