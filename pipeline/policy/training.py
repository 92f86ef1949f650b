"""What `train-policy` does once its spec (:mod:`approach_rl.policy.stage`) says it is
stale: train each seed, test it, write the model, its curves and its test metrics."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from approach_rl import atomic, config, errors, stages
from approach_rl.console import info, warn
from approach_rl.paths import Paths
from approach_rl.policy import curves, scoring
from approach_rl.policy.collect import P1Collector, P2Collector
from approach_rl.policy.config import PolicyConfig, Which
from approach_rl.policy.net import action_names, load_policy, save_policy
from approach_rl.policy.stage import OTHER_P2, other_settings, reports_dir, spec
from approach_rl.policy.trainer import TrainResult, train_loop
from approach_rl.policy.world import World, load_world
from approach_rl.stats import mean_ci

if TYPE_CHECKING:
    from approach_rl.settings import Settings


def _navigator(which: str, nav: str, paths: Paths, sim_cfg: Any) -> Any:
    if which != "p2":
        return None
    if nav == "scripted":
        return "scripted"
    p1 = paths.policy_model("p1")
    if not p1.exists():
        raise errors.missing(p1, "train-policy p1")
    return load_policy(p1, action_names("p1", sim_cfg)).act


def _collector(which: str, pcfg: PolicyConfig, world: World, navigator: Any) -> Any:
    if which == "p1":
        return P1Collector(world.sim, pcfg)
    return P2Collector(world.sim, pcfg, navigator)


def _checkpoint(paths: Paths, which: str, seed: int) -> Path:
    return paths.models / "checkpoints" / f"{which}_seed{seed}.ckpt"


def _finished(model: Path, fingerprint: str) -> dict[str, Any] | None:
    """The test metrics of a seed whose model this same run (config and world: ``fingerprint``)
    already wrote, so ``--resume`` of a ``--seeds K`` run does not train it again; else None."""
    if not model.exists():
        return None
    try:
        meta = load_policy(model).meta
    except Exception:  # an unreadable or foreign file: train the seed again
        return None
    return meta.get("test") if meta.get("fingerprint") == fingerprint else None


def _train_one(which: str, stem: str, pcfg: PolicyConfig, world: World, navigator: Any,
               fingerprint: str, paths: Paths, resume: bool) -> TrainResult:
    n_actions = len(action_names(which, world.sim_config))
    return train_loop(_collector(which, pcfg, world, navigator), n_actions, pcfg,
                      which=which, fingerprint=f"{fingerprint}:{pcfg.seed}",
                      checkpoint_path=_checkpoint(paths, stem, pcfg.seed), resume=resume,
                      label=f"train {stem} seed {pcfg.seed}")


def train(settings: Settings, paths: Paths, *, which: Which, seeds: int = 1,
          resume: bool = False, stem: str | None = None) -> dict[str, Any]:
    """Train policy ``which`` (``p1`` or ``p2``), test it, write ``models/<which>.pt``.

    Returns the test metrics (the content of ``reports/policy/<which>_test.json``). With
    ``seeds > 1`` the model file keeps the first seed, and ``<which>_seeds.json`` the mean and
    95% confidence interval over all of them.
    """
    pcfg, nav = settings.policy.get(which), settings.policy.navigator
    world = load_world(paths, sim_cfg=settings.sim)
    if pcfg.episodes < pcfg.episodes_per_update:  # training runs whole updates
        warn(f"[policy.{which}] episodes = {pcfg.episodes:,} is less than one update "
             f"(episodes_per_update = {pcfg.episodes_per_update:,}): training "
             f"{pcfg.episodes_per_update:,} episodes; lower episodes_per_update to train fewer")
    st = spec(settings, paths, which=which, seeds=seeds, stem=stem)
    stem = stem or which
    handover = _navigator(which, nav, paths, settings.sim)
    # the world's files too: a checkpoint trained on another user model, prediction cache or
    # P1 must not be resumed as if it were this run
    fingerprint = config.config_hash({**st.config, "inputs": {
        str(p): stages.file_hash(p) for p in st.inputs if Path(p).exists()}})
    rep = reports_dir(paths)
    # the P1 whose hand-overs a P2 learns from, hashed once for every seed's model file
    nav_sha256 = atomic.sha256(paths.policy_model("p1")) if which == "p2" and nav == "p1" else None
    per_seed: list[dict[str, Any]] = []
    first: dict[str, Any] = {}
    for s in range(seeds):
        seed_cfg = dataclasses.replace(pcfg, seed=pcfg.seed + s)
        model = paths.policy_model(stem, None if s == 0 else seed_cfg.seed)
        done = _finished(model, f"{fingerprint}:{seed_cfg.seed}") if resume else None
        if done is not None:  # --resume after an interruption: this seed had finished
            per_seed.append(done)
            first = first or done
            info(f"train-policy {which}: seed {seed_cfg.seed} finished before the interruption, kept")
            continue
        result = _train_one(which, stem, seed_cfg, world, handover, fingerprint, paths, resume)
        metrics = scoring.score(which, result.net, seed_cfg, world, handover)
        metrics["training"] = {"episodes": result.episodes, "updates": result.updates,
                               "stopped_early": result.stopped_early, "seed": seed_cfg.seed,
                               "final_train_success_rate": result.curve[-1]["success_rate"],
                               # the paper's count: successes over every training episode
                               "success_rate": float(np.mean([r["success_rate"] for r in result.curve]))}
        meta = {"which": which, "actions": list(action_names(which, world.sim_config)), "fingerprint": f"{fingerprint}:{seed_cfg.seed}",
                "config": config.to_dict(seed_cfg),
                "sim_config": config.to_dict(world.sim_config),
                "navigator": nav if which == "p2" else None,
                # what export hands a robot: the ranges this policy was trained to stop in, and
                # the P1 whose hand-overs a P2 learned from (export checks the pair)
                "stopping_range_m": {a: [float(v) for v in m.stopping_range_m]
                                     for a, m in world.user_model.activities.items()},
                "navigator_sha256": nav_sha256,
                "test": metrics}
        save_policy(result.net, model, meta)
        per_seed.append(metrics)
        if s == 0:
            first = metrics
            curves.write_csv(result.curve, rep / f"{stem}_curves.csv")
            curves.write_png(result.curve, rep / f"{stem}_curves.png",
                             f"{which.upper()} REINFORCE ({world.sim_config.r2_form} r2), "
                             f"seed {seed_cfg.seed}" if which == "p2" else
                             f"P1 REINFORCE, seed {seed_cfg.seed}",
                             paper_success=scoring.paper_training_success(which))
            curves.write_tensorboard(result.curve, rep / "tensorboard" / f"{stem}_seed{seed_cfg.seed}")
        _checkpoint(paths, stem, seed_cfg.seed).unlink(missing_ok=True)
    atomic.write_json(rep / f"{stem}_test.json", first)
    info(scoring.headline(which, first, stage=f"train-policy {stem.replace('_', '-')}"))
    if seeds > 1:
        summary = seed_summary(per_seed)
        target = atomic.write_json(paths.policy_seeds(stem), summary)
        # the figures over seeds, not only seed 0's line above (README: "mean and 95% CI")
        info(f"{stem} over {seeds} seeds: " + "; ".join(
            f"{k} {v['mean']:.4g} [{v['ci95_low']:.4g}, {v['ci95_high']:.4g}]"
            for k, v in summary["metrics"].items()) + f" (95% t interval; {target})")
    return first


def train_other(settings: Settings, paths: Paths, *, resume: bool = False) -> dict[str, Any]:
    """``train-policy p2-other``: P2 under :func:`~approach_rl.policy.stage.other_reading`."""
    return train(other_settings(settings), paths, which="p2", stem=OTHER_P2, resume=resume)


def seed_summary(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and 95% t confidence interval of each headline metric over seeds."""
    keys = [k for k in ("success_rate", "mean_distance", "success_distance", "mean_reward",
                        "p2_share_best_constant_to_oracle", "p2_share_lookup_to_bayes") if all(isinstance(m.get(k), (int, float)) for m in per_seed)]
    out: dict[str, Any] = {"seeds": [m["training"]["seed"] for m in per_seed], "metrics": {}}
    for k in keys:
        x = np.array([m[k] for m in per_seed], dtype=float)
        mean, low, high = mean_ci(x, 0.95)
        out["metrics"][k] = {"mean": mean, "ci95_low": low, "ci95_high": high,
                             "values": x.tolist()}
    return out
