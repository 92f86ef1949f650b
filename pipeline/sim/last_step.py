"""P2's last step as a pure batch function, so every last-step method (random, always 0..3,
P2, the oracle) can be applied to the same handover states.

A handover state is where a successful approach ended: the user's centre and facing in the
robot's frame, the activity, the observation P2 sees, and the episode key and step so the
last step's random draws are a fixed function of the state (common random numbers: two
methods compared on one state see the same uniforms).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
from approach_rl.sim import core
from approach_rl.sim import rng as _rng
from approach_rl.sim.config import SimConfig
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.user_model import UserModel


@dataclass(eq=False)
class HandoverStates:
    """A batch of handover states (arrays of equal length).

    Not frozen: the vector env builds one per step, and a frozen dataclass's ``__init__``
    (``object.__setattr__`` per field) cost 1.8 us of a ~80 us step at N = 4096."""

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
    def from_batch(cls, b: core.Batch, obs: np.ndarray) -> HandoverStates:
        return cls(obs, b.x.copy(), b.y.copy(), b.fx.copy(), b.fy.copy(),
                   b.activity.copy(), b.key.copy(), b.t.copy())

    def take(self, idx: np.ndarray) -> HandoverStates:
        return HandoverStates(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def put(self, idx: np.ndarray, other: HandoverStates) -> None:
        for f in fields(self):
            getattr(self, f.name)[idx] = getattr(other, f.name)



class FinalStates(HandoverStates):
    """``info["final_state"]`` of ApproachVectorEnv: a full-length :class:`HandoverStates`
    whose rows are the ended episodes' final states where ``end_code != 0`` and zero elsewhere
    (Gymnasium's convention for final values), built from the ended rows on first access.

    Most steps' consumers (P1's trainer) never read it, and writing four float64 and two
    uint64 copies of every row on every step cost ~8% of a step at N = 4096.
    """

    def __init__(self, n: int, ended: Callable[[], tuple[np.ndarray, dict[str, np.ndarray]]]) -> None:
        """``ended()`` gives the ended rows' indices (in order) and each field's values on
        them (``obs`` included); it is called once, at the first read of a field."""
        self._n = n
        self._ended_fn = ended
        self._full: dict[str, np.ndarray] | None = None

    def _get(self, name: str) -> np.ndarray:
        if self._full is None:
            rows, parts = self._ended_fn()
            self._full = {}
            for k, part in parts.items():
                full = np.zeros((self._n, *part.shape[1:]), dtype=part.dtype)
                full[rows] = part
                self._full[k] = full
        return self._full[name]

    obs = property(lambda self: self._get("obs"))
    x = property(lambda self: self._get("x"))
    y = property(lambda self: self._get("y"))
    fx = property(lambda self: self._get("fx"))
    fy = property(lambda self: self._get("fy"))
    activity = property(lambda self: self._get("activity"))
    key = property(lambda self: self._get("key"))
    t = property(lambda self: self._get("t"))

    def __len__(self) -> int:
        return self._n


def apply_last_step(
    states: HandoverStates,
    actions: np.ndarray,
    *,
    rng: np.random.Generator | None = None,
    config: SimConfig | None = None,
    user_model: UserModel | str | None = None,
    predictions: PredictionPools | str | None = None,
    world: core.World | None = None,
) -> dict[str, np.ndarray]:
    """Take last step ``actions`` (indices into ``last_steps_m``) from ``states``.

    ``rng=None`` draws from the states' own keys (what LastStep-v0 does); a Generator draws
    fresh uniforms instead. Returns arrays: ``reward`` (r2, or ``p2_failure_reward`` on a
    failed step), ``success``, ``end_code``, ``distance``, ``disengagement``, ``A``, ``obs``
    (after the step) and ``step_m``.
    """
    w = world or core.World.build(config, user_model, predictions)
    cfg = w.cfg
    actions = np.asarray(actions, dtype=np.int64)
    if actions.shape != (len(states),):
        raise ValueError(f"expected {len(states)} actions, got shape {actions.shape}")
    if len(actions) and (actions.min() < 0 or actions.max() >= len(w.last_steps)):
        raise ValueError(f"last-step actions must be in 0..{len(w.last_steps) - 1}")
    step_m = w.last_steps[actions]
    x = states.x - step_m
    y = states.y
    d = core.distance(x, y)
    alpha = np.arctan2(y, x)
    code = end_codes(w, x, y, states.fx, states.fy, d, alpha, states.activity)
    if rng is None:
        h = _rng.mix(states.key, states.t + np.uint64(1))
    else:
        h = _rng.random_hashes(rng, len(x))
    act = states.activity
    rows, a = w.recognition(d, act, h)
    dis = w.disengagement(d, act * 2, w.threshold[act], h)
    success = code == core.SUCCESS
    reward = np.where(success, r2(cfg, a, dis), cfg.p2_failure_reward)
    obs = states.obs.copy()
    hw = 0.5 * cfg.shoulder_width_m
    obs[:, 0], obs[:, 1] = d, alpha
    obs[:, 2], obs[:, 3] = x + hw * states.fy, y - hw * states.fx
    obs[:, 4], obs[:, 5] = x - hw * states.fy, y + hw * states.fx
    obs[:, 6:] = w.pools.proba[rows]
    return {"reward": reward, "success": success, "end_code": code, "distance": d,
            "disengagement": dis, "A": a, "obs": obs, "step_m": step_m}


def r2(cfg: SimConfig, a: np.ndarray, dis: np.ndarray) -> np.ndarray:
    """Eq. 6 (``literal``: -(1 - A) x disengagement) or ``product`` (A x disengagement)."""
    return -(1.0 - a) * dis if cfg.r2_form == "literal" else a * dis


def end_codes(w: core.World, x, y, fx, fy, d, alpha, activity) -> np.ndarray:
    """Outcome of stopping with the user at (x, y): checks in order too_close, too_far,
    out_of_view, behind; success when none fails."""
    lo, hi = w.stop_lo[activity], w.stop_hi[activity]
    code = np.full(len(x), core.SUCCESS, dtype=np.int64)
    code[w.behind(x, y, fx, fy, d)] = core.BEHIND
    code[np.abs(alpha) > w.half_fov] = core.OUT_OF_VIEW
    code[d > hi] = core.TOO_FAR
    code[d < lo] = core.TOO_CLOSE
    return code
