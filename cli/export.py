"""`approach-rl export`: write trained policies as TorchScript (and ONNX) for a robot."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer
from approach_rl import policy, stages
from approach_rl.cli._common import ModelsDir, friendly_errors
from approach_rl.paths import Paths

_D = Paths()

COMMAND_KWARGS = {
    "epilog": (
        "Each export maps float32 observations (N, 12) to action probabilities; <which>.json "
        "beside it documents the input vector and the actions (docs/policy.md)."
    )
}


@friendly_errors
def command(
    which: Annotated[
        list[str] | None, typer.Argument(help="p1, p2 or both (default: both).",
                                            show_default=False)
    ] = None,
    fmt: Annotated[
        str,
        typer.Option("--format", help="auto (TorchScript, plus ONNX when onnx is installed), "
                     "torchscript, onnx or all."),
    ] = "auto",
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (default: models/export).",
                                     show_default=False)
    ] = None,
    models_dir: ModelsDir = _D.models,
) -> None:
    """Export models/p1.pt and models/p2.pt for use on a robot.

    Example: `approach-rl export p1 --format torchscript --out robot/`
    """
    # outside a project folder (no data/processed here) there is no run to collide with
    held = stages.folder_lock(_D) if _D.processed.is_dir() else contextlib.nullcontext()
    with held:
        for w in which or ["p1", "p2"]:
            policy.export(w, paths=Paths(models=models_dir), fmt=fmt, out_dir=out)  # type: ignore[arg-type]
