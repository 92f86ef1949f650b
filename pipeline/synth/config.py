"""The ``[synth]`` config table: the size and difficulty of the demo raw dataset."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SynthConfig:
    """Demo dataset settings (docs/data.md, "The demo dataset", gives each default's reason)."""

    participants: int = 20
    """Participants, as in the paper's PRISCA dataset."""
    minutes: float = 3.0
    """Wearable minutes per activity per participant (3 -> 19 windows of 32 s at stride 8 s)."""
    seed: int = 0
    """Everything drawn is a function of this seed."""
    camera_fps: float = 10.0
    """Frame rate of the demo videos: a 100-frame window is then 10 s of movement, and the
    folder stays at about 54,000 JSON files for the default size."""
    camera_clip_fraction: float = 0.125
    """Each activity is filmed twice (from 2.5 m, then 1.5 m), each clip lasting this fraction of
    the activity's minutes (the robot films only while it monitors)."""
    transition_s: float = 20.0
    """Unlabelled walking between two activities in a participant's E4 session."""
    wearable_noise_g: float = 0.012
    """Accelerometer white noise (g), before the E4's 1/64 g quantisation."""
    camera_jitter_px: float = 2.0
    """Keypoint position noise in pixels at 1.5 m (it grows with distance relative to the body)."""
    missing_joint_fraction: float = 0.05
    """Joints OpenPose misses at random (written 0, 0, 0), besides occlusions by furniture."""
    empty_frame_fraction: float = 0.04
    """Frames with ``"people": []`` at random, besides short dropout bursts."""

    def __post_init__(self) -> None:
        if self.participants < 1:
            raise ValueError(f"participants: expected >= 1, got {self.participants}")
        if not self.minutes > 0:
            raise ValueError(f"minutes: expected > 0, got {self.minutes}")
        if not self.camera_fps > 0 or not 0 < self.camera_clip_fraction <= 0.5:
            raise ValueError("camera_fps: expected > 0; camera_clip_fraction: expected in (0, 0.5]")
        for name in ("missing_joint_fraction", "empty_frame_fraction"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"{name}: expected a fraction in [0, 1)")
