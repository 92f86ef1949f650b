"""`approach-rl train-ar`: cross-validated LSTM activity recognizers and the prediction cache."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import ar, runner, settings
from approach_rl.ar.config import ArConfig
from approach_rl.cli._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    DeviceOpt,
    ForceOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    default,
    friendly_errors,
    make_paths,
    seed_option,
)

_AR = ArConfig()

_SEED = seed_option("ar", _AR, "the folds, weights and augmentation")

COMMAND_KWARGS = {
    "epilog": "Inputs: data/processed/{wearable,camera}.h5 (from `approach-rl ingest`). Outputs: "
    "models/ar_{wearable,camera}.pt, data/processed/ar_predictions.h5, reports/ar/. "
    "Every [ar] setting: docs/activity_recognition.md."
}


@friendly_errors
def command(
    epochs: Annotated[int | None, typer.Option("--epochs", help="Most epochs per fit (early stopping ends sooner)." + default("ar", _AR, "epochs_max"), show_default=False)] = None,
    patience: Annotated[int | None, typer.Option("--patience", help="Early-stopping patience in epochs." + default("ar", _AR, "patience_epochs"), show_default=False)] = None,
    folds: Annotated[int | None, typer.Option("--folds", help="Cross-validation folds." + default("ar", _AR, "folds"), show_default=False)] = None,
    batch_size: Annotated[int | None, typer.Option("--batch-size", help="Windows per RMSprop step." + default("ar", _AR, "batch_size"), show_default=False)] = None,
    wearable_steps: Annotated[int | None, typer.Option("--wearable-steps", help="Time steps the 1024 E4 samples are read as (a divisor of 1024)." + default("ar", _AR, "wearable_steps"), show_default=False)] = None,
    camera_steps: Annotated[int | None, typer.Option("--camera-steps", help="Time steps the 100 frames are read as (a divisor of 100)." + default("ar", _AR, "camera_steps"), show_default=False)] = None,
    grid: Annotated[bool | None, typer.Option("--grid/--no-grid", help="Also run the paper's units grid search (long).", show_default=False)] = None,
    executor: Annotated[str | None, typer.Option("--executor", help="Where the grid's (pair, fold) fits run: local (worker processes), ray, or inline." + default("ar", _AR, "grid_executor"), show_default=False)] = None,
    workers: Annotated[int | None, typer.Option("--workers", help="Local grid fits at once (default: one per core).", show_default=False)] = None,
    address: Annotated[str | None, typer.Option("--address", help="Ray: auto or HOST:PORT joins a cluster; none starts a local one.", show_default=False)] = None,
    seed: _SEED = None,
    device: DeviceOpt = None,
    config_file: ConfigOpt = None,
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    models_dir: ModelsDir = DEFAULT_PATHS.models,
    reports_dir: ReportsDir = DEFAULT_PATHS.reports,
    force: ForceOpt = False,
) -> None:
    """Train the wearable and camera activity recognizers with 5-fold cross-validation
    (random and participant-grouped folds), cache every window's out-of-fold probabilities for
    the simulation, and save a final fit of each. The paper's LSTM by default; `[ar] model =
    "cnn"` or `"gb"` (window features and boosted trees) in approach-rl.toml for the others.

    Example: `approach-rl train-ar --epochs 10 --device cpu`; the paper's units grid on a Ray
    cluster: `approach-rl train-ar --grid --executor ray --address auto` (docs/sweep.md).
    """
    cfg = settings.load(config_file, ar={
        "epochs_max": epochs, "patience_epochs": patience, "folds": folds, "batch_size": batch_size,
        "wearable_steps": wearable_steps, "camera_steps": camera_steps, "grid": grid, "seed": seed,
        "device": device, "grid_executor": executor, "grid_workers": workers, "grid_address": address})
    runner.run_stage(ar.STAGE, cfg, paths=make_paths(raw_dir, processed_dir, models_dir, reports_dir),
                     force=force)
