"""The vector twins: batch environments with the single environments' semantics.

``step`` has no Python loop over environments; finished episodes auto-reset in the same step
(``AutoresetMode.SAME_STEP``), laid out as Gymnasium's ``SyncVectorEnv`` lays out a list of
single envs: the returned observation row of an ended episode is already the next episode's
first observation; ``info["final_obs"]`` (an object array, None where nothing ended) and
``info["final_info"]`` (the single env's step info as arrays) hold the ended episodes' last
step, each with its ``_final_obs`` / ``_final_info`` mask, and every info key has a ``_key``
mask. Two deliberate differences: the top-level arrays (``end_code``, ``end_reason``,
``distance``, ``A``, ...) describe the step just taken in every row, ended rows included,
where SyncVectorEnv would give the new episode's reset info there (the project's trainers and
evaluation read the ended episodes' values from them); and ``options={"activity": k}`` holds
for the auto-resets after that reset too, unless ``"keep_activity": False`` (a list of single
envs would draw the activity again on each auto-reset). ``reset()`` without a seed continues
each env's episodes, as each single env's would.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.errors import ConfigError
from approach_rl.sim import core, project, rng
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import HandoverStates, apply_last_step
from approach_rl.sim.navigator import Navigator, resolve_navigator
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.rollout import generate_handovers
from approach_rl.sim.user_model import UserModel
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

_REASONS = np.asarray(core.END_REASONS, dtype=object)
_NAMES = np.asarray(ACTIVITIES, dtype=object)


def _masks(row: np.ndarray, count: int) -> list[np.ndarray]:
    """``count`` copies of the bool ``row``, as rows of one block: one allocation, and each
    is its own memory, so writing to one mask cannot change another (as with SyncVectorEnv's
    one array per key)."""
    return list(np.broadcast_to(row, (count, len(row))).copy())


def _masked(info: dict[str, Any], n: int) -> dict[str, Any]:
    """``info`` with SyncVectorEnv's all-true ``_key`` mask beside each array."""
    for k, mask in zip(list(info), _masks(np.ones(n, dtype=bool), len(info)), strict=True):
        info[f"_{k}"] = mask
    return info


def _final(info: dict[str, Any], obs: np.ndarray, idx: np.ndarray, done: np.ndarray,
           values: dict[str, np.ndarray]) -> None:
    """Add SyncVectorEnv's ``final_obs`` / ``final_info`` for the ended rows ``idx``: ``obs``
    and ``values`` are those rows' last observation and step info. Rows that did not end hold
    None (object arrays) or 0, as SyncVectorEnv's ``_add_info`` fills them."""
    n = len(done)
    final_obs = np.empty(n, dtype=object)  # numpy fills an object array with None
    final_obs[idx] = list(obs)
    masks = _masks(done, len(values) + 2)
    final_info: dict[str, np.ndarray] = {}
    for (k, v), mask in zip(values.items(), masks[:-2], strict=True):
        full = np.empty(n, dtype=object) if v.dtype == object else np.zeros(n, dtype=v.dtype)
        full[idx] = v
        final_info[k] = full
        final_info[f"_{k}"] = mask
    info["final_obs"], info["_final_obs"] = final_obs, masks[-2]
    info["final_info"], info["_final_info"] = final_info, masks[-1]


