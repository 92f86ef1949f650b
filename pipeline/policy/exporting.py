"""Export a trained policy for a robot: TorchScript and, when ``onnx`` is installed, ONNX
(``--format`` picks).

Each export is a module mapping float32 observations (N, 12) to action probabilities (N, k),
with a sidecar JSON that documents the input vector, the actions and the source model.
"""

from __future__ import annotations

import importlib.util
import json
import warnings
from pathlib import Path
from typing import Literal

import torch
from approach_rl import ACTIVITIES, __version__, atomic, config, errors
from approach_rl.console import info, warn
from approach_rl.paths import Paths
from approach_rl.policy.net import OBS_FIELDS, PolicyNet, load_policy
from approach_rl.sim.config import SimConfig
from approach_rl.sim.core import obs_bounds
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
    for a in ACTIVITIES
]


class ProbsModule(nn.Module):
    """The exported graph: observations (N, 12) float32 -> action probabilities (N, k)."""

    def __init__(self, net: PolicyNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        # one rule for both policies: P1's graph took a bare (12,) vector and P2's failed on
        # it, so robot code tested on P1 broke at the hand-over
        if obs.dim() != 2:
            raise RuntimeError("expected observations of shape (N, 12): one row per robot state")
        return torch.softmax(self.net(obs), dim=-1)


HANDOVER = (
    "P1 has no stop action: the simulation ends its approach when d enters the stopping range of "
    "the user's true activity (an oracle stop signal that the success rates assume). On a robot, "
    "stop P1 when d lies in the stopping range of the activity the recognizer predicts (the "
    "arg-max of p_*; ranges in stopping_ranges_m) with |alpha_rad| <= fov_deg / 2 and the user "
    "not facing away, then run P2 "
    "once on the observation there and move its last step straight ahead (along the robot's "
    "heading). Ranges include their ends (lo <= d <= hi). Facing away, as the simulation decides "
    "it: with c the shoulders' midpoint and f = ((L_y - R_y), -(L_x - R_x)) / |L - R| the way the "
    "user faces (their left shoulder L, right R, robot frame), the user faces away when "
    "-(f . c) < cos(behind_limit_deg) * d. The simulation also ends an approach after "
    "limits.max_steps actions or beyond limits.too_far_m: give the robot the same limits, since "
    "P1 never stops by itself."
)
"""How the two exported policies hand over on a robot: what the sidecar and docs/policy.md say."""


ROBOT_WORLD = ("fov_deg", "behind_limit_deg", "shoulder_width_m", "wearable_above_m",
               "camera_falloff_m", "wearable_scale")
"""The ``[sim]`` settings a robot's hand-over and its recognizers follow: P1 and P2 exported
together must share them, or the two sidecars would give the robot two rules."""


SIDECAR_FORMAT = "approach-rl-export/1"
"""The sidecar's layout version: a robot-side loader checks it (and each graph's sha256)."""


def sidecar(net: PolicyNet, which: str, source: Path, files: dict[str, str],
            stopping_ranges: dict[str, list[float]], out: Path, source_sha256: str) -> dict:
    """The JSON written beside an export: input vector, output, actions and their geometry,
    the hand-over rule, provenance (the source model's sha256)."""
    assert tuple(f["name"] for f in INPUT_DOC) == OBS_FIELDS, "INPUT_DOC out of sync"
    sim = net.meta.get("sim_config") or {}
    kind = net.meta.get("which", which)
    geometry = ({"actions_move_m_turn_deg": sim.get("actions"),
                 "actions_order": "each action moves straight ahead first, then turns (+ = left)"}
                if kind == "p1" else
                {"last_steps_m": sim.get("last_steps_m"), "navigator": net.meta.get("navigator"),
                 "navigator_sha256": net.meta.get("navigator_sha256")})
    return {
        "format": SIDECAR_FORMAT,
        "approach_rl_version": __version__,
        "torch_version": torch.__version__,
        "policy": which,
        "source": str(source),
        "source_sha256": source_sha256,
        "files": files,
        "files_sha256": {name: atomic.sha256(out / name) for name in files.values()},
        "input": {"name": "obs", "dtype": "float32", "shape": ["N", net.obs_size],
                  "fields": _with_ranges(INPUT_DOC, sim),
                  "feed": "raw values: the standardisation and P2's log(max(p, log_proba_floor)) are "
                          "inside the graph; the graph does not check its inputs, and a NaN anywhere "
                          "gives NaN probabilities (whose arg-max is action 0): check them on the robot"},
        "output": {"name": "probs", "dtype": "float32", "shape": ["N", net.n_actions],
                   "meaning": "softmax action probabilities; take the arg-max on the robot"},
        "actions": net.meta.get("actions"),
        **geometry,
        "world": {k: sim.get(k) for k in ROBOT_WORLD},
        "limits": {"max_steps": sim.get("max_steps"), "too_far_m": sim.get("too_far_m")},
        "recognizer": "p_* come from the project's recognizers (approach-rl train-ar): the wearable's "
                      "when d > wearable_above_m, the camera's otherwise",
        "stopping_ranges_m": stopping_ranges,
        "handover": HANDOVER,
        "config": net.meta.get("config"),
        "test": net.meta.get("test"),
    }


def _with_ranges(fields: list[dict[str, str]], sim: dict) -> list[dict]:
    """Each input field with the range the simulation's states span (``core.obs_bounds`` of the
    stored ``[sim]``), so a robot can refuse a value no training state had; unchanged when the
    file stores no ``[sim]``."""
    try:
        low, high = obs_bounds(config.build(SimConfig, sim)) if sim else (None, None)
    except (errors.ConfigError, TypeError, ValueError):
        low = None
    if low is None:
        return fields
    return [{**f, "min": round(float(lo), 6), "max": round(float(hi), 6)}
            for f, lo, hi in zip(fields, low, high, strict=True)]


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


EXPORTS: dict[str, tuple[str, str]] = {"p1": ("p1", "p1"), "p2": ("p2", "p2"),
                                         "p2-other": ("p2_other", "p2")}
"""Exportable policies: name -> (model file stem, the policy kind its file must hold)."""


def _load(which: str, paths: Paths) -> tuple[Path, PolicyNet]:
    """The model ``which`` exports, checked: a P2 file copied over p1.pt would otherwise be
    exported as P1, four outputs a P1 driver reads as moves."""
    stem, kind = EXPORTS[which]  # the name is checked by export, with every other
    source = paths.policy_model(stem)
    net = load_policy(source)
    held = net.meta.get("which")
    if held is not None and held != kind:
        raise errors.InputError(f"{source}: expected a {kind.upper()} policy, got a {str(held).upper()} one "
                                f"(outputs {', '.join(map(str, net.meta.get('actions') or []))}): "
                                f"run approach-rl train-policy {which}")
    return source, net


def export(
    which: str | list[str],
    *,
    paths: Paths = Paths(),
    fmt: Format = "auto",
    out_dir: Path | None = None,
) -> list[Path]:
    """Write ``models/export/<which>.torchscript.pt`` (and ``.onnx``) plus ``<which>.json`` for
    each policy named (``p1``, ``p2``, ``p2-other``).

    ``fmt="auto"``: TorchScript, and ONNX too when ``onnx`` is importable. ``"onnx"`` or
    ``"all"`` without it raise an error with the install hint. Every name, model and the output
    folder are checked before anything is written, and a format not written this time is
    removed from the folder, so no file of an older model stays beside the new ones.
    """
    names = [which] if isinstance(which, str) else list(which)
    if unknown := [w for w in names if w not in EXPORTS]:  # every name before any model file
        raise errors.ConfigError(f"export: expected {', '.join(EXPORTS)}, got {unknown[0]!r}")
    if fmt not in ("auto", "torchscript", "onnx", "all"):
        raise errors.ConfigError(f"--format: expected auto, torchscript, onnx or all, got {fmt!r}")
    out = Path(out_dir) if out_dir is not None else paths.models / "export"
    if out.exists() and not out.is_dir():
        raise errors.ConfigError(f"--out {out}: expected a folder, got a file")
    want_onnx = fmt in ("onnx", "all") or (fmt == "auto" and onnx_available())
    if want_onnx and not onnx_available():
        raise errors.ApproachRLError(
            "ONNX export needs the onnx package: pip install onnx (or use --format torchscript)")
    # every model, its stopping ranges and the pair's agreement before any file
    loaded = [(w, *_load(w, paths)) for w in dict.fromkeys(names)]
    ranges = {w: _stopping_ranges(paths, net, source) for w, source, net in loaded}
    shas = {w: atomic.sha256(source) for w, source, _ in loaded}  # each model file hashed once
    _check_pairing(loaded, ranges, shas)
    _check_partner(loaded, out, shas)
    if fmt == "auto" and not want_onnx:
        warn("onnx not installed: writing TorchScript only (pip install onnx)")
    # each file is written atomically, but not the set: remove every earlier export of these
    # names first, so an interruption leaves some complete new exports and no old one beside
    # them (never a new graph with an old sidecar, or a new P1 with an old P2)
    for name, _, _ in loaded:
        for old in (out / f"{name}.json", out / f"{name}.torchscript.pt", out / f"{name}.onnx"):
            if old.is_file() or old.is_symlink():
                old.unlink()
    written: list[Path] = []
    for name, source, net in loaded:
        module = ProbsModule(net).eval()
        for param in module.parameters():
            param.requires_grad_(False)  # an inference graph: outputs need no autograd on the robot
        files: dict[str, str] = {}
        for kind, wanted, target, write in (
                ("torchscript", fmt != "onnx", out / f"{name}.torchscript.pt", _torchscript),
                ("onnx", want_onnx, out / f"{name}.onnx", _onnx)):
            if wanted:
                write(module, target)
                files[kind] = target.name
                written.append(target)
        written.append(atomic.write_json(out / f"{name}.json",
                                          sidecar(net, name, source, files, ranges[name], out, shas[name])))
    for p in written:
        info(f"export: wrote {p}")
    for name, _, net in loaded:  # what the sidecar's "test" records, said where it is read
        rate = (net.meta.get("test") or {}).get("success_rate")
        if isinstance(rate, (int, float)):
            info(f"export: {name} succeeded in {rate:.1%} of its test episodes")
    return written


def _check_pairing(loaded: list[tuple[str, Path, PolicyNet]], ranges: dict[str, dict[str, list[float]]],
                   shas: dict[str, str]) -> None:
    """P1 exported with a P2: both trained in one world (else refused: the robot would get two
    hand-over rules), and the P2 after this P1 (else a warning: its test metrics describe
    another pair; evaluate plays them together either way)."""
    p1 = next(((s, n) for w, s, n in loaded if w == "p1"), None)
    if p1 is None:
        return
    p1_source, p1_net = p1
    p1_world = p1_net.meta.get("sim_config") or {}
    for name, source, net in loaded:
        if name == "p1":
            continue
        world = net.meta.get("sim_config") or {}
        changed = [f"{k} {p1_world.get(k)!r} against {world.get(k)!r}" for k in ROBOT_WORLD
                   if p1_world.get(k) != world.get(k)]
        if ranges[name] != ranges["p1"]:
            changed.append("the stopping ranges")
        if changed:
            raise errors.InputError(
                f"{source} was trained in another world than {p1_source} ({'; '.join(changed)}): "
                f"their sidecars would give the robot two hand-over rules; retrain it after this P1 "
                f"(approach-rl train-policy {name}) or export the two separately")
        trained_after = net.meta.get("navigator_sha256")
        if net.meta.get("navigator") == "p1" and trained_after and trained_after != shas["p1"]:
            warn(f"{source} was trained on the hand-overs of another P1 than {p1_source} (it changed "
                 f"since): its test metrics describe that pair; run approach-rl train-policy {name} "
                 "to retrain it after this one")


def _check_partner(loaded: list[tuple[str, Path, PolicyNet]], out: Path, shas: dict[str, str]) -> None:
    """A P1 or P2 exported alone into a folder holding the other's export: warn when that P2
    was not trained after this P1 (or this P2 after that P1), since the robot would run them
    as a pair. The sidecars are read as data (JSON), never code."""
    names = {w for w, _, _ in loaded}
    pair = None
    if "p1" in names and "p2" not in names and (out / "p2.json").is_file():
        pair = (out / "p2.json", "navigator_sha256", shas["p1"], "the P2 exported there was trained after another P1")
    elif "p2" in names and "p1" not in names and (out / "p1.json").is_file():
        p2 = next(n for w, _, n in loaded if w == "p2")
        pair = (out / "p1.json", "source_sha256", p2.meta.get("navigator_sha256"), "this P2 was trained after another P1")
    if pair is None:
        return
    path, key, expected, why = pair
    try:
        held = json.loads(path.read_text(encoding="utf-8")).get(key)
    except (OSError, ValueError, AttributeError):
        held = None
    if held and expected and held != expected:
        warn(f"export: {path} stays beside this export, but {why}: export the two together "
             "(approach-rl export p1 p2), or retrain P2 after this P1 (approach-rl train-policy p2)")


def _stopping_ranges(paths: Paths, net: PolicyNet, source: Path) -> dict[str, list[float]]:
    """Each activity's stopping range (m) in the world the policy was trained in, as its file
    stores them. A file written before it stored them: the project's derived user model (else
    the paper's tables) with the ``[sim.user_model]`` edits the file stored, with a warning."""
    from approach_rl.sim import user_model
    from approach_rl.sim.config import ActivityOverride

    stored = net.meta.get("stopping_range_m")
    if stored is not None:
        ok = (isinstance(stored, dict) and list(stored) == list(ACTIVITIES)
              and all(isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                  for x in v) and v[0] <= v[1] for v in stored.values()))
        if not ok:
            raise errors.InputError(f"{source}: expected stopping_range_m as [low, high] metres for "
                                    f"{', '.join(ACTIVITIES)}, got {str(stored)[:80]}: run approach-rl "
                                    f"train-policy again")
        return {a: [float(x) for x in v] for a, v in stored.items()}
    warn(f"{source} predates the stopping ranges in model files: exporting the ranges of this "
         f"folder's user model, which may have changed since it was trained")
    edits = (net.meta.get("sim_config") or {}).get("user_model") or {}
    try:  # the stored edits as settings.load builds them: the same types and checks
        overrides = {a: config.build(ActivityOverride, e, where=f"sim.user_model.{a}") for a, e in edits.items()}
    except (errors.ConfigError, AttributeError) as exc:
        raise errors.InputError(f"{source}: its sim_config's {exc}") from None
    um = user_model.resolve(paths.user_model if paths.user_model.is_file() else None, overrides)
    return {a: [float(v) for v in m.stopping_range_m] for a, m in um.activities.items()}
