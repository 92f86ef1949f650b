"""``approach-rl ingest``: raw recordings -> windowed datasets."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import ingest, runner, settings
from approach_rl.ingest.config import IngestConfig

from ._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ForceOpt,
    ProcessedDir,
    RawDir,
    default,
    friendly_errors,
    make_paths,
)

COMMAND_KWARGS = {
    "epilog": "Inputs: RAW/manifest.csv and the recordings it names (docs/data.md). "
    "Outputs: PROCESSED/wearable.h5, PROCESSED/camera.h5."
}


@friendly_errors
def command(
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    wearable_stride: Annotated[
        int | None,
        typer.Option("--wearable-stride", help="Samples (32 Hz) between wearable windows."
                     + default("ingest", IngestConfig(), "wearable_stride_samples"), show_default=False),
    ] = None,
    camera_stride: Annotated[
        int | None,
        typer.Option("--camera-stride", help="Frames between camera windows."
                     + default("ingest", IngestConfig(), "camera_stride_frames"), show_default=False),
    ] = None,
    bad_frame: Annotated[
        str | None,
        typer.Option("--bad-frame", help="An invalid pose frame (OpenPose or COCO-17 JSON): error or skip."
                     + default("ingest", IngestConfig(), "bad_frame"), show_default=False),
    ] = None,
    allow_outside_raw: Annotated[
        bool, typer.Option("--allow-outside-raw", help="Read manifest recordings that resolve outside the raw folder.")
    ] = False,
    config_file: ConfigOpt = None,
    force: ForceOpt = False,
) -> None:
    """Cut every manifest segment into fixed windows: accelerometers (E4 ACC.csv, or a generic
    CSV with the manifest's `format` = csv) into 1024 x (x, y, z) g at 32 Hz, poses (OpenPose
    JSON, or COCO-17 JSON from MMPose, YOLO-pose or COCO files with `format` = coco17) into 100
    frames x 18 COCO joints x (x, y), neck-centred and torso-scaled. The manifest's columns and
    formats: docs/data.md. Cached: unchanged inputs and config do nothing.

    Example: `approach-rl ingest --raw-dir data/raw --camera-stride 10`
    """
    cfg = settings.load(config_file, ingest={"wearable_stride_samples": wearable_stride,
                                             "camera_stride_frames": camera_stride,
                                             "bad_frame": bad_frame,
                                             "allow_outside_raw": allow_outside_raw or None})
    runner.run_stage(ingest.STAGE, cfg, paths=make_paths(raw_dir=raw_dir, processed_dir=processed_dir),
                     force=force)
