"""The report's own figures (matplotlib, no display): Fig. 4, proxemics, end reasons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from approach_rl import atomic
from approach_rl.evaluate.schema import ZONES_M


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save(fig, target: Path) -> Path:
    with atomic.atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    _plt().close(fig)
    return target


def plot_fig4(fig4: pd.DataFrame, target: Path) -> Path:
    """Like the paper's Fig. 4: per activity, one bar per P2 action, three panels."""
    plt = _plt()
    data = fig4[fig4["activity"] != "All"]
    acts = list(dict.fromkeys(data["activity"]))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    width = 0.2
    x = np.arange(len(acts))
    for a in range(4):
        sub = data[data["action"] == a].set_index("activity").reindex(acts)
        off = x + (a - 1.5) * width
        label = f"{(0.0, 0.3, 0.6, 0.9)[a]:.1f} m"
        axes[0].bar(off, sub["freq_pct"], width, label=label)
        axes[1].bar(off, sub["mean_distance_m"], width, yerr=sub["sd_distance_m"].fillna(0),
                    capsize=2)
        axes[2].bar(off, sub["mean_pred_prob"], width)
    for ax, title in zip(axes, ("Freq (%)", "Dist (m), mean +- sd", "Pred Prob (A)")):
        ax.set_xticks(x, acts)
        ax.set_title(title)
    axes[0].legend(title="last step", fontsize=8)
    fig.suptitle("P2's last step per activity (successful episodes)")
    return save(fig, target)


def plot_proxemics(prox: pd.DataFrame, reasons: pd.DataFrame, target: Path) -> Path:
    """Share of steps per proxemic zone, and how episodes ended, per activity (P1+P2)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    labels = list(prox["activity"])
    bottom = np.zeros(len(labels))
    for zone, (lo, hi) in ZONES_M.items():
        v = prox[f"share_{zone}_pct"].to_numpy(float)
        edge = f"{lo:g}-{hi:g} m" if np.isfinite(hi) else f"> {lo:g} m"
        axes[0].bar(labels, v, bottom=bottom, label=f"{zone} ({edge})")
        bottom += np.nan_to_num(v)
    axes[0].set_ylabel("share of steps (%)")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Where the robot stood (P1+P2)")
    sub = reasons[reasons["system"] == "P1+P2"]
    bottom = np.zeros(len(sub))
    for col in [c for c in sub.columns if c.endswith("_pct") and not c.endswith(("_lo", "_hi"))]:
        v = sub[col].to_numpy(float)
        axes[1].bar(list(sub["activity"]), v, bottom=bottom, label=col[: -len("_pct")])
        bottom += np.nan_to_num(v)
    axes[1].set_ylabel("episodes (%)")
    axes[1].legend(fontsize=8)
    axes[1].set_title("End reasons (P1+P2)")
    return save(fig, target)
