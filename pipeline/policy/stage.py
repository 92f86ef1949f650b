"""`train-policy p1|p2|p2-other` as the runner sees them: what each reads and writes. The
training itself is :mod:`approach_rl.policy.training`, imported only when a stage runs."""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from approach_rl import config, errors, stages
from approach_rl.paths import Paths
from approach_rl.policy.config import WHERE_IT_RUNS, Which
from approach_rl.sim.config import SimConfig

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings



def reports_dir(paths: Paths) -> Path:
    return paths.reports / "policy"


def outputs(which: str, paths: Paths, seeds: int = 1) -> list[Path]:
    """``which``: the policy's file stem (``p1``, ``p2``, ``p2_other``)."""
    rep = reports_dir(paths)
    out = [paths.policy_model(which), rep / f"{which}_test.json", rep / f"{which}_curves.csv",
           rep / f"{which}_curves.png"]
    if seeds > 1:
        out.append(paths.policy_seeds(which))
    return out


OTHER_P2 = "p2_other"
"""The file stem of P2 trained under the other ``r2_form`` (the report's Readings section)."""


def other_reading(sim: SimConfig) -> SimConfig:
    """``[sim]`` under the other reading of Eq. 6: the other ``r2_form``, with that form's
    default failure reward (a value set for one form can be invalid under the other)."""
    other = "literal" if sim.r2_form == "product" else "product"
    return dataclasses.replace(sim, r2_form=other, p2_failure_reward=None)


def other_settings(settings: Settings) -> Settings:
    return dataclasses.replace(settings, sim=other_reading(settings.sim))


def other_reading_stage(*, resume: bool = False) -> stages.Stage:
    """``train-policy p2-other``: P2 exactly as ``train-policy p2`` trains it, under
    :func:`other_reading`, written as ``models/p2_other.pt``; cached like any stage, and
    ``resume`` continues it from its checkpoint as for P2."""
    return stages.Stage(
        "train-policy p2-other",
        lambda settings, paths: spec(other_settings(settings), paths, which="p2", stem=OTHER_P2),
        stages.deferred("approach_rl.policy.training", "train_other", resume=resume))


P2_ONLY_SIM_FIELDS: tuple[str, ...] = ("last_steps_m", "r2_form", "p2_failure_reward",
                                       "navigator_max_attempts")
"""``[sim]`` fields P1 provably does not read: only the last step (``sim.last_step``, the
LastStep env and the oracle) uses them; the approach kernel (``sim.core``) and P1's test do not.
They stay out of P1's stage hash, so changing them re-trains P2 only."""


def sim_hash_config(sim_cfg: Any, which: str) -> dict[str, Any]:
    """The part of the ``[sim]`` config that ``which``'s stage depends on."""
    return sim_hash_config_of(config.to_dict(sim_cfg), which)


def sim_hash_config_of(conf: dict[str, Any], which: str) -> dict[str, Any]:
    """:func:`sim_hash_config` of a ``[sim]`` table already as a dict (a model file's)."""
    return {k: v for k, v in conf.items() if k not in P2_ONLY_SIM_FIELDS} if which == "p1" else dict(conf)


def spec(settings: Settings, paths: Paths, *, which: Which, seeds: int = 1,
         stem: str | None = None) -> stages.StageSpec:
    """What ``train-policy <which>`` depends on and writes (the sim config is part of it);
    ``stem``: its files' name when not ``which``."""
    first = settings.policy.get(which).seed
    if seeds > 1 and first + seeds - 1 > config.WORLD_SEED_MAX:
        # checked here, before the first seed trains and replaces models/<which>.pt
        raise config.bad(f"policy.{which}.seed", first, f"at most {config.WORLD_SEED_MAX - seeds + 1} with --seeds "
                         f"{seeds} (seeds {first} .. {first + seeds - 1}; the largest is {config.WORLD_SEED_MAX})")
    policy_conf = {k: v for k, v in config.to_dict(settings.policy.get(which)).items() if k not in WHERE_IT_RUNS}
    conf: dict[str, Any] = {"policy": policy_conf,
                            "sim": sim_hash_config(settings.sim, which), "seeds": seeds}
    inputs = [paths.user_model] + ([paths.ar_predictions] if paths.ar_predictions.exists() else [])
    if which == "p2":
        conf["navigator"] = nav = settings.policy.navigator
        if nav == "p1":
            inputs.append(paths.policy_model("p1"))
    return stages.StageSpec(config=conf, inputs=inputs, outputs=outputs(stem or which, paths, seeds),
                            shown_as={"policy": f"policy.{which}", "navigator": "policy.navigator"})


def train_stage(which: str, *, seeds: int = 1, resume: bool = False) -> stages.Stage:
    """``train-policy <which>``: ``seeds > 1`` trains seeds ``seed .. seed + K - 1``;
    ``resume`` continues an interrupted run from its checkpoints."""
    if which not in ("p1", "p2"):
        raise errors.ConfigError(f"policy: expected p1 or p2, got {which!r}")
    if seeds < 1:
        raise errors.ConfigError(f"--seeds: expected at least 1, got {seeds}")
    return stages.Stage(f"train-policy {which}", partial(spec, which=which, seeds=seeds),
                        stages.deferred("approach_rl.policy.training", "train", which=which,
                                        seeds=seeds, resume=resume))
