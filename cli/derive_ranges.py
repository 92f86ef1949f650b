"""``approach-rl derive-ranges``: disengagement scores -> the user model."""

from __future__ import annotations

from approach_rl import runner, settings
from approach_rl.sim import derive

from ._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ForceOpt,
    ProcessedDir,
    RawDir,
    friendly_errors,
    make_paths,
)

COMMAND_KWARGS = {
    "epilog": "Input: RAW/disengagement.csv (participant,activity,distance_m,disengagement; "
    "optional). Output: PROCESSED/user_model.json. Edit the user model in the [sim.user_model] "
    "table of approach-rl.toml (docs/simulation.md)."
}


@friendly_errors
def command(
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    config_file: ConfigOpt = None,
    force: ForceOpt = False,
) -> None:
    """Scale each video's Affectiva disengagement (0-100) to [0, 1] and keep the min-max range
    per activity at the near (1.5 m) and far (2.5 m) recording distance; thresholds and
    stopping ranges come from the paper (Tables 1-2) and any [sim.user_model] edit. Without
    disengagement.csv, writes the paper's published tables. Cached.

    Example: `approach-rl derive-ranges --raw-dir data/raw`
    """
    runner.run_stage(derive.STAGE, settings.load(config_file),
                     paths=make_paths(raw_dir=raw_dir, processed_dir=processed_dir), force=force)
