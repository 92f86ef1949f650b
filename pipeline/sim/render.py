"""Pictures of episodes like the paper's Figs. 2 and 3: the robot's path, the user's
shoulders and facing, and the activity's stopping-range annulus."""

from __future__ import annotations

from typing import Any

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.sim.core import END_REASONS


def plot_episode(
    path: np.ndarray,
    user: tuple[float, float],
    facing: tuple[float, float],
    stopping_range_m: tuple[float, float],
    *,
    activity: int | None = None,
    end_reason: str = "",
    shoulder_width_m: float = 0.4,
    fov_deg: float = 55.0,
    ax: Any = None,
):
    """A matplotlib Figure of one episode, in the world frame (robot starts at the origin).

    ``path`` is (T, 3): robot x, y, heading (rad) after each step, the start first.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Wedge

    if ax is None:
        fig = Figure(figsize=(5, 5), dpi=80)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    cx, cy = user
    fx, fy = facing
    lo, hi = stopping_range_m
    ax.add_patch(Wedge((cx, cy), hi, 0, 360, width=hi - lo, color="tab:orange", alpha=0.35, label="stopping range"))
    hw = shoulder_width_m / 2
    ax.plot([cx + hw * fy, cx - hw * fy], [cy - hw * fx, cy + hw * fx], "-", color="tab:blue", lw=3)
    ax.plot([cx - hw * fy], [cy + hw * fx], "o", color="tab:blue", ms=5, label="user (L shoulder dot)")
    ax.annotate("", (cx + 0.5 * fx, cy + 0.5 * fy), (cx, cy), arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    ax.plot(path[:, 0], path[:, 1], "--", color="k", lw=1, label="robot path")
    x, y, th = path[-1]
    half = fov_deg / 2
    deg = np.rad2deg(th)
    ax.add_patch(Wedge((x, y), 1.0, deg - half, deg + half, color="tab:green", alpha=0.15))
    ax.plot([path[0, 0]], [path[0, 1]], "s", color="0.5", ms=6)
    ax.plot([x], [y], "s", color="k", ms=7)
    ax.annotate("", (x + 0.4 * np.cos(th), y + 0.4 * np.sin(th)), (x, y), arrowprops={"arrowstyle": "->"})
    pts = np.vstack([path[:, :2], [[cx - hi, cy - hi], [cx + hi, cy + hi]]])
    mn, mx = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    span = (mx - mn).max()
    mid = (mn + mx) / 2
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    name = ACTIVITIES[activity] if activity is not None else ""
    ax.set_title(" ".join(s for s in (name, f"{lo:g}-{hi:g} m", end_reason) if s))
    ax.legend(loc="upper left", fontsize=7)
    return fig


def plot_handover(world, state, result: dict[str, np.ndarray] | None = None, index: int = 0):
    """A LastStep episode in the robot's frame: the handover and, if taken, the last step."""
    x, y = float(state.x[index]), float(state.y[index])
    act = int(state.activity[index])
    path = [(0.0, 0.0, 0.0)]
    reason = ""
    if result is not None:
        moved = float(result["step_m"][index])
        path.append((moved, 0.0, 0.0))
        reason = END_REASONS[int(result["end_code"][index])]
    return plot_episode(
        np.array(path),
        (x, y),
        (float(state.fx[index]), float(state.fy[index])),
        (float(world.stop_lo[act]), float(world.stop_hi[act])),
        activity=act,
        end_reason=reason,
        shoulder_width_m=world.cfg.shoulder_width_m,
        fov_deg=world.cfg.fov_deg,
    )


def figure_to_array(fig) -> np.ndarray:
    """An (H, W, 3) uint8 image of a Figure (Agg canvas)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
