"""`approach-rl evaluate`: test the trained policies and write reports/ beside the paper."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import evaluate, policy, runner, settings
from approach_rl.cli._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ForceOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    friendly_errors,
    make_paths,
    seed_option,
)
from approach_rl.evaluate import stage as evaluate_stage
from approach_rl.evaluate.config import EvaluateConfig

_SEED = seed_option("evaluate", EvaluateConfig(), "the test episodes")

COMMAND_KWARGS = {
    "epilog": "Writes reports/report.md (+ .html), reports/tables/*.csv|json, reports/figures/."
}


@friendly_errors
def command(
    episodes: Annotated[
        int | None,
        typer.Option("--episodes", "-n", help="Test episodes (default 9,000 as in the paper).",
                     show_default=False),
    ] = None,
    seed: _SEED = None,
    confidence_level: Annotated[
        float | None,
        typer.Option("--confidence-level", help="Level of every interval (default 0.95).",
                     show_default=False),
    ] = None,
    config: ConfigOpt = None,
    force: ForceOpt = False,
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    models_dir: ModelsDir = DEFAULT_PATHS.models,
    reports_dir: ReportsDir = DEFAULT_PATHS.reports,
) -> None:
    """Play test episodes with P1 then P2 (and every baseline last step) and write Tables 3
    and 4, Fig. 4, proxemics and end reasons beside the paper's numbers, with confidence
    intervals. Trains P2 under the other reading of Eq. 6 first when it is not yet cached
    (`train-policy p2-other`), for the report's Readings section.

    Example: `approach-rl evaluate --episodes 2000`, then open reports/report.md.
    """
    cfg = settings.load(config, evaluate={"episodes": episodes, "seed": seed,
                                          "confidence_level": confidence_level})
    paths = make_paths(raw_dir, processed_dir, models_dir, reports_dir)
    # before training the other reading's P2 (seconds to minutes) for a run that cannot finish
    evaluate_stage.check_policies(paths, cfg.sim, other=False)
    # the report shows P2 under both readings of Eq. 6: the other one is trained (once, cached)
    runner.run_stage(policy.other_reading_stage(), cfg, paths=paths)
    runner.run_stage(evaluate.STAGE, cfg, paths=paths, force=force)
