"""Stable-Baselines3 over the project's own vector envs: ``make_vec_env`` gives SB3 a
``VecEnv`` that steps all rows in one batch call instead of SB3's ``DummyVecEnv`` looping over
single envs.

Stable-Baselines3 is optional (the ``dev`` extra): ``import approach_rl`` never imports this
module, and importing it without SB3 fails with a message saying what to install.

```python
from stable_baselines3 import PPO
from approach_rl.sim.sb3 import make_vec_env
env = make_vec_env("approach_rl/Approach-v0", n_envs=16, seed=0, project_dir=".")
PPO("MlpPolicy", env, seed=0).learn(100_000)
```
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor
except ImportError as e:  # pragma: no cover - the dev extra installs it
    raise ImportError(
        "approach_rl.sim.sb3 needs stable-baselines3: pip install 'stable-baselines3>=2.3' "
        "(or the project's dev extra)"
    ) from e


class SB3VecEnv(VecEnv):
    """A Gymnasium ``VecEnv`` with same-step autoreset (``ApproachVectorEnv``,
    ``LastStepVectorEnv``) in SB3's ``VecEnv`` API: ``step_wait`` returns (obs, rewards,
    dones, infos) with ``dones = terminated | truncated``; ``infos[i]`` holds the single env's
    step info (``end_reason``, ``distance``, ``A``, ...), ``"TimeLimit.truncated"`` (truncated
    and not terminated, as SB3's ``DummyVecEnv`` sets it: PPO bootstraps those) and, on rows
    that ended, ``terminal_observation`` and ``is_success`` (SB3's logger reports the success
    rate from it). ``set_options`` gives every row an activity (or none) for the next reset's
    episodes only; a row without a seed continues its own episodes. ``reset_infos[i]`` is
    the info of row i's current episode's reset, explicit or automatic (as DummyVecEnv
    refreshes it on an auto-reset), over the project's vector envs; over another vector env
    it stays the explicit reset's.

    Attributes and methods are the one batch env's: ``get_attr`` and ``env_method`` answer
    once per requested index with the same object.
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        mode = venv.metadata.get("autoreset_mode")
        if mode != gym.vector.AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3VecEnv needs a same-step autoreset vector env, got autoreset_mode={mode!r}")
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> np.ndarray:
        # a row without a seed continues its own episodes, as DummyVecEnv's env.reset(seed=None)
        seeds = None if all(s is None for s in self._seeds) else [None if s is None else int(s) for s in self._seeds]
        obs, info = self.venv.reset(seed=seeds, options=self._batch_options())
        self.reset_infos = _rows(info, self.num_envs)
        # as SB3's DummyVecEnv: seeds and options hold for one reset
        self._reset_seeds()
        self._reset_options()
        return obs

    def _batch_options(self) -> dict[str, Any] | None:
        """The rows' ``set_options`` as the one batch env's reset options: each row's activity
        (all rows or none), for this reset's episodes only (``keep_activity=False``: the
        auto-resets draw theirs, as DummyVecEnv's envs reset without options)."""
        rows = [dict(o or {}) for o in self._options]
        if unknown := sorted({k for o in rows for k in o} - {"activity"}):
            raise ValueError(f"set_options: expected 'activity', got {', '.join(unknown)}")
        given = [o.get("activity") for o in rows]
        if all(a is None for a in given):
            return None
        if any(a is None for a in given):
            raise ValueError("set_options: give every row an activity, or none (the rows share one batch env)")
        return {"activity": np.asarray(given, dtype=np.int64), "keep_activity": False}

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = np.asarray(terminated) | np.asarray(truncated)
        time_limit = np.asarray(truncated) & ~np.asarray(terminated)
        # each row's step info, as DummyVecEnv's rows carry the single env's (the top-level
        # arrays describe the step just taken, ended rows included)
        infos = _rows(info, self.num_envs)
        for row, t in zip(infos, time_limit, strict=True):
            row.pop("end_code", None)
            row.pop("final_obs", None)  # terminal_observation below, as SB3 names it
            row["TimeLimit.truncated"] = bool(t)
        if dones.any():
            final = info["final_obs"]
            reasons = info.get("end_reason")
            ended = np.flatnonzero(dones)
            for i in ended:
                infos[i]["terminal_observation"] = final[i]
                if reasons is not None:
                    infos[i]["is_success"] = reasons[i] == "success"
            # the project's vector envs know the new episodes' reset info; another same-step
            # env (a SyncVectorEnv, or one behind Gymnasium's vector wrappers) does not say it
            # apart from the step's, so its reset_infos keep the explicit reset's
            reset_info = getattr(self.venv.unwrapped, "reset_info", None)
            if reset_info is not None:
                for i, row in zip(ended, _rows(reset_info(ended), len(ended)), strict=True):
                    self.reset_infos[i] = row
        return obs, np.asarray(reward, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        # one batch env holds every row: an attribute cannot differ between rows
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("set_attr on a subset of rows: the rows share one batch env")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def _rows(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """One dict per row from a batched info dict (masks dropped)."""
    keys = [k for k in info if not k.startswith("_") and isinstance(info[k], np.ndarray) and len(info[k]) == n]
    return [{k: info[k][i] for k in keys} for i in range(n)]


def make_vec_env(
    env_id: str = "approach_rl/Approach-v0",
    n_envs: int = 8,
    seed: int | None = 0,
    *,
    monitor: bool = True,
    **env_kwargs: Any,
) -> VecEnv:
    """An SB3 ``VecEnv`` of ``n_envs`` rows of ``env_id``'s vector twin (``gymnasium.make_vec``
    with ``vectorization_mode="vector_entry_point"``; ``env_kwargs`` such as ``project_dir``,
    ``config`` or ``navigator`` go to it). Row i is seeded with ``seed + i`` at the first
    reset. ``monitor`` wraps it in SB3's ``VecMonitor``, as SB3's own ``make_vec_env`` wraps
    each env in a ``Monitor``, so episode returns, lengths and the success rate are logged."""
    import approach_rl  # noqa: F401  (registers the env ids)

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **env_kwargs)
    env: VecEnv = SB3VecEnv(venv)
    if seed is not None:
        env.seed(seed)
    if monitor:
        env = _Monitor(env, info_keywords=())
    return env


class _Monitor(VecMonitor):
    """SB3's ``VecMonitor`` with the monitored env's ``reset_infos``: a wrapper keeps a list
    of its own that nothing fills, so they read ``[{}, ...]`` through it, where SB3's own
    ``make_vec_env`` (a Monitor inside each env of a DummyVecEnv) shows them."""

    @property
    def reset_infos(self) -> list[dict[str, Any]]:
        return self.venv.reset_infos

    @reset_infos.setter
    def reset_infos(self, _value: list[dict[str, Any]]) -> None:
        pass  # VecEnv.__init__ sets its own empty list: the monitored env's stay the ones read


__all__: Iterable[str] = ("SB3VecEnv", "make_vec_env")
