"""The vector twins: batch environments with the single environments' exact semantics.

ApproachVectorEnv steps on the numpy kernel of :mod:`approach_rl.sim.core` or, bit-identically,
on the fused numba kernels of :mod:`approach_rl.sim.fused` (``backend``; numba when installed).

``step`` has no Python loop over environments; finished episodes auto-reset in the same step
(``AutoresetMode.SAME_STEP``): the returned observation row of an ended episode is already the
next episode's first observation, and ``info`` describes the step that ended it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from approach_rl.sim import core, fused, rng
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import (
    FinalStates,
    HandoverStates,
    apply_last_step,
)
from approach_rl.sim.navigator import Navigator, resolve_navigator
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.rollout import generate_handovers
from approach_rl.sim.user_model import UserModel
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space


class _Base(VectorEnv):
    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int,
        *,
        config: SimConfig | None = None,
        user_model: UserModel | str | Path | None = None,
        predictions: PredictionPools | str | Path | None = None,
        n_actions: int,
        render_mode: str | None = None,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.world = core.World.build(config, user_model, predictions)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.single_observation_space = gym.spaces.Box(self.world.obs_low, self.world.obs_high, dtype=np.float32)
        self.single_action_space = gym.spaces.Discrete(n_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._base = rng.seed_key(np.zeros(self.num_envs, dtype=np.int64))
        self._episode = np.zeros(self.num_envs, dtype=np.uint64)
        self._activity: np.ndarray | None = None

    def _reset_keys(self, seed: int | list[int] | None, options: dict[str, Any] | None) -> np.ndarray:
        """Per-env base keys: env i seeded with seed + i, as a list of single envs would be."""
        if seed is None:
            seeds = self.np_random.integers(0, 2**63, size=self.num_envs)
        elif isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"expected {self.num_envs} seeds, got {len(seed)}")
            seeds = np.asarray(seed, dtype=object)
        else:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
            seeds = np.asarray([int(seed) + i for i in range(self.num_envs)], dtype=object)
        self._base = rng.seed_key(seeds)
        self._episode = np.zeros(self.num_envs, dtype=np.uint64)
        act = (options or {}).get("activity")
        self._activity = None if act is None else np.broadcast_to(np.asarray(act, dtype=np.int64), (self.num_envs,)).copy()
        return rng.episode_keys(self._base, self._episode)

    def _next_keys(self, idx: np.ndarray) -> np.ndarray:
        self._episode[idx] += np.uint64(1)
        return rng.episode_keys(self._base[idx], self._episode[idx])

    def _fixed(self, idx: np.ndarray | None = None) -> np.ndarray | None:
        if self._activity is None:
            return None
        return self._activity if idx is None else self._activity[idx]


class ApproachVectorEnv(_Base):
    """``num_envs`` copies of :class:`approach_rl.sim.approach_env.ApproachEnv` (P1's task).

    ``reset(seed=s)`` seeds env i like a single env reset with ``seed=s + i``; its later
    episodes (auto-resets) match that single env's later ``reset()`` calls.
    ``options={"activity": k}`` (an int or one per env) fixes the activity of the episodes
    started by this reset and by the auto-resets after it.

    ``info`` (arrays over envs): ``end_code`` (0 = running, else an index into
    ``approach_rl.sim.END_REASONS``), ``activity``, ``distance``, ``A``, ``disengagement`` (of
    the step just taken, so for ended rows the ended episode's final values), ``steps``,
    ``final_obs`` (the last observation of ended episodes; elsewhere the current one) and
    ``final_state`` (a :class:`HandoverStates`: the ended episodes' final states where
    ``end_code != 0``, zero elsewhere; ``final_state.take(rows)`` hands them to
    ``apply_last_step``).

    ``backend``: ``"numba"`` (fused compiled loops), ``"numpy"`` or ``"auto"``/None (see
    :mod:`approach_rl.sim.fused`: numba when installed); both give bit-identical results.
    """

    def __init__(
        self, num_envs: int = 1, *, config=None, user_model=None, predictions=None, render_mode=None, backend=None
    ) -> None:
        super().__init__(
            num_envs, config=config, user_model=user_model, predictions=predictions,
            n_actions=len((config or SimConfig()).actions), render_mode=render_mode
        )
        self._batch: core.Batch | None = None
        self.backend = fused.resolve_backend(backend)
        self._fused = fused.FusedStepper(self.world) if self.backend == "numba" else None

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        keys = self._reset_keys(seed, options)
        self._batch, obs, a, dis = core.start(self.world, keys, self._fixed())
        b = self._batch
        return obs, {"activity": b.activity.copy(), "distance": b.d.copy(), "A": a, "disengagement": dis}

    def step(self, actions):
        b = self._batch
        if b is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, dtype=np.int64)
        if self._fused is not None:
            return self._step_fused(b, actions)
        if actions.shape != (self.num_envs,) or actions.min() < 0 or actions.max() >= len(self.world.move):
            self._bad_actions(actions)
        obs, reward, code, a, dis = core.step(self.world, b, actions)
        done = code != 0
        info: dict[str, Any] = {
            "end_code": code,
            "activity": b.activity.copy(),
            "distance": b.d,
            "A": a,
            "disengagement": dis,
            "steps": b.t.astype(np.int64),
        }
        if done.any():
            # b.d is replaced (not written) by the next step; only the reset below writes it
            info["distance"] = b.d.copy()
            idx = np.flatnonzero(done)
            info["final_obs"] = obs.copy()
            ended = (idx, {"x": b.x[idx], "y": b.y[idx], "fx": b.fx[idx], "fy": b.fy[idx],
                           "activity": b.activity[idx], "key": b.key[idx], "t": b.t[idx]})
            info["final_state"] = FinalStates(info["final_obs"], lambda: ended)
            nb, nobs, _, _ = core.start(self.world, self._next_keys(idx), self._fixed(idx))
            b.put(idx, nb)
            obs[idx] = nobs
        truncated = code == core.TIMEOUT
        return obs, reward, done & ~truncated, truncated, info

    def _bad_actions(self, actions):
        raise ValueError(f"actions: expected {self.num_envs} values in 0..{len(self.world.move) - 1} ({', '.join(self.world.cfg.actions)}), got {actions!r}")

    def _step_fused(self, b: core.Batch, actions: np.ndarray):
        """The same step on the compiled kernels (``b`` updated in place)."""
        if actions.shape != (self.num_envs,):
            self._bad_actions(actions)
        out = self._fused.step(b, np.ascontiguousarray(actions), self._base, self._episode, self._activity)
        if out is None:
            self._bad_actions(actions)
        return out


class LastStepVectorEnv(_Base):
    """``num_envs`` copies of :class:`approach_rl.sim.last_step_env.LastStepEnv` (P2's task).

    Each episode is one step. Its first observation is where ``navigator`` (``"scripted"`` or
    a callable mapping an obs batch (n, 12) float32 to actions (n,)) handed over after a
    successful approach; a failed approach is retried. Every step ends every episode, so the
    returned observations are all next episodes' first observations.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        config=None,
        user_model=None,
        predictions=None,
        navigator: str | Navigator = "scripted",
        render_mode=None,
        autoreset: bool = True,
    ) -> None:
        super().__init__(
            num_envs,
            config=config,
            user_model=user_model,
            predictions=predictions,
            n_actions=len((config or SimConfig()).last_steps_m),
            render_mode=render_mode,
        )
        self.navigator: Callable[[np.ndarray], np.ndarray] = resolve_navigator(navigator, self.world.cfg)
        self._states: HandoverStates | None = None
        self.autoreset = autoreset
        """False: ``step`` returns the final observations and the next ``step`` needs a
        ``reset``. For trainers that reset every batch: each auto-reset runs the navigator
        through a whole approach per row, work such a trainer would throw away."""

    @property
    def states(self) -> HandoverStates | None:
        """The current hand-over states (what the next ``step`` acts on), or None before a
        ``reset``. Read-only by convention: ``apply_last_step(env.states, actions, world=
        env.world)`` replays them with other actions and the same random draws."""
        return self._states

    def _handovers(self, keys: np.ndarray, idx: np.ndarray | None = None) -> HandoverStates:
        return generate_handovers(self.world, keys, self.navigator, activity=self._fixed(idx))

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        keys = self._reset_keys(seed, options)
        self._states = self._handovers(keys)
        return self._states.obs.copy(), self._states.info()

    def step(self, actions):
        if self._states is None:
            raise RuntimeError("call reset() before step()")
        out = apply_last_step(self._states, np.asarray(actions, dtype=np.int64), world=self.world)
        info = {k: out[k] for k in ("end_code", "distance", "A", "disengagement")}
        info["activity"] = self._states.activity.copy()
        info["final_obs"] = out["obs"]
        done = np.ones(self.num_envs, dtype=bool)
        if not self.autoreset:
            self._states = None
            return out["obs"], out["reward"], done, ~done, info
        idx = np.arange(self.num_envs)
        self._states = self._handovers(self._next_keys(idx), idx)
        return self._states.obs.copy(), out["reward"], done, ~done, info
