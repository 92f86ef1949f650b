"""The ``[synth]`` config table: the size and difficulty of the demo raw dataset."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from approach_rl.config import In, NonNegFloat, PosFloat, PosInt, Seed, check_fields
from approach_rl.ingest.config import (
    CAMERA_WINDOW_FRAMES,
    WEARABLE_RATE_HZ,
    WEARABLE_WINDOW_SAMPLES,
)


@dataclass(frozen=True)
class SynthConfig:
    """Demo dataset settings (docs/data.md, "The demo dataset", gives each default's reason)."""

    participants: PosInt = 20
    """Participants, as in the paper's PRISCA dataset."""
    minutes: PosFloat = 3.0
    """Wearable minutes per activity per participant (3 -> 19 windows of 32 s at stride 8 s)."""
    seed: Seed = 0
    """Everything drawn is a function of this seed."""
    camera_fps: PosFloat = 10.0
    """Frame rate of the demo videos: a 100-frame window is then 10 s of movement, and the
    folder stays at about 54,000 JSON files for the default size."""
    camera_clip_fraction: Annotated[float, In("(0, 0.5]")] = 0.125
    """Each activity is filmed twice (from 2.5 m, then 1.5 m), each clip lasting this fraction of
    the activity's minutes (the robot films only while it monitors)."""
    transition_s: NonNegFloat = 20.0
    """Unlabelled walking between two activities in a participant's E4 session."""
    wearable_noise_g: NonNegFloat = 0.012
    """Accelerometer white noise (g), before the E4's 1/64 g quantisation."""
    camera_jitter_px: NonNegFloat = 2.0
    """Keypoint position noise in pixels at 1.5 m (it grows with distance relative to the body)."""
    missing_joint_fraction: Annotated[float, In("[0, 1)")] = 0.05
    """Joints OpenPose misses at random (written 0, 0, 0), besides occlusions by furniture."""
    empty_frame_fraction: Annotated[float, In("[0, 1)")] = 0.04
    """Frames with ``"people": []`` at random, besides short dropout bursts."""

    def __post_init__(self) -> None:
        check_fields(self)
        # too short, ingest cuts no windows (or synth draws an empty clip) and train-ar stops
        # later, blaming ingest
        seconds = self.minutes * 60
        need_s = WEARABLE_WINDOW_SAMPLES / WEARABLE_RATE_HZ
        if seconds < need_s:
            raise ValueError(f"minutes: expected at least {need_s / 60:.3f} ({need_s:g} s, one "
                             f"{WEARABLE_WINDOW_SAMPLES}-sample wearable window), got {self.minutes}")
        # a clip under CAMERA_WINDOW_FRAMES frames is allowed (ingest warns; a wearable-only
        # demo), one of no frames is not: there is nothing to film
        if round(seconds * self.camera_clip_fraction * self.camera_fps) < 1:
            raise ValueError(f"minutes x 60 x camera_clip_fraction x camera_fps: expected at least one "
                             f"frame a clip ({CAMERA_WINDOW_FRAMES} for a camera window), got "
                             f"{seconds * self.camera_clip_fraction * self.camera_fps:.2g}")
