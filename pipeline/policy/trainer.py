"""The training loop: REINFORCE updates, the stopping rule, checkpoints that resume exactly."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from approach_rl import config, seeding
from approach_rl.console import log, progress, warn
from approach_rl.policy import checkpoint, reinforce
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.optim import Adam
from torch import nn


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


def _stop(curve: list[dict[str, float]], cfg: PolicyConfig) -> bool:
    """Sect. 4.1: stop once the success rate of the last window no longer differs from the one
    before by more than ``stop_tolerance``."""
    w = cfg.stop_window_updates
    if w <= 0 or len(curve) < 2 * w or curve[-1]["episodes"] < cfg.stop_min_episodes:
        return False
    last = np.mean([r["success_rate"] for r in curve[-w:]])
    before = np.mean([r["success_rate"] for r in curve[-2 * w : -w]])
    return bool(abs(last - before) < cfg.stop_tolerance)


def train_loop(collect: Any, n_actions: int, cfg: PolicyConfig, *, which: str,
               fingerprint: str = "", checkpoint_path: Path | None = None, resume: bool = False,
               on_update: Callable[[int, dict[str, float]], None] | None = None,
               label: str = "") -> TrainResult:
    """Train a fresh :class:`PolicyNet` on the batches ``collect(k, net, choose)`` plays
    (``policy.collect``). ``fingerprint`` identifies the run; a checkpoint with another one
    refuses to resume. ``on_update(k, row)`` runs after each update and its checkpoint."""
    torch.set_num_threads(max(1, cfg.num_threads))
    net = init_weights(PolicyNet(n_actions, log_proba_floor=cfg.log_proba_floor), cfg.seed, which)
    opt = Adam(net.parameters(), lr=cfg.lr)
    batch_size = cfg.episodes_per_update
    n_updates = cfg.n_updates
    state = checkpoint.load(checkpoint_path, fingerprint) if resume else None
    if not resume and checkpoint_path is not None and checkpoint_path.exists():
        # an interrupted run's work: say so before the first save replaces it
        warn(f"{label or which}: starting over; {checkpoint_path} holds an interrupted run's checkpoint, "
             "which this run replaces (if it was written under these settings, stop now and rerun "
             "the same command, `approach-rl train-policy` or `approach-rl run`, with --resume "
             "to continue it)")
    if state is not None:
        net.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        log.info("%s: resuming at update %d of %d", which, state["update"], n_updates)
    elif cfg.normalize_obs:
        net.set_normalization(collect.start_obs())
    curve = list(state["curve"]) if state else []
    start = int(state["update"]) if state else 0
    stopped = bool(state and state["stopped"])
    with progress() as bar:
        task = bar.add_task(label or f"train {which}", total=n_updates, completed=start, status="")
        for k in range(start, start if stopped else n_updates):  # a stopped run resumes done
            eps = reinforce.epsilon(cfg, k * batch_size)
            rng = seeding.rng(cfg.seed, "policy", which, "explore", k)
            batch, stats = collect(k, net,
                                   lambda p, e=eps, g=rng: reinforce.behaviour_actions(p, e, g, cfg.exploit))
            total, entropy = reinforce.update(
                net, opt, batch, lr=reinforce.lr_at(cfg, k, n_updates),
                entropy_coef=reinforce.entropy_coef_at(cfg, k, n_updates))
            row = {"update": k + 1, "episodes": (k + 1) * batch_size, "epsilon": eps, **stats,
                   "entropy": entropy, "loss": total}
            curve.append(row)
            stopped = _stop(curve, cfg)
            every = cfg.checkpoint_every_updates
            if checkpoint_path is not None and every > 0 and (
                    (k + 1) % every == 0 or k + 1 == n_updates or stopped):
                checkpoint.save(checkpoint_path, {
                    "fingerprint": fingerprint, "model": net.state_dict(),
                    "optimizer": opt.state_dict(), "update": k + 1, "curve": curve,
                    "stopped": stopped, "config": config.to_dict(cfg)})
            bar.update(task, advance=1, status=f"success {row['success_rate']:.3f}")
            if on_update is not None:
                on_update(k, row)
            if stopped:
                break
    return TrainResult(net=net.eval(), curve=curve, episodes=len(curve) * batch_size,
                       updates=len(curve), stopped_early=stopped and len(curve) < n_updates,
                       resumed_from=start)
