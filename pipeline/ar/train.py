"""One fit: RMSprop on categorical cross-entropy, early stopping on the validation error rate."""

from __future__ import annotations

import contextlib
import copy
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
import torch
from approach_rl import config, seeding
from approach_rl.ar.config import ArConfig
from approach_rl.ar.model import build_net, predict_logits
from torch import nn

T = TypeVar("T")

EpochCallback = Callable[[int, dict[str, float]], None]
"""Called after every epoch with (epoch starting at 1, {"train_loss", "train_acc", "val_acc"?})."""


@dataclass
class FitResult:
    net: nn.Module
    best_epoch: int
    """Epoch (from 1) whose weights were kept."""
    history: dict[str, list[float]] = field(default_factory=dict)
    """Per epoch: train_loss, train_acc, and val_acc when there was a validation set."""


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        from approach_rl.errors import ConfigError

        raise ConfigError("device: cuda requested but torch sees no CUDA device: use --device cpu")
    return torch.device(name)


def bf16_fails(model: str, device: torch.device) -> str | None:
    """Why ``device`` cannot train ``model``'s layers under bfloat16 autocast (torch's first
    line), or None. oneDNN on a CPU without bf16 instructions has no bf16 LSTM, and says so only
    when the first batch runs: a two-step probe finds it before any stage does."""
    layer = torch.nn.LSTM(4, 4, batch_first=True) if model == "lstm" else torch.nn.Conv1d(4, 4, 3)
    x = torch.zeros(2, 4, 4, device=device)
    try:
        with torch.autocast(device.type, dtype=torch.bfloat16):
            out = layer.to(device)(x)
        (out[0] if isinstance(out, tuple) else out).float().sum().backward()
    except RuntimeError as exc:
        return str(exc).split(". ")[0].splitlines()[0] if str(exc) else type(exc).__name__
    return None


def check_machine(cfg: ArConfig) -> None:
    """``[ar] device`` and ``autocast_bf16`` against this machine: train-ar runs this first,
    and ``approach-rl run`` before any stage when train-ar is due (so synth and ingest do not run
    for a train-ar that cannot). Only then: status, train-policy or a sweep's driver on another
    machine must not be refused for a recognizer they do not train."""
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise config.bad("ar.device", "cuda", "\"cpu\" or \"auto\" on this machine: torch sees no CUDA device")
    if cfg.autocast_bf16 and cfg.model != "gb":
        device = resolve_device(cfg.device)
        if why := bf16_fails(cfg.model, device):
            raise config.bad("ar.autocast_bf16", True, f"false on this machine: {device.type} cannot train "
                             f"the {cfg.model} under bfloat16 ({why[:100]})")


def cpu_threads(requested: int) -> int:
    return requested if requested > 0 else max(1, min(os.cpu_count() or 1, 8))


