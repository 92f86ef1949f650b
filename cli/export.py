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
        "Writes OUT/NAME.torchscript.pt, OUT/NAME.onnx (with onnx installed, or --format onnx / all) "
        "and OUT/NAME.json, replacing earlier ones; a format not written is removed. Each export maps "
        "float32 observations (N, 12) to action probabilities; NAME.json documents the input vector, "
        "the actions and their sizes, the stopping ranges and how P1 hands over to P2 (docs/policy.md)."
    )
}


@friendly_errors
def command(
    which: Annotated[
        list[str] | None, typer.Argument(help="p1, p2, p2-other (P2 under the other r2_form) or several (default: p1 p2).",
                                            show_default=False)
    ] = None,
    fmt: Annotated[
        str,
        typer.Option("--format", help="auto (TorchScript, plus ONNX when onnx is installed), "
                     "torchscript, onnx or all."),
    ] = "auto",
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (default: export/ in --models-dir).",
                                     show_default=False)
    ] = None,
    models_dir: ModelsDir = _D.models,
) -> None:
    """Export models/p1.pt and models/p2.pt for use on a robot.

    Example: `approach-rl export p1 --format torchscript --out robot/`
    """
    # outside a project folder (no data/processed here) there is no run to collide with
    held = stages.folder_lock(_D) if _D.processed.is_dir() else contextlib.nullcontext()
    with held:  # every name and model is checked before any file is written
        policy.export(which or ["p1", "p2"], paths=Paths(models=models_dir), fmt=fmt, out_dir=out)  # type: ignore[arg-type]
