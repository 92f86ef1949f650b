"""The `evaluate` stage as the runner sees it: what it reads and writes. Playing the test
episodes and writing the report is :mod:`approach_rl.evaluate.run`, imported when it runs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import approach_rl.config as configlib  # not `config`: that name is our submodule
from approach_rl import errors, policy, stages
from approach_rl.console import warn
from approach_rl.evaluate.seeds import policy_pairs
from approach_rl.paths import Paths

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings
    from approach_rl.sim.config import SimConfig


TABLES: tuple[str, ...] = ("table3", "table4", "fig4", "proxemics", "end_reasons")
"""Tables written to reports/tables/<name>.csv and .json."""


def tables_dir(paths: Paths) -> Path:
    return paths.reports / "tables"


def figures_dir(paths: Paths) -> Path:
    return paths.reports / "figures"


def report_md(paths: Paths) -> Path:
    return paths.reports / "report.md"


def headline_json(paths: Paths) -> Path:
    return tables_dir(paths) / "headline.json"


def episodes_csv(paths: Paths) -> Path:
    return tables_dir(paths) / "episodes.csv"


def check_policies(paths: Paths, sim_cfg: SimConfig | None = None, *, other: bool = True) -> None:
    """The policy files evaluate plays exist, or one line saying what to run: P1 and P2 first
    (the CLI checks them before it trains the other reading's P2), then that P2. With
    ``sim_cfg``, P1 and P2 must also be policies for its actions (else the same line), and a
    warning names the ``[sim]`` settings that changed since they were trained: evaluating a
    policy in another world is allowed (a robustness test) but must not pass unnoticed."""
    from approach_rl.policy.net import action_names, load_policy  # torch: when evaluate runs

    for which in ("p1", "p2"):
        path = paths.policy_model(which)
        if not path.exists():
            raise errors.MissingArtifactError(
                f"{path} not found: evaluate needs a trained P1 and P2; run "
                f"`approach-rl run` for every stage, `approach-rl train-policy {which}` for this one, or "
                "`approach-rl status` to see what is missing")
        if sim_cfg is None:
            continue
        trained = load_policy(path, action_names(which, sim_cfg)).meta.get("sim_config")
        now = policy.sim_hash_config(sim_cfg, which)
        if isinstance(trained, dict) and (changed := stages.config_changes(
                policy.sim_hash_config_of(trained, which), now)):
            warn(f"{path} was trained in another world ([sim] {changed}): evaluating it in this one; "
                 f"run `approach-rl train-policy {which}` (or `approach-rl run`) to retrain it")
    if other and not paths.policy_model(policy.OTHER_P2).exists():
        raise errors.missing(paths.policy_model(policy.OTHER_P2), "train-policy p2-other")


def outputs(paths: Paths) -> list[Path]:
    """The files the lock tracks (figures are rebuilt with them but not hashed)."""
    out = [report_md(paths), episodes_csv(paths), headline_json(paths)]
    return out + [tables_dir(paths) / f"{t}.csv" for t in TABLES]


def spec(settings: Settings, paths: Paths) -> stages.StageSpec:
    """Inputs: both policies, the user model, the prediction cache when there is one; the
    ``[sim]`` table is part of the config (a changed world re-runs the evaluation)."""
    pairs = policy_pairs(paths, all_seeds=settings.evaluate.all_seeds)
    inputs = [p for _, p1, p2 in pairs for p in (p1, p2)] + [paths.user_model,
                                                               paths.policy_model(policy.OTHER_P2)]
    if paths.ar_predictions.exists():
        inputs.append(paths.ar_predictions)
    conf = {"evaluate": configlib.to_dict(settings.evaluate),
            "sim": configlib.to_dict(settings.sim)}
    return stages.StageSpec(config=conf, inputs=inputs, outputs=outputs(paths))


STAGE = stages.Stage("evaluate", spec, stages.deferred("approach_rl.evaluate.run"))
