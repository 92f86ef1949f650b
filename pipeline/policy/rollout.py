"""One episode per environment, all at once, on a vector env with same-step autoreset.

Each update resets the vector env with its own seed and runs until every row has finished one
episode; steps a row takes after its episode ended (the autoreset's next episode) are masked
out. So a batch is exactly ``num_envs`` complete on-policy episodes, and the env's whole state
is a function of the reset seed: a checkpoint needs no env internals to resume exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from approach_rl.policy.reinforce import Batch, discounted_returns

ProbsFn = Callable[[np.ndarray], np.ndarray]
"""Maps observations (N, 12) to action probabilities (N, k): ``PolicyNet.probs``, or one-hot
rows of a scripted navigator's actions."""
ActionFn = Callable[[np.ndarray], np.ndarray]
"""Maps action probabilities (N, k) to actions (N,): exploration lives here."""

SUCCESS = 1
"""``end_code`` of a successful episode (index of "success" in sim.END_REASONS)."""


@dataclass
class Episodes:
    """Per-episode outcomes of one rollout, each (N,)."""

    success: np.ndarray
    end_code: np.ndarray
    length: np.ndarray
    total_reward: np.ndarray
    activity: np.ndarray
    distance: np.ndarray
    extra: dict[str, np.ndarray]


def _col(info: dict[str, Any], key: str, n: int, fill: float = np.nan) -> np.ndarray:
    value = info.get(key)
    if value is None:
        return np.full(n, fill)
    return np.asarray(value)


def rollout(
    env: Any,
    probs: ProbsFn,
    choose: ActionFn,
    *,
    seed: int,
    gamma: float,
    max_steps: int,
    keep_info: tuple[str, ...] = (),
    collect: bool = True,
) -> tuple[Batch | None, Episodes]:
    """Run one episode in each of ``env.num_envs`` rows (actions ``choose(probs(obs))``); return the (s, a, G) batch and outcomes.

    ``keep_info`` names extra info arrays to record for each row on the step its episode ended.
    ``collect=False`` skips storing transitions (test rollouts).
    """
    obs, info = env.reset(seed=int(seed))
    n = obs.shape[0]
    alive = np.ones(n, dtype=bool)
    obs_t, act_t, rew_t, alive_t = [], [], [], []
    ep = Episodes(
        success=np.zeros(n, dtype=bool),
        end_code=np.zeros(n, dtype=np.int64),
        length=np.zeros(n, dtype=np.int64),
        total_reward=np.zeros(n, dtype=np.float64),
        activity=_col(info, "activity", n, -1).astype(np.int64).copy(),
        distance=np.full(n, np.nan),
        extra={k: np.full(n, np.nan) for k in keep_info},
    )
    for _ in range(max_steps):
        actions = choose(probs(obs))
        next_obs, reward, terminated, truncated, info = env.step(actions)
        reward = np.asarray(reward, dtype=np.float64)
        if collect:
            obs_t.append(np.asarray(obs, dtype=np.float32))
            act_t.append(actions)
            rew_t.append(np.where(alive, reward, 0.0))
            alive_t.append(alive.copy())
        ep.total_reward += np.where(alive, reward, 0.0)
        ep.length += alive
        ended = alive & (np.asarray(terminated) | np.asarray(truncated))
        if ended.any():
            code = _col(info, "end_code", n, 0).astype(np.int64)
            ep.end_code[ended] = code[ended]
            ep.distance[ended] = _col(info, "distance", n)[ended]
            for k in keep_info:
                ep.extra[k][ended] = _col(info, k, n)[ended]
            alive &= ~ended
        obs = next_obs
        if not alive.any():
            break
    ep.success = ep.end_code == SUCCESS
    if not collect:
        return None, ep
    mask = np.stack(alive_t)
    g = discounted_returns(np.stack(rew_t), mask, gamma)
    batch = Batch(
        obs=np.stack(obs_t)[mask],
        actions=np.stack(act_t)[mask],
        returns=g[mask],
        episodes=n,
    )
    return batch, ep
