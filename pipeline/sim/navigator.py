"""The scripted navigator: a classical, non-learned P1 baseline (turn toward the user, then
advance), and how a navigator argument is resolved."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from approach_rl.sim.config import SimConfig

Navigator = Callable[[np.ndarray], np.ndarray]
"""Maps an observation batch (n, 12) float32 to P1 actions (n,) int (0 FWD, 1 L, 2 R)."""

FWD, LEFT, RIGHT = 0, 1, 2


def scripted_actions(obs: np.ndarray, *, turn_deg: float = 30.0) -> np.ndarray:
    """L while the user is more than half a turn to the left, R to the right, else FWD.

    Half a turn is the tolerance a 30-deg turn can always bring alpha within, so the robot
    never oscillates between L and R.
    """
    alpha = np.asarray(obs)[..., 1]
    tol = np.float32(np.deg2rad(turn_deg) / 2)
    return np.where(alpha > tol, LEFT, np.where(alpha < -tol, RIGHT, FWD)).astype(np.int64)


def resolve_navigator(navigator: str | Navigator, cfg: SimConfig) -> Navigator:
    """``"scripted"`` or a callable."""
    if callable(navigator):
        return navigator
    if navigator == "scripted":
        turn = cfg.turn_deg
        return lambda obs: scripted_actions(obs, turn_deg=turn)
    raise ValueError(f"navigator: expected 'scripted' or a callable obs -> actions, got {navigator!r}")
