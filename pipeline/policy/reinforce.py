"""REINFORCE on batches of finished episodes: exploration, returns, the loss of Eq. 4."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet, sample


def epsilon(cfg: PolicyConfig, episodes_done: int) -> float:
    """The epsilon-decreasing schedule: linear from ``epsilon_start`` to ``epsilon_end``."""
    if cfg.epsilon_decay_episodes <= 0:
        return cfg.epsilon_end
    frac = min(1.0, episodes_done / cfg.epsilon_decay_episodes)
    return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)


def behaviour_actions(
    p: np.ndarray, eps: float, rng: np.random.Generator, exploit: str = "sample"
) -> np.ndarray:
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


def weights(returns: np.ndarray, mode: str) -> np.ndarray:
    """Centre (and scale) the returns of the valid steps as ``PolicyConfig.returns`` says."""
    if mode == "none" or returns.size == 0:
        return returns
    centred = returns - returns.mean()
    if mode == "baseline":
        return centred
    return centred / (returns.std() + 1e-8)


@dataclass
class Batch:
    """The valid (s, a, G) triplets of one update, flattened over time and envs."""

    obs: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episodes: int
    weights: np.ndarray | None = None
    """Final per-row weights (P2's multi-sample estimators, ``policy.p2_batch``); ``None``:
    centre ``returns`` as ``PolicyConfig.returns`` says."""


class ValueNet(torch.nn.Module):
    """V(s) for ``returns = "value"``: the policy's architecture with one linear output."""

    def __init__(self, obs_size: int) -> None:
        super().__init__()
        self.body = PolicyNet(1, obs_size)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.body(obs).squeeze(-1)


def schedule_fraction(update: int, n_updates: int) -> float:
    """How far update ``update`` (0-based) is through training: 0 at the first, 1 at the last."""
    return update / (n_updates - 1) if n_updates > 1 else 0.0


def lr_at(cfg: PolicyConfig, update: int, n_updates: int) -> float:
    """The learning rate of update ``update`` under ``cfg.lr_schedule``."""
    if cfg.lr_schedule == "constant":
        return cfg.lr
    f = schedule_fraction(update, n_updates)
    shape = 1.0 - f if cfg.lr_schedule == "linear" else 0.5 * (1.0 + math.cos(math.pi * f))
    return cfg.lr * (cfg.lr_end_factor + (1.0 - cfg.lr_end_factor) * shape)


def entropy_coef_at(cfg: PolicyConfig, update: int, n_updates: int) -> float:
    """The entropy weight of update ``update`` under ``cfg.entropy_schedule``."""
    if cfg.entropy_schedule == "constant":
        return cfg.entropy_coef
    f = schedule_fraction(update, n_updates)
    return cfg.entropy_coef + f * (cfg.entropy_coef_end - cfg.entropy_coef)


def loss(
    net: PolicyNet, batch: Batch, cfg: PolicyConfig, critic: ValueNet | None = None,
    entropy_coef: float | None = None,
) -> tuple[torch.Tensor, float]:
    """Eq. 4 negated for gradient descent: -mean_t log pi(a_t | s_t) * w_t, minus an optional
    entropy bonus, plus (``returns = "value"``) the critic's squared error. Returns the loss
    and the mean policy entropy (nats) for the curves."""
    obs = torch.as_tensor(batch.obs, dtype=torch.float32)
    act = torch.as_tensor(batch.actions, dtype=torch.int64)
    value_loss = torch.zeros(())
    if cfg.returns == "value" and batch.weights is None:
        if critic is None:
            raise ValueError('returns = "value" needs a critic')
        g = torch.as_tensor(batch.returns, dtype=torch.float32)
        v = critic(obs)
        value_loss = torch.mean((v - g) ** 2)
        adv = (g - v.detach()).numpy().astype(np.float64)
        w = torch.as_tensor(adv / (adv.std() + 1e-8), dtype=torch.float32)
    elif batch.weights is not None:
        w = torch.as_tensor(batch.weights, dtype=torch.float32)
    else:
        w = torch.as_tensor(weights(batch.returns, cfg.returns), dtype=torch.float32)
    logp_all = torch.log_softmax(net(obs), dim=-1)
    logp = logp_all.gather(1, act[:, None]).squeeze(1)
    entropy = -(logp_all.exp() * logp_all).sum(dim=1).mean()
    objective = (logp * w).mean()
    coef = cfg.entropy_coef if entropy_coef is None else entropy_coef
    total = -objective - coef * entropy + value_loss
    return total, float(entropy.detach())
