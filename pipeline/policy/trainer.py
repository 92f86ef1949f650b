"""The REINFORCE training loop: batched updates, stopping rule, checkpoints that resume exactly.

Every random draw of update k comes from generators derived from (seed, which, k), and the
env is reset with a seed derived from k, so the state to resume is only the weights, Adam's
moments, k and the curve so far. A checkpoint also stores torch's and numpy's global RNG states
(unused by this loop, kept so library code that draws from them resumes identically too).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from approach_rl import atomic, config, errors, seeding
from approach_rl.console import log, progress
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import ACTIONS, PolicyNet
from approach_rl.policy.p2_batch import p2_batch
from approach_rl.policy.reinforce import (
    ValueNet,
    behaviour_actions,
    entropy_coef_at,
    epsilon,
    loss,
    lr_at,
)
from approach_rl.policy.rollout import rollout
from torch import nn

CURVE_COLUMNS = (
    "update",
    "episodes",
    "epsilon",
    "success_rate",
    "mean_return",
    "mean_length",
    "entropy",
    "loss",
)

REGION = 1 << 40
"""Env i of a reset with seed s is seeded s + i (like a list of single envs), so each training
seed owns the block of env seeds [2 seed REGION, (2 seed + 1) REGION) and each test seed the
block [(2 t + 1) REGION, (2 t + 2) REGION): training and test worlds never coincide."""


def train_reset_seed(seed: int, update: int, num_envs: int) -> int:
    """The env reset seed of training update ``update``: its envs take the next block of seeds."""
    return 2 * seed * REGION + update * num_envs


def eval_reset_seed(test_seed: int) -> int:
    """The env reset seed of the test episodes (an odd block: never a training seed)."""
    return (2 * test_seed + 1) * REGION


def init_weights(net: PolicyNet, seed: int, which: str) -> PolicyNet:
    """PyTorch's default Linear initialisation, drawn from our own generator."""
    g = seeding.torch_generator(seed, "policy", which, "init")
    with torch.no_grad():
        for layer in (net.l1, net.l2, net.l3):
            nn.init.kaiming_uniform_(layer.weight, a=math.sqrt(5), generator=g)
            bound = 1.0 / math.sqrt(layer.in_features)
            nn.init.uniform_(layer.bias, -bound, bound, generator=g)
    return net


@dataclass
class TrainResult:
    net: PolicyNet
    curve: list[dict[str, float]]
    episodes: int
    updates: int
    stopped_early: bool
    resumed_from: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def _stop(curve: list[dict[str, float]], cfg: PolicyConfig) -> bool:
    w = cfg.stop_window_updates
    if w <= 0 or len(curve) < 2 * w or curve[-1]["episodes"] < cfg.stop_min_episodes:
        return False
    last = np.mean([r["success_rate"] for r in curve[-w:]])
    before = np.mean([r["success_rate"] for r in curve[-2 * w : -w]])
    return bool(abs(last - before) < cfg.stop_tolerance)


def _global_rng() -> dict[str, Any]:
    """torch's, numpy's and Python's global RNG states as tensors and plain lists, so the
    checkpoint loads with ``weights_only=True`` (no pickled objects, no code)."""
    kind, keys, pos, has_gauss, gauss = np.random.get_state()  # noqa: NPY002 - the global state
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [kind, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss)],
        "python": [int(version), list(internal), gauss_next],
    }


def _set_global_rng(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    kind, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))  # noqa: NPY002
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))


def _save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    atomic.write_torch(path, state)


def _load_checkpoint(path: Path, cfg: PolicyConfig, fingerprint: str) -> dict[str, Any] | None:
    if not path.exists():
        return None
    state = atomic.read_torch(path, "a training checkpoint written by `approach-rl train-policy`")
    if not isinstance(state, dict) or state.get("fingerprint") != fingerprint:
        raise errors.ConfigError(
            f"{path}: checkpoint was written with another config; rerun without --resume "
            "(or with the config it was started with)"
        )
    return state


