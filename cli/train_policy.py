"""`approach-rl train-policy`: train P1 (navigation) or P2 (last step) with REINFORCE."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import policy, runner, settings
from approach_rl.cli._common import (
    ConfigOpt,
    ForceOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    default,
    friendly_errors,
    make_paths,
)
from approach_rl.errors import ConfigError
from approach_rl.paths import Paths
from approach_rl.policy.config import PoliciesConfig

_D = Paths()
_POLICY = PoliciesConfig()

_SEED = Annotated[int | None, typer.Option(
    "--seed", show_default=False,
    help=f"Seed of the weights, exploration and training worlds. Overrides [policy.p1] or [policy.p2] "
         f"seed (default {_POLICY.p1.seed} and {_POLICY.p2.seed}).")]

COMMAND_KWARGS = {
    "epilog": (
        "Writes models/NAME.pt, reports/policy/NAME_test.json and training curves "
        "(NAME_curves.csv/png), NAME being p1, p2 or p2_other, under --models-dir and "
        "--reports-dir. Settings: [policy.p1] / [policy.p2] in approach-rl.toml "
        "(docs/policy.md)."
    )
}


@friendly_errors
def command(
    which: Annotated[str, typer.Argument(help="p1 (navigation), p2 (last step), or p2-other "
                                         "(P2 under the other r2_form, for the report).")],
    navigator: Annotated[
        str | None,
        typer.Option("--navigator", help="Who hands over to P2: p1 (models/p1.pt) or scripted." + default("policy", _POLICY, "navigator"),
                     show_default=False),
    ] = None,
    episodes: Annotated[
        int | None, typer.Option("--episodes", help="Training episodes: [policy.p1] or [policy.p2] episodes (P1 default " + str(_POLICY.p1.episodes) + ", P2 " + str(_POLICY.p2.episodes) + ").",
                                    show_default=False)
    ] = None,
    episodes_per_update: Annotated[
        int | None, typer.Option("--episodes-per-update",
                                    help="Episodes per gradient step = vector env width (P1 default " + str(_POLICY.p1.episodes_per_update) + ", P2 " + str(_POLICY.p2.episodes_per_update) + ").",
                                    show_default=False)
    ] = None,
    test_episodes: Annotated[
        int | None, typer.Option("--test-episodes", help="Greedy test episodes (default " + str(_POLICY.p1.test_episodes) + ").",
                                    show_default=False)
    ] = None,
    seeds: Annotated[int, typer.Option("--seeds", help="Train K independent seeds; report mean "
                                       "and 95% CI.")] = 1,
    resume: Annotated[bool, typer.Option("--resume", help="Continue an interrupted run from "
                                         "its last checkpoint.")] = False,
    seed: _SEED = None,
    config: ConfigOpt = None,
    raw_dir: RawDir = _D.raw,
    processed_dir: ProcessedDir = _D.processed,
    models_dir: ModelsDir = _D.models,
    reports_dir: ReportsDir = _D.reports,
    force: ForceOpt = False,
) -> None:
    """Train a policy with REINFORCE on the vectorized simulation, then test it greedily.

    Example: `approach-rl train-policy p1`, then `approach-rl train-policy p2`
    (or `approach-rl train-policy p2 --navigator scripted`).
    """
    if which not in ("p1", "p2", "p2-other"):
        raise ConfigError(f"train-policy: expected p1, p2 or p2-other, got {which!r}")
    other = which == "p2-other"
    if other and seeds != 1:
        raise ConfigError("train-policy p2-other: --seeds applies to p1 and p2 only")
    stage = policy.other_reading_stage(resume=resume) if other else policy.train_stage(which, seeds=seeds,
                                                                          resume=resume)
    which = "p2" if other else which
    cfg = settings.load(config, policy={"navigator": navigator, which: {
        "seed": seed, "episodes": episodes, "episodes_per_update": episodes_per_update,
        "test_episodes": test_episodes}})
    runner.run_stage(stage, cfg, paths=make_paths(raw_dir, processed_dir, models_dir, reports_dir),
                     force=force)