class _Base(VectorEnv):
    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int,
        *,
        config: SimConfig | None = None,
        user_model: UserModel | str | Path | None = None,
        predictions: PredictionPools | str | Path | None = None,
        project_dir: str | Path | None = None,
        render_mode: str | None = None,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: the vector envs render nothing (render_modes "
                             f"{self.metadata['render_modes']}), got {render_mode!r}; render a single env")
        self.world = project.build_world(config, user_model, predictions, project_dir)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.single_observation_space = gym.spaces.Box(*core.obs_bounds(self.world.cfg), dtype=np.float32)
        # from the world: its config may be the project's file, not the one passed in
        self.single_action_space = gym.spaces.Discrete(self._n_actions())
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._base = rng.seed_key(np.zeros(self.num_envs, dtype=np.int64))
        self._episode = np.zeros(self.num_envs, dtype=np.uint64)
        self._seeded = False  # every row is seeded by the first reset, so one flag for all
        self._activity: np.ndarray | None = None
        self.final_state: HandoverStates | None = None
        """After a step where some row ended: those rows' final states (else None)."""

    def _reset_keys(self, seed: int | list[int | None] | None, options: dict[str, Any] | None) -> np.ndarray:
        """The reset's episode keys, as a list of single envs would play them: env i seeded
        with seed + i (or its own entry of a list) starts at episode 0 of that seed; an env
        given no seed plays the next episode of its own stream, or, never seeded, one of a
        seed drawn from this env's generator."""
        n = self.num_envs
        # everything checked before any state changes: a refused reset leaves the env as it was
        opts = dict(options or {})
        act = core.reset_activity(opts, n, ("activity", "keep_activity"))
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != n:
                raise ValueError(f"expected {n} seeds, got {len(seed)}")
            seeds = list(seed)
        elif seed is None:
            seeds = [None] * n
        else:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
            seeds = [int(seed) + i for i in range(n)]
        given = np.array([s is not None for s in seeds])
        fresh = given | (not self._seeded)
        if fresh.any():
            drawn = iter(self.np_random.integers(0, 2**63, size=int((fresh & ~given).sum())).tolist())
            chosen = [seeds[i] if given[i] else next(drawn) for i in np.flatnonzero(fresh)]
            self._base[fresh] = rng.seed_key(np.asarray(chosen, dtype=object))
        self._episode = np.where(fresh, np.uint64(0), self._episode + np.uint64(1)).astype(np.uint64)
        self._seeded = True
        self._activity = act
        self._keep_activity = bool(opts.get("keep_activity", True))
        self.final_state = None
        return rng.episode_keys(self._base, self._episode)

    def _release_activity(self) -> None:
        """After a reset's own episodes: ``keep_activity=False`` lets auto-resets draw it."""
        if not self._keep_activity:
            self._activity = None

    def _check_actions(self, actions: Any) -> np.ndarray:
        k = int(self.single_action_space.n)
        return core.checked_actions(actions, self.num_envs, k, lambda got: (
            f"actions: expected {self.num_envs} integers in 0..{k - 1} ({self._action_names()}), got {got!r}"))

    def _action_names(self) -> str:
        """The actions as the error names them: built when one is raised, not every step."""
        raise NotImplementedError

    def _n_actions(self) -> int:
        raise NotImplementedError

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

    ``info`` (arrays over envs, each with its ``_key`` mask): ``end_code`` (0 = running, else
    an index into ``approach_rl.sim.END_REASONS``), ``end_reason`` (that name, "" while
    running), ``activity``, ``activity_name``, ``distance``, ``A``, ``disengagement`` (of the
    step just taken, so for ended rows the ended episode's final values) and ``steps``. On a
    step where some row ended, also ``final_obs`` / ``final_info`` with their masks (see the
    module docstring). After such a step, ``env.final_state`` (an attribute: ``info`` holds
    arrays only, as Gymnasium's info wrappers expect) is a :class:`HandoverStates` of the ended
    episodes' final states where ``end_code != 0``, zero elsewhere; ``final_state.take(rows)`` hands
    them to ``apply_last_step``).

    ``max_episode_steps`` (what ``gymnasium.make_vec`` passes from the registration) is the
    env's own step limit, ``[sim] max_steps``: there is no TimeLimit wrapper to count steps a
    second time. It must agree with ``config.max_steps`` when both are given. With
    ``project_dir`` and no ``config``, the project's ``approach-rl.toml`` gives the settings: its
    ``max_steps`` stands against the registered default that ``make_vec`` always passes, and
    any other ``max_episode_steps`` replaces it.
    """

    def __init__(
        self, num_envs: int = 1, *, config=None, user_model=None, predictions=None, project_dir=None,
        max_episode_steps: int | None = None, render_mode=None,
    ) -> None:
        from_project = config is None and project_dir is not None
        if from_project:  # read here once: build_world then takes it as given
            config = project.sim_config(project_dir) or SimConfig()
        if max_episode_steps is not None:
            if config is None:
                config = SimConfig(max_steps=int(max_episode_steps))
            elif from_project:
                # make_vec passes the registered limit whether or not it was asked for: the
                # project's own max_steps stands against that, any other limit replaces it
                if max_episode_steps != SimConfig().max_steps:
                    config = dataclasses.replace(config, max_steps=int(max_episode_steps))
            elif config.max_steps != max_episode_steps:
                raise ConfigError(
                    f"max_episode_steps={max_episode_steps} disagrees with [sim] max_steps="
                    f"{config.max_steps}: the env truncates (with the timeout penalty) at max_steps; "
                    f"pass max_episode_steps={config.max_steps}"
                )
        super().__init__(
            num_envs, config=config, user_model=user_model, predictions=predictions,
            project_dir=project_dir,
            render_mode=render_mode,
        )
        self._batch: core.Batch | None = None
        # each env's next episode, started ahead: a start costs some 40 numpy calls however few
        # rows it has, so the rows whose started episode was used are started again together,
        # only when one of them ends again (20-45% more steps/s at 8-64 envs, where a step ends
        # a few episodes; none at 4,096, where it ends some 175)
        self._ahead: tuple[core.Batch, np.ndarray, np.ndarray, np.ndarray] | None = None
        """The started-ahead episodes: batch, first observations, A(0), disengagement(0)."""
        self._stale = np.zeros(0, dtype=bool)
        self._first: tuple[np.ndarray, np.ndarray] | None = None
        """A(0) and disengagement(0) of the episodes now running: their reset info."""

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        keys = self._reset_keys(seed, options)
        self._batch, obs, a, dis = core.start(self.world, keys, self._fixed())
        self._first = (a.copy(), dis.copy())
        self._release_activity()
        n = self.num_envs
        self._stale = np.ones(n, dtype=bool)
        self._start_ahead()
        return obs, _masked(self.reset_info(np.arange(n)), n)

    def reset_info(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The reset info (without masks) of the episodes now running in ``rows``, as their
        reset gave it or, for an auto-reset's, as a single env's ``reset()`` would have: the
        step info of an ended row describes the episode that ended (the module docstring), so
        SB3's ``reset_infos`` read the new one's here. Valid before their first step."""
        rows = np.asarray(rows, dtype=np.int64)
        b, (a, dis) = self._batch, self._first
        return _reset_info(b.activity[rows], b.d[rows], a[rows], dis[rows])

    def _action_names(self) -> str:
        return ", ".join(self.world.cfg.actions)

    def _n_actions(self) -> int:
        return len(self.world.move)

    def _start_ahead(self) -> None:
        """Start the next episode of every env whose started-ahead episode was used."""
        idx = np.flatnonzero(self._stale)
        keys = rng.episode_keys(self._base[idx], self._episode[idx] + np.uint64(1))
        started = core.start(self.world, keys, self._fixed(idx))
        if idx.size == self.num_envs:  # a reset: every env's
            self._ahead = started
        else:
            self._ahead[0].put(idx, started[0])
            for held, new in zip(self._ahead[1:], started[1:], strict=True):
                held[idx] = new
        self._stale[idx] = False

    def step(self, actions):
        b = self._batch
        if b is None:
            raise RuntimeError("call reset() before step()")
        actions = self._check_actions(actions)
        self.final_state = None
        obs, reward, code, a, dis = core.step(self.world, b, actions)
        done = code != 0
        n = self.num_envs
        info: dict[str, Any] = _masked({
            "end_reason": _REASONS[code],  # "" for the rows still running
            "activity": b.activity.copy(),
            "activity_name": _NAMES[b.activity],
            "distance": b.d,
            "A": a,
            "disengagement": dis,
            "steps": b.t.astype(np.int64),
            "end_code": code,
        }, n)
        if done.any():
            # b.d is replaced (not written) by the next step; only the reset below writes it
            info["distance"] = b.d.copy()
            idx = np.flatnonzero(done)
            final = obs[idx]  # a copy: obs[idx] is overwritten by the new episodes below
            _final(info, final, idx, done, {k: info[k][idx] for k in _STEP_INFO})
            self.final_state = HandoverStates.zeros(n)
            self.final_state.put(idx, HandoverStates.from_batch(b, idx, final))
            if self._stale[idx].any():
                self._start_ahead()
            ahead, ahead_obs, ahead_a, ahead_dis = self._ahead
            self._episode[idx] += np.uint64(1)
            self._stale[idx] = True
            b.put(idx, ahead.take(idx))
            obs[idx] = ahead_obs[idx]
            self._first[0][idx], self._first[1][idx] = ahead_a[idx], ahead_dis[idx]
        truncated = code == core.TIMEOUT
        return obs, reward, done & ~truncated, truncated, info


def _reset_info(activity: np.ndarray, d: np.ndarray, a: np.ndarray, dis: np.ndarray) -> dict[str, np.ndarray]:
    """The reset info of new episodes (copies, as fancy indexing gives them)."""
    n = len(activity)
    return {"end_reason": np.full(n, "", dtype=object), "activity": activity,
            "activity_name": _NAMES[activity], "distance": d, "A": a,
            "disengagement": dis, "steps": np.zeros(n, dtype=np.int64)}


_STEP_INFO = ("end_reason", "activity", "activity_name", "distance", "A", "disengagement", "steps")
"""The keys of :class:`ApproachEnv`'s step info: what ``final_info`` holds."""


class LastStepVectorEnv(_Base):
    """``num_envs`` copies of :class:`approach_rl.sim.last_step_env.LastStepEnv` (P2's task).

    Each episode is one step, so every step fills ``final_obs`` and ``final_info`` in every
    row (the info layout of :class:`ApproachVectorEnv`, without ``steps`` and
    ``final_state``). Its first observation is where ``navigator`` (``"scripted"`` or a callable mapping an obs batch (n, 12) float32 to actions (n,)) handed over after a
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
        project_dir=None,
        navigator: str | Navigator = "scripted",
        max_episode_steps: int | None = None,
        render_mode=None,
    ) -> None:
        # accepted as gymnasium.make_vec passes it: every episode ends on its one step
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ConfigError(f"max_episode_steps: expected at least 1, got {max_episode_steps}")
        super().__init__(
            num_envs,
            config=config,
            user_model=user_model,
            predictions=predictions,
            project_dir=project_dir,
            render_mode=render_mode,
        )
        self.navigator: Callable[[np.ndarray], np.ndarray] = resolve_navigator(navigator, self.world.cfg)
        self._states: HandoverStates | None = None

    def _action_names(self) -> str:
        return ", ".join(f"{m:g} m" for m in self.world.last_steps)

    def _n_actions(self) -> int:
        return len(self.world.last_steps)

    def _handovers(self, keys: np.ndarray, idx: np.ndarray | None = None) -> HandoverStates:
        return generate_handovers(self.world, keys, self.navigator, activity=self._fixed(idx))

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        keys = self._reset_keys(seed, options)
        self._states = self._handovers(keys)
        self._release_activity()
        return self._states.obs.copy(), _masked(self.reset_info(np.arange(self.num_envs)), self.num_envs)

    def reset_info(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The reset info (without masks) of the hand-overs now waiting in ``rows``: every step
        starts new ones, so SB3's ``reset_infos`` read them here after each step."""
        rows = np.asarray(rows, dtype=np.int64)
        act = self._states.activity[rows]  # the two fields it shows, not a copy of every one
        return {"end_reason": np.full(len(rows), "", dtype=object), "activity": act,
                "activity_name": _NAMES[act], "distance": core.distance(self._states.x[rows], self._states.y[rows])}

    def step(self, actions):
        if self._states is None:
            raise RuntimeError("call reset() before step()")
        actions = self._check_actions(actions)
        out = apply_last_step(self._states, actions, world=self.world)
        act = self._states.activity
        n = self.num_envs
        info: dict[str, Any] = _masked({
            "end_reason": _REASONS[out["end_code"]], "activity": act.copy(), "activity_name": _NAMES[act],
            "distance": out["distance"], "A": out["A"], "disengagement": out["disengagement"],
            "end_code": out["end_code"],
        }, n)
        done = np.ones(n, dtype=bool)
        _final(info, out["obs"], np.arange(n), done, {k: info[k] for k in _LAST_STEP_INFO})
        idx = np.arange(self.num_envs)
        self._states = self._handovers(self._next_keys(idx), idx)
        return self._states.obs.copy(), out["reward"], done, ~done, info


_LAST_STEP_INFO = ("end_reason", "activity", "activity_name", "distance", "A", "disengagement")
"""The keys of :class:`LastStepEnv`'s step info: what ``final_info`` holds."""