def train_loop(
    env: Any,
    cfg: PolicyConfig,
    *,
    which: str,
    fingerprint: str = "",
    checkpoint: Path | None = None,
    resume: bool = False,
    on_update: Callable[[int, dict[str, float]], None] | None = None,
    label: str = "",
) -> TrainResult:
    """Train a fresh :class:`PolicyNet` with REINFORCE on vector env ``env``.

    ``env.num_envs`` must equal ``cfg.episodes_per_update``. ``fingerprint`` identifies the run
    (config and world); a checkpoint with another fingerprint refuses to resume. ``on_update``
    is called after each update (and after its checkpoint), e.g. for TensorBoard or tests.
    """
    torch.set_num_threads(max(1, cfg.num_threads))
    n_actions = len(ACTIONS[which])
    net = init_weights(PolicyNet(n_actions), cfg.seed, which)
    critic = None
    params = list(net.parameters())
    if cfg.returns == "value":
        critic = ValueNet(net.obs_size)
        init_weights(critic.body, cfg.seed, f"{which}-critic")
        params += list(critic.parameters())
    opt = torch.optim.Adam(params, lr=cfg.lr, betas=tuple(cfg.adam_betas))
    batch_size = int(env.num_envs)
    n_updates = max(1, math.ceil(cfg.episodes / batch_size))
    curve: list[dict[str, float]] = []
    start = 0
    state = _load_checkpoint(checkpoint, cfg, fingerprint) if (resume and checkpoint) else None
    if state is not None:
        net.load_state_dict(state["model"])
        if critic is not None:
            critic.load_state_dict(state["critic"])
        opt.load_state_dict(state["optimizer"])
        curve = list(state["curve"])
        start = int(state["update"])
        _set_global_rng(state["global_rng"])
        log.info("%s: resuming at update %d of %d", which, start, n_updates)
    elif cfg.normalize_obs:
        obs0, _ = env.reset(seed=train_reset_seed(cfg.seed, 0, batch_size))
        net.set_normalization(obs0)
        if critic is not None:
            critic.body.set_normalization(obs0)
    stopped = bool(state and state.get("stopped"))
    with progress() as bar:
        task = bar.add_task(label or f"train {which}", total=n_updates, completed=start, status="")
        for k in range(start, n_updates):
            if stopped:
                break
            eps = epsilon(cfg, k * batch_size)
            rng = seeding.rng(cfg.seed, "policy", which, "explore", k)

            def choose(p: np.ndarray, eps: float = eps, rng: np.random.Generator = rng) -> np.ndarray:
                return behaviour_actions(p, eps, rng, cfg.exploit)

            reset_seed = train_reset_seed(cfg.seed, k, batch_size)
            if getattr(cfg, "multi_sample", False):
                batch, ep = p2_batch(env, net.probs, choose, seed=reset_seed,
                                     estimator=cfg.estimator, samples_per_state=cfg.samples_per_state,
                                     returns=cfg.returns)
            else:
                batch, ep = rollout(env, net.probs, choose, seed=reset_seed, gamma=cfg.gamma,
                                    max_steps=cfg.max_steps)
            lr = lr_at(cfg, k, n_updates)
            for group in opt.param_groups:
                group["lr"] = lr
            total, entropy = loss(net, batch, cfg, critic, entropy_coef_at(cfg, k, n_updates))
            opt.zero_grad(set_to_none=True)
            total.backward()
            opt.step()
            row = {
                "update": k + 1,
                "episodes": (k + 1) * batch_size,
                "epsilon": eps,
                "success_rate": float(ep.success.mean()),
                "mean_return": float(ep.total_reward.mean()),
                "mean_length": float(ep.length.mean()),
                "entropy": entropy,
                "loss": float(total.detach()),
            }
            curve.append(row)
            stopped = _stop(curve, cfg)
            last = k + 1 == n_updates or stopped
            every = cfg.checkpoint_every_updates
            if checkpoint is not None and every > 0 and ((k + 1) % every == 0 or last):
                _save_checkpoint(checkpoint, {
                    "fingerprint": fingerprint,
                    "model": net.state_dict(),
                    "critic": critic.state_dict() if critic is not None else None,
                    "optimizer": opt.state_dict(),
                    "update": k + 1,
                    "curve": curve,
                    "stopped": stopped,
                    "global_rng": _global_rng(),
                    "config": config.to_dict(cfg),
                })
            bar.update(task, advance=1, status=f"success {row['success_rate']:.3f}")
            if on_update is not None:
                on_update(k, row)
    return TrainResult(
        net=net.eval(),
        curve=curve,
        episodes=len(curve) * batch_size,
        updates=len(curve),
        stopped_early=stopped and len(curve) < n_updates,
        resumed_from=start,
    )
