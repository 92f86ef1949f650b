"""Export a trained policy for a robot: TorchScript always, ONNX when ``onnx`` is installed.

Each export is a module mapping float32 observations (N, 12) to action probabilities (N, k),
with a sidecar JSON that documents the input vector, the actions and the source model.
"""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path
from typing import Literal

import torch
from approach_rl import atomic, errors
from approach_rl.console import info, warn
from approach_rl.paths import Paths
from approach_rl.policy.net import OBS_FIELDS, PolicyNet, load_policy
from torch import nn

Format = Literal["auto", "torchscript", "onnx", "all"]

INPUT_DOC: list[dict[str, str]] = [
    {"name": "d_m", "meaning": "distance robot - user (midpoint of the shoulders)", "unit": "m"},
    {"name": "alpha_rad", "meaning": "angle the robot must turn to face the user, + = left",
     "unit": "rad"},
    {"name": "right_shoulder_x_m", "meaning": "user's right shoulder, robot frame, x forward",
     "unit": "m"},
    {"name": "right_shoulder_y_m", "meaning": "user's right shoulder, robot frame, y left",
     "unit": "m"},
    {"name": "left_shoulder_x_m", "meaning": "user's left shoulder, robot frame, x forward",
     "unit": "m"},
    {"name": "left_shoulder_y_m", "meaning": "user's left shoulder, robot frame, y left",
     "unit": "m"},
] + [
    {"name": f"p_{a}", "meaning": f"activity recognizer's probability of {a}", "unit": "1"}
    for a in ("PC", "Phone", "TV", "Coffee", "Iron", "Couch")
]


class ProbsModule(nn.Module):
    """The exported graph: observations (N, 12) float32 -> action probabilities (N, k)."""

    def __init__(self, net: PolicyNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.net(obs), dim=-1)


def sidecar(net: PolicyNet, which: str, source: Path, files: dict[str, str]) -> dict:
    """The JSON written beside an export: input vector, output, actions, provenance."""
    assert tuple(f["name"] for f in INPUT_DOC) == OBS_FIELDS, "INPUT_DOC out of sync"
    return {
        "policy": which,
        "source": str(source),
        "files": files,
        "input": {"name": "obs", "dtype": "float32", "shape": ["N", net.obs_size],
                  "fields": INPUT_DOC},
        "output": {"name": "probs", "dtype": "float32", "shape": ["N", net.n_actions],
                   "meaning": "softmax action probabilities; take the arg-max on the robot"},
        "actions": net.meta.get("actions"),
        "config": net.meta.get("config"),
        "test": net.meta.get("test"),
    }


def _torchscript(module: ProbsModule, target: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchScript's deprecation notice is not the user's problem
        scripted = torch.jit.script(module)
        with atomic.atomic_path(target) as tmp:
            scripted.save(str(tmp))


def _onnx(module: ProbsModule, target: Path) -> None:
    example = torch.zeros(1, module.net.obs_size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with atomic.atomic_path(target) as tmp:
            torch.onnx.export(
                module, (example,), str(tmp), input_names=["obs"], output_names=["probs"],
                dynamic_axes={"obs": {0: "N"}, "probs": {0: "N"}}, dynamo=False,
            )


def onnx_available() -> bool:
    return importlib.util.find_spec("onnx") is not None


def export(
    which: str,
    *,
    paths: Paths = Paths(),
    fmt: Format = "auto",
    out_dir: Path | None = None,
) -> list[Path]:
    """Write ``models/export/<which>.torchscript.pt`` (and ``.onnx``) plus ``<which>.json``.

    ``fmt="auto"``: TorchScript, and ONNX too when ``onnx`` is importable. ``"onnx"`` or
    ``"all"`` without it raise an error with the install hint.
    """
    if which not in ("p1", "p2"):
        raise errors.ConfigError(f"export: expected p1 or p2, got {which!r}")
    if fmt not in ("auto", "torchscript", "onnx", "all"):
        raise errors.ConfigError(f"--format: expected auto, torchscript, onnx or all, got {fmt!r}")
    source = paths.policy_model(which)
    net = load_policy(source)
    out = Path(out_dir) if out_dir is not None else paths.models / "export"
    want_onnx = fmt in ("onnx", "all") or (fmt == "auto" and onnx_available())
    if want_onnx and not onnx_available():
        raise errors.ApproachRLError(
            "ONNX export needs the onnx package: pip install onnx onnxscript "
            "(or use --format torchscript)"
        )
    module = ProbsModule(net).eval()
    for param in module.parameters():
        param.requires_grad_(False)  # an inference graph: outputs need no autograd on the robot
    files: dict[str, str] = {}
    written: list[Path] = []
    if fmt in ("auto", "torchscript", "all"):
        target = out / f"{which}.torchscript.pt"
        _torchscript(module, target)
        files["torchscript"] = target.name
        written.append(target)
    if want_onnx:
        target = out / f"{which}.onnx"
        _onnx(module, target)
        files["onnx"] = target.name
        written.append(target)
    elif fmt == "auto":
        warn("onnx not installed: wrote TorchScript only (pip install onnx onnxscript)")
    meta = atomic.write_json(out / f"{which}.json", sidecar(net, which, source, files))
    written.append(meta)
    for p in written:
        info(f"export {which}: wrote {p}")
    return written
