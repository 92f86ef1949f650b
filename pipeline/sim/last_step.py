"""P2's last step as a pure batch function, so every last-step method (random, always 0..3,
P2, the oracle) can be applied to the same handover states.

A handover state is where a successful approach ended: the user's centre and facing in the
robot's frame, the activity, the observation P2 sees, and the episode key and step so the
last step's random draws are a fixed function of the state (common random numbers: two
methods compared on one state see the same uniforms).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from approach_rl.sim import core


@dataclass(eq=False)
class HandoverStates:
    """A batch of handover states (arrays of equal length).

    Not frozen: the vector env builds one per step where an episode ended."""

    obs: np.ndarray
    """(n, 12) float32: what P2 observes."""
    x: np.ndarray
    """User centre, robot frame (m): ahead of the robot."""
    y: np.ndarray
    """User centre, robot frame (m): to the robot's left."""
    fx: np.ndarray
    """User facing (unit vector), robot frame."""
    fy: np.ndarray
    activity: np.ndarray
    """int64 activity index."""
    key: np.ndarray
    """uint64 episode key of the approach that ended here."""
    t: np.ndarray
    """uint64 step at which it ended; the last step draws with counter t + 1."""

    def __len__(self) -> int:
        return len(self.x)

    @property
    def distance(self) -> np.ndarray:
        return core.distance(self.x, self.y)

    @classmethod
    def zeros(cls, n: int) -> HandoverStates:
        f, u = (lambda: np.zeros(n)), (lambda: np.zeros(n, np.uint64))
        return cls(np.zeros((n, core.OBS_DIM), np.float32), f(), f(), f(), f(),
                   np.zeros(n, np.int64), u(), u())

    @classmethod
    def from_batch(cls, b: core.Batch, rows: np.ndarray, obs: np.ndarray) -> HandoverStates:
        """The states of ``b``'s ``rows`` (copies), where they observe ``obs``."""
        return cls(obs, b.x[rows], b.y[rows], b.fx[rows], b.fy[rows], b.activity[rows],
                   b.key[rows], b.t[rows])

    def take(self, idx: np.ndarray) -> HandoverStates:
        return HandoverStates(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def put(self, idx: np.ndarray, other: HandoverStates) -> None:
        for f in fields(self):
            getattr(self, f.name)[idx] = getattr(other, f.name)



def apply_last_step(states: HandoverStates, actions: np.ndarray, *, world: core.World) -> dict[str, np.ndarray]:
    """Take last step ``actions`` (indices into ``last_steps_m``) from ``states``.

    The draws after the step use the states' own keys at step t + 1, as one more P1 step
    would. Returns arrays: ``reward`` (r2, or ``p2_failure_reward`` on a failed step),
    ``success``, ``end_code``, ``distance``, ``disengagement``, ``A``, ``obs`` (after the
    step) and ``step_m``.
    """
    w = world
    actions = np.asarray(actions, dtype=np.int64)
    if actions.shape != (len(states),):
        raise ValueError(f"expected {len(states)} actions, got shape {actions.shape}")
    if len(actions) and (actions.min() < 0 or actions.max() >= len(w.last_steps)):
        raise ValueError(f"last-step actions must be in 0..{len(w.last_steps) - 1}")
    step_m = w.last_steps[actions]
    b = core.Batch.at(w, states.key, states.t + np.uint64(1), states.activity,
                      states.x - step_m, states.y, states.fx, states.fy)
    obs, a, dis = core.observe(w, b)
    code = w.stop_code(b.x, b.y, b.fx, b.fy, b.d, b.alpha, b.activity)
    success = code == core.SUCCESS
    reward = np.where(success, w.r2(a, dis), w.cfg.last_step_failure_reward)
    return {"reward": reward, "success": success, "end_code": code, "distance": b.d,
            "disengagement": dis, "A": a, "obs": obs, "step_m": step_m}
