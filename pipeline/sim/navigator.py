"""The scripted navigator: a classical, non-learned P1 baseline (turn toward the user, then
advance), and how a navigator argument is resolved."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from approach_rl.sim.config import SimConfig

Navigator = Callable[[np.ndarray], np.ndarray]
"""Maps an observation batch (n, 12) float32 to P1 action indices (n,) into ``SimConfig.actions``."""


def roles(cfg: SimConfig) -> tuple[int, int, int]:
    """Indices of the longest pure forward move, the smallest left and the smallest right turn
    in ``cfg.actions``: the only actions the scripted navigator uses."""
    acts = list(cfg.actions.values())
    fwd = max((i for i, (m, t) in enumerate(acts) if t == 0), key=lambda i: acts[i][0])
    left = min((i for i, (_, t) in enumerate(acts) if t > 0), key=lambda i: acts[i][1])
    right = max((i for i, (_, t) in enumerate(acts) if t < 0), key=lambda i: acts[i][1])
    return fwd, left, right


def scripted_actions(obs: np.ndarray, *, turn_deg: float = 30.0,
                     fwd: int = 0, left: int = 1, right: int = 2) -> np.ndarray:
    """Left while the user is more than half a turn to the left, right to the right, else forward.

    Half a turn is the tolerance a turn can always bring alpha within, so the robot never
    oscillates between left and right.
    """
    alpha = np.asarray(obs)[..., 1]
    tol = np.float32(np.deg2rad(turn_deg) / 2)
    return np.where(alpha > tol, left, np.where(alpha < -tol, right, fwd)).astype(np.int64)


def resolve_navigator(navigator: str | Navigator, cfg: SimConfig) -> Navigator:
    """``"scripted"``, a callable, or a trained P1 (a policy net: its greedy ``act``)."""
    if callable(getattr(navigator, "act", None)):  # the net is callable too, but gives logits
        return navigator.act
    if callable(navigator):
        return navigator
    if navigator == "scripted":
        turn, (fwd, left, right) = cfg.turn_deg, roles(cfg)
        return lambda obs: scripted_actions(obs, turn_deg=turn, fwd=fwd, left=left, right=right)
    raise ValueError(f"navigator: expected 'scripted' or a callable obs -> actions, got {navigator!r}")
