"""``approach-rl synth``: a demo raw dataset in the raw-data contract (docs/data.md)."""

from __future__ import annotations

import csv
import hashlib
import io
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from approach_rl import ACTIVITIES, atomic, config, stages
from approach_rl.console import info, progress
from approach_rl.errors import InputError
from approach_rl.paths import Paths
from approach_rl.seeding import rng

from . import camera, disengagement, wearable
from .config import SynthConfig

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings

MARKER = ".approach-rl-synth"
"""Marks a raw folder as written by synth, so a re-run may replace it (and never a user's)."""
SUBDIRS = ("wearable", "camera")
SESSION_EPOCH = 1_680_000_000.0
"""Demo E4 sessions start in April 2023 (the real fixture msr2023 is from then)."""


@dataclass
class SynthResult:
    out: Path
    recordings: int
    camera_frames: int


def spec(cfg: Settings, paths: Paths) -> stages.StageSpec:
    return stages.StageSpec(
        config=config.to_dict(cfg.synth),
        inputs=[],
        outputs=[paths.manifest, paths.disengagement_csv, *(paths.raw / d for d in SUBDIRS)],
        table="synth",
    )


def users_data(paths: Paths) -> str | None:
    """Why ``approach-rl run`` leaves synth out: data/raw holds data synth did not write
    (synth's own data it regenerates when ``[synth]`` changes)."""
    theirs = _users_file(paths)
    return None if theirs is None else f"{theirs} holds your own data"


def demo_data(paths: Paths) -> bool:
    """Whether data/raw holds a manifest synth wrote: the demo, not the user's recordings."""
    return paths.manifest.exists() and _users_file(paths) is None


def _users_file(paths: Paths) -> Path | None:
    """A manifest synth did not write, or, without a manifest, recordings synth would replace
    (``wearable/``, ``camera/``, ``disengagement.csv``) and no synth marker.

    The marker records the manifest's hash, so an unreadable or missing lock file does not
    make the demo look like the user's data; the lock's record still counts for old markers.
    synth writes the marker before it replaces anything, so a run killed half-way (no
    manifest yet) is still its own.
    """
    marker = paths.raw / MARKER
    if not paths.manifest.exists():
        if marker.exists():
            return None
        return next((p for p in (*(paths.raw / d for d in SUBDIRS), paths.disengagement_csv) if p.exists()), None)
    if marker.exists() and stages.file_hash(paths.manifest) in marker.read_text("utf-8", "replace"):
        return None
    return None if stages.wrote("synth", paths.manifest, paths) else paths.manifest


def participant_ids(n: int) -> list[str]:
    return [f"P{i + 1:02d}" for i in range(n)]


