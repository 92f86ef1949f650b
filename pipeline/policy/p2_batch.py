"""P2's batches with several actions per hand-over state (variance-reduced estimators).

P2's episodes have one step, and the expensive part of one is the hand-over: the navigator
runs a whole approach to produce the state. The last step itself is a pure function of the
state and the action (``approach_rl.sim.last_step.apply_last_step``), whose random draws come
from the state's own key. So one hand-over state can be replayed with several actions, and
those actions see the same uniforms (common random numbers): their reward *differences* are
due to the actions alone. Two estimators use this (``P2Config.estimator``):

- ``sampled`` with ``samples_per_state = K > 1``: REINFORCE with K sampled actions per state
  and the leave-one-out baseline (Kool, van Hoof, Welling 2019, "Buy 4 REINFORCE samples, get
  a baseline for free!"): sample k of state s is weighted by
  ``r_k - mean_{j != k} r_j``, which does not depend on a_k, so the estimator stays unbiased
  (a state-dependent baseline, as Williams 1992 allows). Actions are drawn as in plain
  REINFORCE (epsilon exploration, then the policy).
- ``all_actions``: the expected ("all-action") policy gradient
  ``sum_a pi(a|s) (r(s,a) - sum_b pi(b|s) r(s,b)) grad log pi(a|s)`` with every action's
  reward sampled once per state (common random numbers). Not REINFORCE strictly: no action is
  sampled, so there is no exploration and epsilon has no effect.

Both return a :class:`~approach_rl.policy.reinforce.Batch` whose ``weights`` are final, so
the loss of Eq. 4 (``-mean log pi(a|s) w``) is unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from approach_rl.policy.reinforce import Batch
from approach_rl.policy.rollout import SUCCESS, Episodes

ProbsFn = Callable[[np.ndarray], np.ndarray]
ActionFn = Callable[[np.ndarray], np.ndarray]


def leave_one_out(rewards: np.ndarray) -> np.ndarray:
    """``r_k - mean_{j != k} r_j`` per state for rewards (K, n): sample k of state i in row k.

    Equal to ``K / (K - 1) (r_k - mean_j r_j)``; needs K >= 2.
    """
    k = rewards.shape[0]
    if k < 2:
        raise ValueError(f"the leave-one-out baseline needs at least 2 samples per state, got {k}")
    return (rewards - (rewards.sum(axis=0, keepdims=True) - rewards) / (k - 1)).astype(np.float64)


def all_action_weights(p: np.ndarray, rewards: np.ndarray) -> np.ndarray:
    """Weights (n, k) that make ``-mean over the n k rows of log pi(a|s) w`` the negated
    expected policy gradient: ``w[s, a] = k pi(a|s) (r(s,a) - sum_b pi(b|s) r(s,b))`` (the
    factor k undoes the mean over the k rows of each state)."""
    p = np.asarray(p, dtype=np.float64)
    v = (p * rewards).sum(axis=1, keepdims=True)
    return p.shape[1] * p * (rewards - v)


def reward_scale(rewards: np.ndarray, p: np.ndarray | None = None) -> float:
    """The std of the rewards the batch's actions earn (under ``p`` per state for all actions):
    ``returns = "normalize"`` divides the weights by it, the scale plain REINFORCE normalises
    by, so the entropy bonus keeps its relative weight whatever the estimator."""
    if p is None:
        return float(rewards.std())
    p = np.asarray(p, dtype=np.float64)
    mean = float((p * rewards).sum(axis=1).mean())
    return float(np.sqrt((p * (rewards - mean) ** 2).sum(axis=1).mean()))


def _episodes(states: Any, out: list[dict[str, np.ndarray]], p: np.ndarray | None) -> Episodes:
    """Per-state outcomes for the training curves: the mean over the K samples (``p=None``) or
    the expectation under the policy ``p`` (all actions)."""
    n = len(states)
    reward = np.stack([o["reward"] for o in out])
    success = np.stack([o["end_code"] == SUCCESS for o in out]).astype(np.float64)
    dist = np.stack([o["distance"] for o in out])
    wt = np.full(reward.shape, 1.0 / len(out)) if p is None else np.asarray(p, np.float64).T
    return Episodes(
        success=(wt * success).sum(axis=0),  # a success probability per state
        end_code=out[0]["end_code"],
        length=np.ones(n, dtype=np.int64),
        total_reward=(wt * reward).sum(axis=0),
        activity=np.asarray(states.activity, dtype=np.int64).copy(),
        distance=(wt * dist).sum(axis=0),
        extra={},
    )


def p2_batch(
    env: Any,
    probs: ProbsFn,
    choose: ActionFn,
    *,
    seed: int,
    estimator: str,
    samples_per_state: int,
    returns: str,
) -> tuple[Batch, Episodes]:
    """One update's batch on ``env`` (a ``LastStepVectorEnv``): ``env.num_envs`` hand-over
    states from one reset, each replayed with K sampled actions (``estimator = "sampled"``,
    rows ordered sample-major: sample k of state i is row k n + i) or with every action
    (``"all_actions"``, rows state-major). ``returns``: ``normalize`` divides the weights by
    :func:`reward_scale`, ``baseline`` and ``none`` leave them as the estimator gives them."""
    from approach_rl.sim.last_step import apply_last_step

    obs, _ = env.reset(seed=int(seed))
    # the states the reset just generated: apply_last_step replays them with any actions, the
    # random draws coming from each state's key (rng=None), so all K actions share them
    states = env.states
    world = env.world
    n = len(states)
    p = probs(obs)
    if estimator == "all_actions":
        k = p.shape[1]
        out = [apply_last_step(states, np.full(n, a), world=world) for a in range(k)]
        r = np.stack([o["reward"] for o in out], axis=1)  # (n, k)
        w = all_action_weights(p, r)
        scale = reward_scale(r, p)
        batch_obs = np.repeat(np.asarray(obs, np.float32), k, axis=0)
        actions = np.tile(np.arange(k, dtype=np.int64), n)
        returns_flat = r.reshape(-1)
        ep = _episodes(states, out, p)
    elif estimator == "sampled":
        kk = samples_per_state
        a = np.asarray(choose(np.tile(p, (kk, 1))), dtype=np.int64).reshape(kk, n)
        out = [apply_last_step(states, a[j], world=world) for j in range(kk)]
        r = np.stack([o["reward"] for o in out])  # (K, n)
        w = leave_one_out(r)
        scale = reward_scale(r)
        batch_obs = np.tile(np.asarray(obs, np.float32), (kk, 1))
        actions = a.reshape(-1)
        returns_flat = r.reshape(-1)
        ep = _episodes(states, out, None)
    else:
        raise ValueError(f"estimator: expected sampled or all_actions, got {estimator!r}")
    w = w.reshape(-1)
    if returns == "normalize":
        w = w / (scale + 1e-8)
    return Batch(obs=batch_obs, actions=actions, returns=returns_flat, episodes=n, weights=w), ep
