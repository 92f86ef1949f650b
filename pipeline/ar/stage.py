"""The `train-ar` stage as the runner sees it: what it reads and writes. The work itself
(cross-validation, the prediction cache, the final fits) is :mod:`approach_rl.ar.run`, imported
only when the stage runs."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
from approach_rl import config, errors, stages
from approach_rl.ar.config import WHERE_IT_RUNS, ArConfig
from approach_rl.hdf5 import open_h5
from approach_rl.paths import Paths

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings


@dataclass
class ArResult:
    """What `train-ar` produced."""

    metrics: dict[str, Any] = field(default_factory=dict)
    """metrics.json's content: modality -> split kind -> accuracy_mean, ..."""
    outputs: list[Path] = field(default_factory=list)


def input_path(paths: Paths, modality: str) -> Path:
    return paths.wearable_h5 if modality == "wearable" else paths.camera_h5


def report_dir(paths: Paths) -> Path:
    return paths.reports / "ar"


def _n_windows(path: Path) -> int | None:
    """Windows in an ingest file (None: no file). A file without ``y`` counts as having some,
    so that load_windows reports what is wrong with it instead of it being skipped."""
    if not path.exists():
        return None
    with open_h5(path, "ingest") as f:
        return len(f["y"]) if isinstance(f.get("y"), h5py.Dataset) else 1


def available(cfg: ArConfig, paths: Paths) -> tuple[list[str], dict[str, str]]:
    """(configured modalities that have windows, {skipped modality: why}). Many datasets hold
    one modality only: the other recognizer is not trained, and the simulation uses its
    stand-in for that distance band (pipeline/sim/predictions.py)."""
    train, skipped = [], {}
    for m in cfg.modalities:
        path = input_path(paths, m)
        n = _n_windows(path)
        if n:
            train.append(m)
        else:
            skipped[m] = f"{path} not found" if n is None else f"{path} has no windows"
    return train, skipped


def modalities_to_train(cfg: ArConfig, paths: Paths) -> tuple[list[str], dict[str, str]]:
    """:func:`available`, or the one-line error when no configured modality has windows."""
    train, skipped = available(cfg, paths)
    if train:
        return train, skipped
    files = [input_path(paths, m) for m in cfg.modalities]
    absent = [p for p in files if not p.exists()]
    if absent:
        raise errors.missing(absent[0], "ingest")
    names = " or ".join(cfg.modalities)
    raise errors.MissingArtifactError(
        f"{' and '.join(map(str, files))}: {'has' if len(files) == 1 else 'have'} no windows: "
        f"run `approach-rl ingest` on recordings with {names} data first")


def spec(settings: Settings, paths: Paths) -> stages.StageSpec:
    """The stage's config, inputs and outputs, for caching and `approach-rl status`.

    Inputs: the configured modalities' files that exist (all of them before ingest has run),
    so an empty one that later gets windows, or a new one, re-runs the stage. Outputs: the
    models of the modalities that will be trained (all configured ones while none has windows:
    execute then fails with the error to fix)."""
    cfg = settings.ar
    files = [input_path(paths, m) for m in cfg.modalities]
    train = available(cfg, paths)[0] or list(cfg.modalities)
    outputs = [paths.ar_predictions, report_dir(paths) / "metrics.json"]
    if cfg.final_fit:
        outputs += [paths.ar_model(m) for m in train]
    if cfg.grid:
        outputs += [report_dir(paths) / f"grid_{m}.csv" for m in train]
    conf = {k: v for k, v in config.to_dict(cfg).items() if k not in WHERE_IT_RUNS}
    conf["device"] = same_device(cfg.device)
    return stages.StageSpec(
        config=conf,
        inputs=[p for p in files if p.exists()] or files,
        outputs=outputs,
        table="ar",
    )


DEVICES = Path("/dev")
"""Where the kernel lists NVIDIA devices (nvidia0, ...) on Linux."""


def same_device(device: str) -> str:
    """``device`` as the stage's hash sees it: on a machine with no NVIDIA device ``cpu`` is
    the default ``auto`` (what that resolves to), so README's `train-ar --device cpu` and a
    later `run` do not train the recognizers twice; the default's hash is the one kept, so
    projects on the default re-run nothing (one with ``device = "cpu"`` re-runs once). Checked
    without torch (specs stay torch-free): no GPU node (``/dev/nvidia*``; ``/dev/dxg`` under
    WSL2, ``/dev/kfd`` for ROCm, which torch also reaches as cuda), no GPU for torch to see."""
    if device == "cpu" and not any(any(DEVICES.glob(n)) for n in ("nvidia[0-9]*", "dxg", "kfd")):
        return "auto"
    return device


STAGE = stages.Stage("train-ar", spec, stages.deferred("approach_rl.ar.run"))
