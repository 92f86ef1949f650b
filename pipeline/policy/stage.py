"""The train-policy stage: train P1 or P2, test it, write the model, curves and test metrics."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from approach_rl import atomic, config, errors, stages
from approach_rl.console import info
from approach_rl.evaluate.stats import mean_ci
from approach_rl.paths import Paths
from approach_rl.policy import curves, scoring
from approach_rl.policy.collect import P1Collector, P2Collector
from approach_rl.policy.config import PoliciesConfig, PolicyConfig, Which
from approach_rl.policy.net import PolicyNet, action_names, load_policy, save_policy
from approach_rl.policy.trainer import TrainResult, train_loop
from approach_rl.policy.world import World, load_world
from approach_rl.sim import core


def reports_dir(paths: Paths) -> Path:
    return paths.reports / "policy"


def outputs(which: str, paths: Paths, seeds: int = 1) -> list[Path]:
    rep = reports_dir(paths)
    out = [paths.policy_model(which), rep / f"{which}_test.json", rep / f"{which}_curves.csv",
           rep / f"{which}_curves.png"]
    if seeds > 1:
        out.append(rep / f"{which}_seeds.json")
    return out


def resolve(which: Which, cfg: PolicyConfig | PoliciesConfig | None,
            config_file: str | Path | None, navigator: str | None,
            **overrides: Any) -> tuple[PolicyConfig, str]:
    """The policy's config (defaults <- TOML <- ``cfg`` <- ``overrides``) and the navigator
    handing over to P2 (``p1`` or ``scripted``)."""
    if which not in ("p1", "p2"):
        raise errors.ConfigError(f"policy: expected p1 or p2, got {which!r}")
    whole = cfg if isinstance(cfg, PoliciesConfig) else None
    if whole is None:
        whole = config.load(PoliciesConfig, "policy", config_file)
    pcfg = cfg if isinstance(cfg, PolicyConfig) else whole.get(which)
    pcfg = config.override(pcfg, f"policy.{which}", **overrides)
    nav = navigator or whole.navigator
    if nav not in ("p1", "scripted"):
        raise errors.ConfigError(f"--navigator: expected p1 or scripted, got {nav!r}")
    return pcfg, nav


P2_ONLY_SIM_FIELDS: tuple[str, ...] = ("last_steps_m", "r2_form", "p2_failure_reward",
                                       "navigator_max_attempts")
"""``[sim]`` fields P1 provably does not read: only the last step (``sim.last_step``, the
LastStep env and the oracle) uses them; the approach kernel (``sim.core``) and P1's test do not.
They stay out of P1's stage hash, so changing them re-trains P2 only."""


def sim_hash_config(sim_cfg: Any, which: str) -> dict[str, Any]:
    """The part of the ``[sim]`` config that ``which``'s stage depends on."""
    conf = config.to_dict(sim_cfg)
    if which == "p1":
        conf = {k: v for k, v in conf.items() if k not in P2_ONLY_SIM_FIELDS}
    return conf


def spec(cfg: PolicyConfig | PoliciesConfig | None = None, paths: Paths = Paths(), *,
         which: Which = "p1", config_file: str | Path | None = None,
         navigator: str | None = None, seeds: int = 1, sim_cfg: Any = None) -> stages.StageSpec:
    """What ``train-policy <which>`` depends on and writes (the sim config is part of it)."""
    from approach_rl.policy.world import sim_config

    pcfg, nav = resolve(which, cfg, config_file, navigator)
    conf: dict[str, Any] = {"policy": config.to_dict(pcfg),
                            "sim": sim_hash_config(sim_config(config_file, sim_cfg), which),
                            "seeds": seeds}
    inputs = [paths.user_model] + ([paths.ar_predictions] if paths.ar_predictions.exists() else [])
    if which == "p2":
        conf["navigator"] = nav
        if nav == "p1":
            inputs.append(paths.policy_model("p1"))
    return stages.StageSpec(f"train-policy {which}", config=conf, inputs=inputs,
                            outputs=outputs(which, paths, seeds))


def _navigator(which: str, nav: str, paths: Paths) -> Any:
    if which != "p2":
        return None
    if nav == "scripted":
        return "scripted"
    p1 = paths.policy_model("p1")
    if not p1.exists():
        raise errors.missing(p1, "train-policy p1")
    return load_policy(p1).act


def _collector(which: str, pcfg: PolicyConfig, world: World, navigator: Any) -> Any:
    w = core.World.build(world.sim_config, world.user_model, world.predictions)
    if which == "p1":
        return P1Collector(w, pcfg)
    return P2Collector(w, pcfg, navigator)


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


def _train_one(which: str, pcfg: PolicyConfig, world: World, navigator: Any, fingerprint: str,
               paths: Paths, resume: bool) -> TrainResult:
    n_actions = len(action_names(which, world.sim_config))
    return train_loop(_collector(which, pcfg, world, navigator), n_actions, pcfg,
                      which=which, fingerprint=f"{fingerprint}:{pcfg.seed}",
                      checkpoint_path=_checkpoint(paths, which, pcfg.seed), resume=resume,
                      label=f"train {which} seed {pcfg.seed}")


