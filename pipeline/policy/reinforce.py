"""REINFORCE (Williams 1992; the paper's Eq. 4), from rollout to loss to step.

One update: the collector plays ``episodes_per_update`` episodes with the behaviour policy
(:func:`behaviour_actions`) and returns the (s, a, w) rows of a :class:`Batch`, ``w`` being
each action's return after centring; :func:`update` takes one Adam step on
``-mean log pi(a|s) w - entropy_coef H(pi)``. What differs between P1 and P2 lives in their
collectors (``policy.collect``), never here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from approach_rl.errors import ApproachRLError
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet, sample
from approach_rl.policy.optim import Adam


@dataclass
class Batch:
    """The (s, a, w) rows of one update, flattened over time and episodes."""

    obs: np.ndarray
    actions: np.ndarray
    weights: np.ndarray
    """The final weight of each log-probability: a centred return or a leave-one-out reward."""
    obs_index: np.ndarray | None = None
    """Row i's observation is ``obs[obs_index[i]]`` when set: P2's K samples of one state share
    it, so the net runs once per state, not K times (the same loss)."""
    logits: torch.Tensor | None = None
    """The net's output on ``obs`` with its graph, when the collector already computed it."""


def epsilon(cfg: PolicyConfig, episodes_done: int) -> float:
    """The epsilon-decreasing schedule (Sect. 3.2): linear from ``epsilon_start`` to
    ``epsilon_end`` over ``epsilon_decay_episodes``."""
    if cfg.epsilon_decay_episodes <= 0:
        return cfg.epsilon_end
    frac = min(1.0, episodes_done / cfg.epsilon_decay_episodes)
    return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)


def behaviour_actions(p: np.ndarray, eps: float, rng: np.random.Generator,
                      exploit: str = "sample") -> np.ndarray:
    """With probability ``eps`` a uniform random action, else the policy's own choice.

    Three draws per row, always taken, so the stream does not depend on eps or on p.
    """
    n, k = p.shape
    u_explore, u_pick, u_random = rng.random(n), rng.random(n), rng.random(n)
    own = p.argmax(axis=1).astype(np.int64) if exploit == "greedy" else sample(p, u_pick)
    rand = np.minimum((u_random * k).astype(np.int64), k - 1)
    return np.where(u_explore < eps, rand, own)


def discounted_returns(rewards: np.ndarray, alive: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = r_t + gamma G_{t+1} within each episode; rows are time (T, N), dead steps are 0."""
    g = np.zeros(rewards.shape[1], dtype=np.float64)
    out = np.zeros(rewards.shape, dtype=np.float64)
    for t in range(rewards.shape[0] - 1, -1, -1):
        g = np.where(alive[t], rewards[t] + gamma * g, 0.0)
        out[t] = g
    return out


def centre(returns: np.ndarray, mode: str) -> np.ndarray:
    """The batch's returns as weights: ``normalize`` (minus the mean, over the std),
    ``baseline`` (minus the mean) or ``none`` (Eq. 4 as printed)."""
    if mode == "none" or returns.size == 0:
        return returns
    centred = returns - returns.mean()
    return centred if mode == "baseline" else centred / (returns.std() + 1e-8)


def lr_at(cfg: PolicyConfig, update: int, n_updates: int) -> float:
    """Constant, or a cosine decay from ``lr`` at the first update to 0 at the last."""
    if cfg.lr_schedule == "constant" or n_updates < 2:
        return cfg.lr
    return cfg.lr * 0.5 * (1.0 + math.cos(math.pi * update / (n_updates - 1)))


def entropy_coef_at(cfg: PolicyConfig, update: int, n_updates: int) -> float:
    """Constant, or falling linearly from ``entropy_coef`` to ``entropy_coef_end``."""
    if cfg.entropy_schedule == "constant" or n_updates < 2:
        return cfg.entropy_coef
    f = update / (n_updates - 1)
    return cfg.entropy_coef + f * (cfg.entropy_coef_end - cfg.entropy_coef)


def loss(net: PolicyNet, batch: Batch, entropy_coef: float) -> tuple[torch.Tensor, float]:
    """Eq. 4 negated for gradient descent, minus the entropy bonus; and the mean entropy."""
    logits = net(torch.as_tensor(batch.obs, dtype=torch.float32)) if batch.logits is None else batch.logits
    logp_all = torch.log_softmax(logits, dim=-1)
    if batch.obs_index is None:
        act = torch.as_tensor(batch.actions, dtype=torch.int64)
        w = torch.as_tensor(batch.weights, dtype=torch.float32)
        logp = logp_all.gather(1, act[:, None]).squeeze(1)
        entropy = -(logp_all.exp() * logp_all).sum(dim=1).mean()
        return -(logp * w).mean() - entropy_coef * entropy, float(entropy.detach())
    # Rows sharing an observation row are summed per (row, action) first: the same loss as
    # expanding logp_all to every row, without the (rows x actions) gather and its backward
    # (about 15% of a P2 update)
    n_obs, n_act = logp_all.shape
    cell = np.asarray(batch.obs_index, dtype=np.int64) * n_act + np.asarray(batch.actions, dtype=np.int64)
    weight = np.bincount(cell, weights=batch.weights, minlength=n_obs * n_act).reshape(n_obs, n_act)
    share = np.bincount(batch.obs_index, minlength=n_obs) / len(cell)
    entropy = -((logp_all.exp() * logp_all).sum(dim=1) * torch.as_tensor(share, dtype=torch.float32)).sum()
    pg = (logp_all * torch.as_tensor(weight, dtype=torch.float32)).sum() / len(cell)
    return -pg - entropy_coef * entropy, float(entropy.detach())


def update(net: PolicyNet, opt: Adam, batch: Batch, *, lr: float,
           entropy_coef: float) -> tuple[float, float]:
    """One Adam step on :func:`loss`; the loss and entropy for the training curve.

    A non-finite loss, or a step that leaves a weight non-finite (a huge lr can overflow with
    a finite loss), stops training with an error instead of writing NaN weights.
    """
    opt.lr = lr
    total, entropy = loss(net, batch, entropy_coef)
    if not torch.isfinite(total):
        raise ApproachRLError(f"training diverged: the loss is {float(total.detach())} (check lr, the "
                              "reward settings and entropy_coef in approach-rl.toml)")
    opt.zero_grad()
    total.backward()
    opt.step()
    # one check over every weight at once: per-tensor checks cost a forward's worth a step
    if not bool(torch.cat([p.detach().view(-1) for p in net.parameters()]).isfinite().all()):
        raise ApproachRLError("training diverged: a weight is not finite after the update (check lr "
                              "and the reward settings in approach-rl.toml)")
    return float(total.detach()), entropy
