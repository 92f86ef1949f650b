"""``approach-rl synth``: write the demo raw dataset."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from approach_rl import runner, settings, synth
from approach_rl.synth.config import SynthConfig

from ._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ForceOpt,
    ProcessedDir,
    default,
    friendly_errors,
    make_paths,
    seed_option,
)

_SEED = seed_option("synth", SynthConfig(), "the generated participants and recordings")

COMMAND_KWARGS = {
    "epilog": "Writes OUT/manifest.csv, OUT/disengagement.csv, OUT/wearable/P01/ACC.csv, ... and "
    "OUT/camera/P01/PC 2.5m/P01 PC 2.5m_000000000000_keypoints.json, ... (docs/data.md)."
}


@friendly_errors
def command(
    out: Annotated[Path, typer.Option("--out", "-o", help="Raw folder to write (the later stages' --raw-dir).")] = DEFAULT_PATHS.raw,
    participants: Annotated[
        int | None, typer.Option("--participants", help="Participants." + default("synth", SynthConfig(), "participants"), show_default=False)
    ] = None,
    minutes: Annotated[
        float | None,
        typer.Option("--minutes", help="Wearable minutes per activity per participant."
                     + default("synth", SynthConfig(), "minutes"), show_default=False),
    ] = None,
    seed: _SEED = None,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    config_file: ConfigOpt = None,
    force: ForceOpt = False,
) -> None:
    """Generate a demo dataset in the real file formats: one E4 ACC.csv session per participant
    covering the six activities, two OpenPose BODY_25 clips (2.5 m and 1.5 m) per activity,
    a manifest cutting them into labelled segments, and disengagement scores (0-100) per video.
    Deterministic for a seed.

    Example: `approach-rl synth --participants 4 --minutes 2 --seed 1`
    """
    cfg = settings.load(config_file, synth={"participants": participants, "minutes": minutes, "seed": seed})
    runner.run_stage(synth.STAGE, cfg, paths=make_paths(raw_dir=out, processed_dir=processed_dir),
                     force=force)