def train(which: Which, cfg: PolicyConfig | PoliciesConfig | None = None, *,
          paths: Paths = Paths(), force: bool = False, config_file: str | Path | None = None,
          navigator: str | None = None, resume: bool = False, seeds: int = 1,
          sim_cfg: Any = None, **overrides: Any) -> dict[str, Any]:
    """Train policy ``which`` (``p1`` or ``p2``), test it, write ``models/<which>.pt``.

    Returns the test metrics (the content of ``reports/policy/<which>_test.json``). ``seeds > 1``
    trains seeds ``seed .. seed + K - 1``; the model file keeps the first, and
    ``<which>_seeds.json`` the mean and 95% confidence interval over all of them.
    ``overrides`` (e.g. ``episodes=4096``) replace fields of the policy's config.
    """
    pcfg, nav = resolve(which, cfg, config_file, navigator, **overrides)
    if seeds < 1:
        raise errors.ConfigError(f"--seeds: expected at least 1, got {seeds}")
    world = load_world(paths, config_file=config_file, sim_cfg=sim_cfg)
    st = spec(pcfg, paths, which=which, config_file=config_file, navigator=nav, seeds=seeds,
              sim_cfg=world.sim_config)
    test_json = reports_dir(paths) / f"{which}_test.json"
    if stages.up_to_date(st, paths, force=force):
        import json

        return json.loads(test_json.read_text(encoding="utf-8"))
    handover = _navigator(which, nav, paths)
    # the world's files too: a checkpoint trained on another user model, prediction cache or
    # P1 must not be resumed as if it were this run
    fingerprint = config.config_hash({**st.config, "inputs": {
        str(p): stages.file_hash(p) for p in st.inputs if Path(p).exists()}})
    rep = reports_dir(paths)
    per_seed: list[dict[str, Any]] = []
    first: dict[str, Any] = {}
    for s in range(seeds):
        seed_cfg = dataclasses.replace(pcfg, seed=pcfg.seed + s)
        model = paths.policy_model(which) if s == 0 else paths.models / f"{which}_seed{seed_cfg.seed}.pt"
        done = _finished(model, f"{fingerprint}:{seed_cfg.seed}") if resume else None
        if done is not None:  # --resume after an interruption: this seed had finished
            per_seed.append(done)
            first = first or done
            info(f"train-policy {which}: seed {seed_cfg.seed} finished before the interruption, kept")
            continue
        result = _train_one(which, seed_cfg, world, handover, fingerprint, paths, resume)
        metrics = scoring.score(which, result.net, seed_cfg, world, handover)
        metrics["training"] = {"episodes": result.episodes, "updates": result.updates,
                               "stopped_early": result.stopped_early, "seed": seed_cfg.seed,
                               "final_train_success_rate": result.curve[-1]["success_rate"]}
        meta = {"which": which, "actions": list(action_names(which, world.sim_config)), "fingerprint": f"{fingerprint}:{seed_cfg.seed}",
                "config": config.to_dict(seed_cfg),
                "sim_config": config.to_dict(world.sim_config),
                "navigator": nav if which == "p2" else None, "test": metrics}
        save_policy(result.net, model, meta)
        per_seed.append(metrics)
        if s == 0:
            first = metrics
            curves.write_csv(result.curve, rep / f"{which}_curves.csv")
            curves.write_png(result.curve, rep / f"{which}_curves.png",
                             f"{which.upper()} REINFORCE, seed {seed_cfg.seed}")
            curves.write_tensorboard(result.curve, rep / "tensorboard" / f"{which}_seed{seed_cfg.seed}")
        _checkpoint(paths, which, seed_cfg.seed).unlink(missing_ok=True)
    atomic.write_json(test_json, first)
    if seeds > 1:
        atomic.write_json(rep / f"{which}_seeds.json", seed_summary(per_seed))
    stages.record(st, paths)
    info(scoring.headline(which, first))
    return first


def seed_summary(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and 95% t confidence interval of each headline metric over seeds."""
    keys = [k for k in ("success_rate", "mean_distance", "success_distance", "mean_reward",
                        "gap_closed") if all(isinstance(m.get(k), (int, float)) for m in per_seed)]
    out: dict[str, Any] = {"seeds": [m["training"]["seed"] for m in per_seed], "metrics": {}}
    for k in keys:
        x = np.array([m[k] for m in per_seed], dtype=float)
        mean, low, high = mean_ci(x, 0.95)
        out["metrics"][k] = {"mean": mean, "ci95_low": low, "ci95_high": high,
                             "values": x.tolist()}
    return out


def run(cfg: PoliciesConfig | None = None, *, paths: Paths = Paths(), force: bool = False,
        config_file: str | Path | None = None, which: tuple[Which, ...] = ("p1", "p2"),
        sim_cfg: Any = None) -> dict[str, dict[str, Any]]:
    """Train (or skip, when up to date) P1 then P2, as ``approach-rl run`` does."""
    cfg = cfg or config.load(PoliciesConfig, "policy", config_file)
    return {w: train(w, cfg, paths=paths, force=force, config_file=config_file,
                     sim_cfg=sim_cfg) for w in which}


__all__ = ["PolicyNet", "run", "spec", "train"]