@contextlib.contextmanager
def deterministic(device: torch.device, threads: int) -> Iterator[None]:
    """Fixed thread count and deterministic kernels for the duration of a stage, then the
    caller's settings back (other stages in the same process keep theirs)."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(threads)
    if device.type == "cpu":
        torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_det)


def fold_workers(cfg: ArConfig, device: torch.device) -> int:
    """Folds trained side by side. Each fit runs single-threaded in its own Python thread:
    torch releases the GIL inside the LSTM kernels, and a small LSTM scales far better across
    folds than across intra-op threads. On CUDA one at a time (the GPU serialises them anyway)."""
    if device.type != "cpu" or cfg.model == "gb":  # scikit-learn spreads one fit over the cores
        return 1
    n = cfg.fold_workers or (os.cpu_count() or 1)
    return max(1, min(n, cfg.folds))


def parallel_map(fn: Callable[[int], T], items: Iterable[int], workers: int) -> list[T]:
    """``[fn(i) for i in items]``, on ``workers`` threads; results in input order, so the
    numbers do not depend on the worker count (every fit draws from its own seeded stream)."""
    items = list(items)
    if workers <= 1:
        return [fn(i) for i in items]
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ar-fold") as pool:
        return list(pool.map(fn, items))


def augment(xb: torch.Tensor, cfg: ArConfig, generator: torch.Generator) -> torch.Tensor:
    """Wearable windows (B, steps, 3 * k, sample-major x, y, z) rolled in time, rotated, scaled
    and jittered per window (``[ar] augment_*``), drawn from ``generator`` (CPU), returned on
    ``xb``'s device."""
    b, steps, f = xb.shape
    xyz = xb.reshape(b, steps * (f // 3), 3)
    if cfg.augment_shift_samples:
        n = xyz.shape[1]
        shift = torch.randint(0, cfg.augment_shift_samples + 1, (b, 1), generator=generator)
        idx = (torch.arange(n)[None, :] + shift) % n
        xyz = torch.gather(xyz, 1, idx.to(xb.device)[:, :, None].expand(b, n, 3))
    if cfg.augment_rotation_deg:
        axis = torch.randn(b, 3, generator=generator)
        axis = axis / axis.norm(dim=1, keepdim=True).clamp_min(1e-8)
        angle = (torch.rand(b, generator=generator) * 2 - 1) * np.deg2rad(cfg.augment_rotation_deg)
        kx = torch.zeros(b, 3, 3)
        kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
        kx = kx - kx.transpose(1, 2)
        s, c = torch.sin(angle)[:, None, None], torch.cos(angle)[:, None, None]
        rot = torch.eye(3) + s * kx + (1 - c) * kx @ kx  # Rodrigues
        xyz = xyz @ rot.transpose(1, 2).to(xb.device)
    if cfg.augment_scale:
        scale = 1 + (torch.rand(b, 1, 1, generator=generator) * 2 - 1) * cfg.augment_scale
        xyz = xyz * scale.to(xb.device)
    if cfg.augment_jitter_g:
        xyz = xyz + cfg.augment_jitter_g * torch.randn(xyz.shape, generator=generator).to(xb.device)
    return xyz.reshape(b, steps, f)


def fit(
    X: np.ndarray,
    y: np.ndarray,
    n_classes: int,
    cfg: ArConfig,
    *,
    stream: tuple[str | int, ...],
    device: torch.device,
    units: tuple[int, int] | None = None,
    X_val: np.ndarray | None = None,
    y_val: np.ndarray | None = None,
    epochs: int | None = None,
    on_epoch: EpochCallback | None = None,
    modality: str | None = None,
) -> FitResult:
    """Train one recognizer on sequences ``X`` (N, steps, features).

    With a validation set: up to ``cfg.epochs_max`` epochs, stopping after
    ``cfg.patience_epochs`` without a lower validation error rate, best weights kept. Without
    one: exactly ``epochs`` epochs. ``modality`` "wearable" turns on the ``[ar] augment_*``
    transforms (they rotate x, y, z triples, which camera features are not).

    ``[ar] model = "gb"`` fits trees instead (ar/trees.py): no validation set; ``epochs`` is
    then the number of boosting iterations, ``best_epoch`` the number fitted.
    """
    if cfg.model == "gb":
        from approach_rl.ar.trees import fit_trees

        seed = int(seeding.rng(cfg.seed, *stream, "init").integers(2**31))
        net, history = fit_trees(X, y, n_classes, accelerometer=modality == "wearable", seed=seed, iterations=epochs)
        return FitResult(net=net.to(device), best_epoch=len(history["train_loss"]), history=history)
    arch = {"units": list(units or cfg.units), "channels": cfg.cnn_channels, "output": cfg.lstm_output,
            "summary": modality == "wearable" and cfg.wearable_reading == "summary"}
    net = build_net(cfg.model, X.shape[-1], arch, n_classes)
    net.init_weights(seeding.torch_generator(cfg.seed, *stream, "init"))
    net.fit_standardisation(X)
    net.to(device)
    opt = torch.optim.RMSprop(net.parameters(), lr=cfg.learning_rate, alpha=cfg.rmsprop_rho, eps=1e-7)
    # The averaged copy is what gets validated and kept; its buffers (standardisation, batch-norm
    # statistics) are the live net's, copied only when it is read
    averaged = copy.deepcopy(net) if cfg.weight_average else None
    steps = 0
    loss_fn = nn.CrossEntropyLoss()
    shuffle = seeding.torch_generator(cfg.seed, *stream, "shuffle")
    augmenting = modality == "wearable" and cfg.augments
    aug_gen = seeding.torch_generator(cfg.seed, *stream, "augment")
    Xt = torch.as_tensor(X, dtype=torch.float32)
    yt = torch.as_tensor(y, dtype=torch.int64)
    if device.type != "cpu":
        Xt, yt = Xt.to(device), yt.to(device)
    validate = X_val is not None and len(X_val) > 0
    n_epochs = cfg.epochs_max if validate or epochs is None else epochs
    history: dict[str, list[float]] = {"train_loss": [], "train_acc": []}
    if validate:
        history["val_acc"] = []
    best_err, best_epoch, best_state, waited = np.inf, n_epochs, None, 0
    sched = (torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=n_epochs)
             if cfg.lr_schedule == "cosine" else None)
    for epoch in range(1, n_epochs + 1):
        net.train()
        order = torch.randperm(len(Xt), generator=shuffle).to(Xt.device)
        loss_sum = torch.zeros((), device=device)
        correct = torch.zeros((), device=device, dtype=torch.int64)
        for start in range(0, len(order), cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            xb, yb = Xt[idx].to(device, non_blocking=True), yt[idx].to(device, non_blocking=True)
            if augmenting:
                xb = augment(xb, cfg, aug_gen)
            opt.zero_grad(set_to_none=True)
            with torch.autocast(device.type, dtype=torch.bfloat16, enabled=cfg.autocast_bf16):
                logits = net(xb)
            loss = loss_fn(logits.float(), yb)
            loss.backward()
            opt.step()
            steps += 1
            if averaged is not None:
                # the plain mean of the steps so far until it spans 1 / (1 - decay) of them: an
                # average begun at the random initial weights would keep 0.99^k of them, half
                # after a small cohort's first epoch
                decay = min(cfg.weight_average, (steps - 1) / steps)
                with torch.no_grad():
                    for p_avg, p in zip(averaged.parameters(), net.parameters(), strict=True):
                        p_avg.lerp_(p, 1.0 - decay)
            # Accumulated on the device: no host sync per batch on CUDA.
            loss_sum += loss.detach() * len(idx)
            correct += (logits.detach().argmax(1) == yb).sum()
        if sched is not None:
            sched.step()
        stats = {"train_loss": float(loss_sum) / len(Xt), "train_acc": float(correct) / len(Xt)}
        history["train_loss"].append(stats["train_loss"])
        history["train_acc"].append(stats["train_acc"])
        if validate:
            kept = _with_buffers(averaged, net) if averaged is not None else net
            val_acc = float((predict_logits(kept, X_val, device).argmax(1) == y_val).mean())
            history["val_acc"].append(val_acc)
            stats["val_acc"] = val_acc
            if 1.0 - val_acc < best_err:
                best_err, best_epoch, waited = 1.0 - val_acc, epoch, 0
                best_state = copy.deepcopy(kept.state_dict())
            else:
                waited += 1
        if on_epoch is not None:
            on_epoch(epoch, stats)
        if validate and waited and waited >= cfg.patience_epochs:
            break
    if best_state is None and averaged is not None:
        best_state = _with_buffers(averaged, net).state_dict()
    if best_state is not None:
        net.load_state_dict(best_state)
    return FitResult(net=net.eval(), best_epoch=best_epoch, history=history)


def _with_buffers(averaged: nn.Module, net: nn.Module) -> nn.Module:
    """``averaged`` with the live net's buffers: the weights are averaged, the statistics not."""
    with torch.no_grad():
        for b_avg, b in zip(averaged.buffers(), net.buffers(), strict=True):
            b_avg.copy_(b)
    return averaged
