"""`approach-rl evaluate`: test P1 and P2 on fresh episodes; Tables 3-4, Fig. 4, proxemics and
the report, each beside the paper's published numbers (docs/evaluation.md).

Python API::

    from approach_rl import evaluate
    rep = evaluate.run()                      # cached like every stage
    evaluate.tables.table3(episodes_frame)    # any per-episode table (evaluate.schema)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import approach_rl.config as configlib  # not `config`: that name is our submodule
import pandas as pd
from approach_rl import errors, stages
from approach_rl.console import info
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.report import (
    TABLES,
    Report,
    episodes_csv,
    figures_dir,
    headline_json,
    report_md,
    tables_dir,
    write_report,
)
from approach_rl.paths import Paths


def _sim_config(config_file: str | Path | None) -> Any:
    from approach_rl.sim.config import SimConfig

    return configlib.load(SimConfig, "sim", config_file)


def outputs(paths: Paths) -> list[Path]:
    """The files the lock tracks (figures are rebuilt with them but not hashed)."""
    out = [report_md(paths), episodes_csv(paths), headline_json(paths)]
    return out + [tables_dir(paths) / f"{t}.csv" for t in TABLES]


def spec(cfg: EvaluateConfig | None = None, paths: Paths = Paths(), *,
         config_file: str | Path | None = None) -> stages.StageSpec:
    """Inputs: both policies, the user model, the prediction cache when there is one; the
    ``[sim]`` table is part of the config (a changed world re-runs the evaluation)."""
    cfg = cfg or configlib.load(EvaluateConfig, "evaluate", config_file)
    from approach_rl.evaluate.seeds import policy_pairs

    pairs = policy_pairs(paths, all_seeds=cfg.all_seeds)
    inputs = [p for _, p1, p2 in pairs for p in (p1, p2)] + [paths.user_model]
    if paths.ar_predictions.exists():
        inputs.append(paths.ar_predictions)
    conf = {"evaluate": configlib.to_dict(cfg), "sim": configlib.to_dict(_sim_config(config_file))}
    return stages.StageSpec("evaluate", config=conf, inputs=inputs, outputs=outputs(paths))


def run(cfg: EvaluateConfig | None = None, *, paths: Paths = Paths(), force: bool = False,
        config_file: str | Path | None = None, **overrides: Any) -> Report:
    """Play ``cfg.episodes`` test episodes and write reports/ (skipped when up to date).

    ``overrides`` (e.g. ``episodes=1000``) replace fields of the config.
    """
    cfg = cfg or configlib.load(EvaluateConfig, "evaluate", config_file)
    cfg = configlib.override(cfg, "evaluate", **overrides)
    st = spec(cfg, paths, config_file=config_file)
    if stages.up_to_date(st, paths, force=force):
        return Report(headline=json.loads(headline_json(paths).read_text(encoding="utf-8")),
                      files=list(st.outputs))
    for which in ("p1", "p2"):
        if not paths.policy_model(which).exists():
            raise errors.missing(paths.policy_model(which), f"train-policy {which}")
    from approach_rl.evaluate import figures, rollout
    from approach_rl.evaluate.seeds import policy_pairs
    from approach_rl.policy.net import load_policy
    from approach_rl.policy.world import load_world

    world = load_world(paths, config_file=config_file, sim_cfg=_sim_config(config_file))
    pairs = policy_pairs(paths, all_seeds=cfg.all_seeds)
    info(f"evaluate: {cfg.episodes:,} test episodes (seed {cfg.seed})"
         + (f" for each of {len(pairs)} policy seeds" if len(pairs) > 1 else ""))
    runs = []
    for seed, p1_path, p2_path in pairs:
        one = rollout.play(cfg, world=world, p1=load_policy(p1_path), p2=load_policy(p2_path))
        one.episodes["seed"] = seed
        runs.append(one)
    # every seed plays the same test episodes, so the spread over seeds is training variance
    played = rollout.Rollout(pd.concat([r.episodes for r in runs], ignore_index=True),
                             runs[0].examples)
    traj = None
    if "trajectories" in cfg.figures and played.examples:
        traj = figures.plot_trajectories(played.examples, sim_cfg=world.sim_config,
                                         user_model=world.user_model,
                                         target=figures_dir(paths) / "trajectories.png")
    ranges = {a: tuple(m.stopping_range_m) for a, m in world.user_model.activities.items()}
    rep = write_report(played.episodes, cfg=cfg, paths=paths, trajectory_figure=traj,
                       ranges_m=ranges)
    stages.record(st, paths)
    h = rep.headline
    info(f"evaluate: P1 success {h['p1_success_rate_pct']:.1f}% (paper 82.11), P1+P2 "
         f"{h['p1p2_success_rate_pct']:.1f}% (paper 82.46); report in {report_md(paths)}")
    return rep


__all__ = ["EvaluateConfig", "Report", "run", "spec", "write_report"]
