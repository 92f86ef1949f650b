"""What P1 and P2 learn from: each policy's collector plays one update's episodes.

A collector maps (update k, the policy being trained, the behaviour rule) to a REINFORCE
:class:`~approach_rl.policy.reinforce.Batch` and the numbers of the training curve. Every
random draw of update k is a function of (seed, k), so a checkpoint needs no env state to
resume exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from approach_rl.policy.config import P2Config, PolicyConfig
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.reinforce import Batch, centre, discounted_returns
from approach_rl.sim import core
from approach_rl.sim.last_step import HandoverStates, apply_last_step
from approach_rl.sim.navigator import resolve_navigator
from approach_rl.sim.rollout import generate_handovers, play, seed_keys, train_reset_seed

ChooseFn = Callable[[np.ndarray], np.ndarray]
"""Action probabilities (n, k) -> actions (n,): exploration lives here."""

@dataclass
class P1Collector:
    """Whole approach episodes (Sect. 3.2): each action weighted by its centred discounted return."""

    world: core.World
    cfg: PolicyConfig

    def keys(self, k: int) -> np.ndarray:
        n = self.cfg.episodes_per_update
        return seed_keys(train_reset_seed(self.cfg.seed, k, n), n)

    def start_obs(self) -> np.ndarray:
        return core.start(self.world, self.keys(0))[1]

    def __call__(self, k: int, net: PolicyNet, choose: ChooseFn) -> tuple[Batch, dict[str, float]]:
        ep = play(self.world, self.keys(k), lambda obs: choose(net.probs(obs)), trace=True)
        alive = ep.alive
        g = discounted_returns(ep.rewards, alive, self.cfg.gamma)[alive]
        batch = Batch(obs=ep.obs[alive], actions=ep.actions[alive], weights=centre(g, self.cfg.returns))
        return batch, {"success_rate": float(ep.success.mean()),
                       "mean_return": float(ep.total_reward.mean()),
                       "mean_length": float(ep.steps.mean())}


@dataclass
class P2Collector:
    """One-step episodes from hand-over states, each state replayed with K sampled last steps.

    The expensive part of a P2 episode is its start (a whole approach by the navigator); the
    last step is a pure function of state and action whose random draws come from the state's
    key, so K actions on one state see the same draws and their reward differences are due to
    the actions alone. With K > 1 sample k is weighted by its reward minus the mean of the other
    K - 1 (the leave-one-out baseline of Kool, van Hoof, Welling 2019: it does not depend on
    a_k, so this stays REINFORCE with a baseline); ``returns = "normalize"`` divides by the
    rewards' std, the scale plain REINFORCE uses, so the entropy weight keeps its meaning.
    """

    world: core.World
    cfg: P2Config
    navigator: Any

    pool: dict[int, tuple[HandoverStates, LastStepTable]] = field(default_factory=dict, repr=False)

    def states(self, k: int) -> HandoverStates:
        """Update k's hand-over states: those of update k mod ``handover_pool_updates``, made
        once (the navigator's approaches are most of an update's cost), or fresh ones (0)."""
        return self._entry(k)[0]

    def _entry(self, k: int) -> tuple[HandoverStates, LastStepTable]:
        """Update k's states with the reward and success of every last step from each: a
        replayed state's last step is a pure function of (state, action), so a pool entry's
        table is computed once instead of K times per replay (the same numbers, bit for bit)."""
        if self.cfg.handover_pool_updates:
            if not self.pool:
                self._fill_pool()
            return self.pool[k % self.cfg.handover_pool_updates]
        return self._fresh(k, 1)[0]

    def _fill_pool(self) -> None:
        """Every pool entry the run can replay, in one batch: update k's episodes are the
        seeds right after update k - 1's, and each hand-over depends on its own key only, so
        one batch of m x n episodes gives the same states as m batches of n, at a quarter of
        the time (fewer, longer numpy and torch calls)."""
        self.pool = dict(enumerate(self._fresh(0, min(self.cfg.handover_pool_updates, self.cfg.n_updates))))

    def _fresh(self, k: int, updates: int) -> list[tuple[HandoverStates, LastStepTable]]:
        """The hand-overs (and their last-step tables) of updates k .. k + updates - 1."""
        n = self.cfg.episodes_per_update
        states = generate_handovers(self.world, seed_keys(train_reset_seed(self.cfg.seed, k, n), n * updates),
                                    resolve_navigator(self.navigator, self.world.cfg))
        table = LastStepTable.of(states, self.world)
        return [(states.take(np.arange(j * n, (j + 1) * n)),
                 LastStepTable(table.reward[j * n : (j + 1) * n], table.success[j * n : (j + 1) * n]))
                for j in range(updates)]

    def start_obs(self) -> np.ndarray:
        return self.states(0).obs

    def __call__(self, k: int, net: PolicyNet, choose: ChooseFn) -> tuple[Batch, dict[str, float]]:
        states, table = self._entry(k)
        n, kk = len(states), self.cfg.samples_per_state
        obs = np.asarray(states.obs, np.float32)
        # the batch's rows are these states, so one forward, kept with its graph, serves both
        # the behaviour probabilities and the loss
        logits = net(torch.as_tensor(obs))
        p = torch.softmax(logits.detach(), dim=-1).numpy()
        a = np.asarray(choose(np.tile(p, (kk, 1))), dtype=np.int64).reshape(kk, n)
        r = table.reward[np.arange(n), a]  # (K, n), sample-major like the rows below
        if kk == 1:
            w = centre(r[0], self.cfg.returns)
        else:
            w = leave_one_out(r).reshape(-1)
            if self.cfg.returns == "normalize":
                w = w / (r.std() + 1e-8)
        batch = Batch(obs=obs, actions=a.reshape(-1), weights=w,
                      obs_index=np.tile(np.arange(n), kk), logits=logits)
        success = table.success[np.arange(n), a].mean()
        return batch, {"success_rate": float(success), "mean_return": float(r.mean()),
                       "mean_length": 1.0}


@dataclass(frozen=True)
class LastStepTable:
    """The outcome of every last step from each of n hand-over states: (n, n_last_steps)."""

    reward: np.ndarray
    success: np.ndarray

    @classmethod
    def of(cls, states: HandoverStates, world: core.World) -> LastStepTable:
        n = len(states)
        out = [apply_last_step(states, np.full(n, j, dtype=np.int64), world=world)
               for j in range(len(world.last_steps))]
        return cls(reward=np.stack([o["reward"] for o in out], axis=1),
                   success=np.stack([o["success"] for o in out], axis=1))


def leave_one_out(rewards: np.ndarray) -> np.ndarray:
    """``r_k - mean_{j != k} r_j`` per state for rewards (K, n); needs K >= 2."""
    k = rewards.shape[0]
    if k < 2:
        raise ValueError(f"the leave-one-out baseline needs at least 2 samples per state, got {k}")
    return (rewards - (rewards.sum(axis=0, keepdims=True) - rewards) / (k - 1)).astype(np.float64)
