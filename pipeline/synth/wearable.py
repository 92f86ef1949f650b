"""Wrist accelerometer (Empatica E4, dominant wrist) for the six activities, in g at 32 Hz.

Each activity is a mixture of *modes* (typing, mouse, pausing; phone at the ear, looking at it;
...), each a wrist orientation (the gravity direction the sensor reads) plus movement:
a periodic sweep, Poisson bursts of gestures, fine jitter. A few modes look like another
activity's (a still hand on the couch is a still hand in front of the TV), which is what keeps
recognition below 100%. Orientations are placed so that no activity's mirror image (the same
movement on a left wrist flips the sensor's y axis) lands on another activity's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import signals

RATE_HZ = 32.0


@dataclass(frozen=True)
class Mode:
    gravity: tuple[float, float, float]
    """Unit-ish gravity direction in the sensor frame (x along the forearm, z out of the face)."""
    wobble: float = 0.05
    """Slow orientation wander (fraction of g per axis)."""
    period_hz: float = 0.0
    period_g: float = 0.0
    period_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    burst_rate_hz: float = 0.0
    burst_g: float = 0.0
    jitter_g: float = 0.0
    """Fine movement (typing taps, tremor), band-limited to a few Hz."""


MODES: dict[str, list[tuple[float, Mode]]] = {
    "PC": [
        (0.60, Mode((0.05, 0.15, 0.98), 0.04, jitter_g=0.035)),  # typing
        (0.30, Mode((0.10, 0.40, 0.90), 0.06, burst_rate_hz=0.6, burst_g=0.06, jitter_g=0.01)),  # mouse
        (0.10, Mode((0.25, 0.20, 0.93), 0.03, jitter_g=0.004)),  # reading, hand still
    ],
    "Phone": [
        (0.85, Mode((0.85, 0.35, 0.35), 0.05, period_hz=0.25, period_g=0.03, jitter_g=0.012)),  # at the ear
        (0.15, Mode((0.45, 0.15, 0.85), 0.08, burst_rate_hz=0.2, burst_g=0.08, jitter_g=0.01)),  # looking at it
    ],
    "TV": [
        (0.60, Mode((-0.30, 0.10, 0.95), 0.02, jitter_g=0.003)),  # on the armrest, hand over its end
        (0.35, Mode((-0.20, 0.45, 0.85), 0.02, jitter_g=0.003)),  # on the lap
        (0.05, Mode((0.30, 0.20, 0.92), 0.05, burst_rate_hz=0.3, burst_g=0.08, jitter_g=0.01)),  # remote
    ],
    "Coffee": [
        (0.55, Mode((0.50, 0.45, 0.72), 0.20, burst_rate_hz=0.9, burst_g=0.22, jitter_g=0.02)),  # reach, handle
        (0.30, Mode((0.20, 0.60, 0.78), 0.08, period_hz=1.8, period_g=0.14, period_axis=(0.0, 0.7, 0.7), jitter_g=0.01)),  # stir
        (0.15, Mode((0.60, 0.50, 0.62), 0.06, burst_rate_hz=0.1, burst_g=0.06, jitter_g=0.01)),  # hold the cup
    ],
    "Iron": [
        (0.80, Mode((0.15, 0.75, 0.65), 0.08, period_hz=0.75, period_g=0.32, period_axis=(1.0, 0.2, 0.0), jitter_g=0.02)),  # sweep, hand on the handle thumb-up
        (0.20, Mode((0.20, 0.35, 0.90), 0.18, burst_rate_hz=0.6, burst_g=0.18, jitter_g=0.015)),  # arrange cloth
    ],
    "Couch": [
        (0.80, Mode((0.60, -0.10, 0.80), 0.12, burst_rate_hz=0.8, burst_g=0.16, jitter_g=0.01)),  # gesturing
        (0.20, Mode((0.00, -0.45, 0.89), 0.03, jitter_g=0.004)),  # listening, hand still
    ],
}

WALK = Mode((-0.90, 0.20, 0.30), 0.05, period_hz=0.9, period_g=0.35, period_axis=(0.3, 0.0, 1.0), jitter_g=0.05)
"""Between activities: the arm swinging at the side."""


@dataclass(frozen=True)
class Wearer:
    left_handed: bool
    amplitude: float
    tempo: float
    rotation: np.ndarray
    """How this participant wears the band: a fixed rotation of the sensor frame."""
    noise_g: float


def wearer(rng: np.random.Generator, noise_g: float) -> Wearer:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = np.deg2rad(rng.normal(0, 6))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return Wearer(
        left_handed=bool(rng.random() < 0.1),
        amplitude=float(np.exp(rng.normal(0, 0.15))),
        tempo=float(np.exp(rng.normal(0, 0.1))),
        rotation=R,
        noise_g=noise_g * rng.uniform(0.7, 1.3),
    )


def _mode_signal(rng: np.random.Generator, n: int, m: Mode, who: Wearer) -> tuple[np.ndarray, np.ndarray]:
    """(gravity, motion), each (n, 3), for one bout."""
    g = np.asarray(m.gravity, float)
    g = g / np.linalg.norm(g)
    grav = g + m.wobble * signals.smooth_noise(rng, n, 3, 2.0 * RATE_HZ)
    motion = np.zeros((n, 3))
    t = np.arange(n) / RATE_HZ
    if m.period_g:
        f = m.period_hz * who.tempo * rng.uniform(0.9, 1.1)
        phase = 2 * np.pi * f * t + 0.4 * signals.smooth_noise(rng, n, 1, RATE_HZ)[:, 0] + rng.uniform(0, 2 * np.pi)
        wave = np.sin(phase) + 0.25 * np.sin(2 * phase + 0.7)
        axis = np.asarray(m.period_axis, float)
        motion += m.period_g * who.amplitude * wave[:, None] * (axis / np.linalg.norm(axis))
    if m.burst_g:
        motion += m.burst_g * who.amplitude * signals.bursts(rng, n, m.burst_rate_hz * who.tempo / RATE_HZ, 0.25 * RATE_HZ, 3)
    if m.jitter_g:
        motion += m.jitter_g * who.amplitude * signals.smooth_noise(rng, n, 3, 0.04 * RATE_HZ / who.tempo)
    return grav, motion


def activity(rng: np.random.Generator, n: int, name: str, who: Wearer) -> np.ndarray:
    """(n, 3) acceleration in g (sensor frame, before noise and quantisation)."""
    weights, modes = zip(*MODES[name], strict=False) if name in MODES else ((1.0,), (WALK,))
    return _compose(rng, n, list(modes), list(weights), who, mean_bout_s=12.0)


def _compose(rng, n, modes, weights, who, mean_bout_s) -> np.ndarray:
    grav = np.zeros((n, 3))
    motion = np.zeros((n, 3))
    for lo, hi, m in signals.bouts(rng, n, modes, weights, mean_bout_s * RATE_HZ, int(3 * RATE_HZ)):
        grav[lo:hi], motion[lo:hi] = _mode_signal(rng, hi - lo, m, who)
    grav = signals.lowpass(grav, 0.6 * RATE_HZ)  # the wrist turns, it does not jump
    grav /= np.linalg.norm(grav, axis=1, keepdims=True)
    return grav + motion


def session(rng: np.random.Generator, order: list[str], n_activity: int, n_transition: int, who: Wearer) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
    """A participant's whole E4 session as int counts (T, 3), and each activity's sample span."""
    parts, spans, i = [], [], 0
    for name in order:
        walk = _compose(rng, n_transition, [WALK], [1.0], who, mean_bout_s=60.0)
        parts.append(walk)
        i += n_transition
        parts.append(activity(rng, n_activity, name, who))
        spans.append((name, i, i + n_activity))
        i += n_activity
    parts.append(_compose(rng, n_transition, [WALK], [1.0], who, mean_bout_s=60.0))
    acc = np.concatenate(parts)
    if who.left_handed:  # the mirror image of the right wrist's motion
        acc[:, 1] = -acc[:, 1]
    acc = acc @ who.rotation.T
    drift = 0.015 * signals.smooth_noise(rng, len(acc), 3, 60 * RATE_HZ)
    acc = acc + drift + who.noise_g * rng.standard_normal(acc.shape)
    counts = np.clip(np.round(acc * 64.0), -128, 127).astype(np.int64)
    return counts, spans


def write_acc(folder: Path, counts: np.ndarray, start_unix_s: float) -> None:
    """ACC.csv exactly as E4 Connect exports it: two header rows, then bare integers."""
    folder.mkdir(parents=True, exist_ok=True)
    head = f"{start_unix_s:.6f}, {start_unix_s:.6f}, {start_unix_s:.6f}\n" + "32.000000, 32.000000, 32.000000\n"
    body = "\n".join(f"{x},{y},{z}" for x, y, z in counts.tolist())
    (folder / "ACC.csv").write_text(head + body + "\n", encoding="ascii")


def write_tags(folder: Path, times_unix_s: list[float]) -> None:
    """tags.csv: the button presses marking each activity's start (ignored by ingest)."""
    (folder / "tags.csv").write_text("".join(f"{t:.2f}\n" for t in times_unix_s), encoding="ascii")