def execute(settings: Settings, paths: Paths) -> SynthResult:
    """Write the demo dataset into ``paths.raw`` (never over a raw folder synth did not write)."""
    cfg = settings.synth
    out = paths.raw
    if (theirs := _users_file(paths)) is not None:
        raise InputError(
            f"{theirs}: expected a folder written by `approach-rl synth`, got the user's own "
            f"data; synth never overwrites it: pick another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".synth-", dir=out))
    try:
        rows, frames = _generate(cfg, tmp)
        # before anything is replaced: whatever this run leaves, finished or not, is synth's
        atomic.write_text(out / MARKER, "written by approach-rl synth; safe to delete\n")
        for d in SUBDIRS:
            if (out / d).exists():
                shutil.rmtree(out / d)
            os.replace(tmp / d, out / d)
        manifest = _manifest_csv(rows)
        digest = hashlib.blake2b(manifest.encode(), digest_size=16).hexdigest()  # = file_hash
        atomic.write_text(out / MARKER, f"written by approach-rl synth; safe to delete\nmanifest {digest}\n")
        atomic.write_text(
            paths.disengagement_csv,
            disengagement.to_csv(disengagement.scores(rng(cfg.seed, "synth", "disengagement"), participant_ids(cfg.participants))),
        )
        atomic.write_text(paths.manifest, manifest)  # last: its presence means complete
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n_rec = len({r[0] for r in rows})
    info(f"synth: {cfg.participants} participants, {n_rec} recordings ({frames} OpenPose frames) in {out}")
    return SynthResult(out, recordings=n_rec, camera_frames=frames)


STAGE = stages.Stage("synth", spec, execute, left_out=users_data)


def _manifest_csv(rows: list[tuple]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["recording", "modality", "participant", "activity", "start_s", "end_s", "fps"])
    w.writerows(rows)
    return buf.getvalue()


def _generate(cfg: SynthConfig, root: Path) -> tuple[list[tuple], int]:
    rows: list[tuple] = []
    n_act = int(round(cfg.minutes * 60 * wearable.RATE_HZ))
    n_tr = int(round(cfg.transition_s * wearable.RATE_HZ))
    n_clip = int(round(cfg.minutes * 60 * cfg.camera_clip_fraction * cfg.camera_fps))
    frames_total = 0
    with progress() as bar:
        task = bar.add_task("synth", total=cfg.participants, status="")
        for i, pid in enumerate(participant_ids(cfg.participants)):
            r = rng(cfg.seed, "synth", pid)
            who = wearable.wearer(r, cfg.wearable_noise_g)
            order = [ACTIVITIES[k] for k in r.permutation(len(ACTIVITIES))]
            counts, spans = wearable.session(r, order, n_act, n_tr, who)
            start = SESSION_EPOCH + 86_400.0 * i + float(r.integers(8 * 3600, 12 * 3600))
            folder = root / "wearable" / pid
            wearable.write_acc(folder, counts, start)
            wearable.write_tags(folder, [start + a / wearable.RATE_HZ for _, a, _ in spans])
            rec = f"wearable/{pid}"
            for name, a, b in spans:
                rows.append((rec, "wearable", pid, name, f"{a / wearable.RATE_HZ:.3f}", f"{b / wearable.RATE_HZ:.3f}", ""))
            fig = camera.body(r, who.left_handed)
            for name in ACTIVITIES:
                for dist in (2.5, 1.5):
                    clip_name = f"{name} {dist}m"
                    frames = _clip_frames(r, cfg, n_clip, name, fig, dist)
                    quirks = _quirks(i, name, dist)
                    camera.write_clip(root / "camera" / pid / clip_name, f"{pid} {clip_name}", frames, **quirks)
                    frames_total += len(frames)
                    rows.append((f"camera/{pid}/{clip_name}", "camera", pid, name, "", "", f"{cfg.camera_fps:g}"))
            bar.update(task, advance=1, status=pid)
    return rows, frames_total


def _quirks(i: int, activity: str, dist: float) -> dict[str, bool]:
    """Real-export variety, spread over the demo so every parser path runs on it."""
    return {
        "unit_scale": i % 7 == 3,  # OpenPose run with --keypoint_scale 3
        "old_writer": i % 5 == 4,  # tf-pose's version-1.2 look-alike
        "frame_folders": i % 10 == 1 and activity == "TV" and dist == 2.5,
    }


def _clip_frames(r: np.random.Generator, cfg: SynthConfig, n: int, name: str, fig: camera.Body, dist: float) -> list[list[np.ndarray]]:
    pos, seated = camera.clip(r, n, name, fig, cfg.camera_fps)
    px = camera.to_pixels(r, pos, dist, seated, cfg.camera_jitter_px)
    main = camera.keypoints(r, px, occlude_legs=name == "PC", missing=cfg.missing_joint_fraction * (1 + (dist - 1.5)))
    empty = r.random(n) < cfg.empty_frame_fraction
    for _ in range(r.poisson(n / (cfg.camera_fps * 45))):  # occlusion or motion-blur dropouts
        s = int(r.integers(0, max(1, n)))
        empty[s : s + int(r.uniform(0.5, 2.5) * cfg.camera_fps)] = True
    # a second person: the conversation partner on the couch, a passer-by elsewhere
    other_share = 0.6 if name == "Couch" else 0.05
    other = np.zeros(n, dtype=bool)
    for lo, hi, on in _runs(r, n, other_share, 4 * cfg.camera_fps):
        other[lo:hi] = on
    second = None
    if other.any():
        companion = camera.body(r, bool(r.random() < 0.1))
        opos, oseated = camera.clip(r, n, "Couch" if name == "Couch" else "Phone", companion, cfg.camera_fps)
        opx = camera.to_pixels(r, opos, dist + r.uniform(0.3, 1.2), oseated, cfg.camera_jitter_px)
        opx[..., 0] += r.choice([-1, 1]) * r.uniform(170, 260)
        second = camera.keypoints(r, opx, occlude_legs=False, missing=0.2)
    frames = []
    for t in range(n):
        people = [] if empty[t] else [main[t]]
        if second is not None and other[t] and (second[t, :, 2] > 0).any():
            people.insert(int(r.integers(0, len(people) + 1)), second[t])
        frames.append(people)
    return frames


def _runs(r: np.random.Generator, n: int, share: float, mean_len: float) -> list[tuple[int, int, bool]]:
    out, i = [], 0
    while i < n:
        on = bool(r.random() < share)
        length = max(1, int(r.exponential(mean_len)))
        out.append((i, min(n, i + length), on))
        i += length
    return out
