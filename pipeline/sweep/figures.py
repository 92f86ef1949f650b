"""The sweep's trade-off figure: where each variant's P2 lands between distance and disengagement,
next to the paper's Table 4 points."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from approach_rl import atomic
from approach_rl.evaluate import paper


def tradeoff(agg: list[dict[str, Any]], target: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    pts = [r for r in agg if r.get("p2_mean_distance_m") is not None]
    if pts:
        sc = ax.scatter([r["p2_mean_distance_m"] for r in pts], [r["p2_mean_disengagement"] for r in pts],
                        c=[r["p1p2_success_rate_pct"] for r in pts], cmap="viridis", s=60,
                        label="sweep variants (P2, mean over seeds)")
        fig.colorbar(sc, ax=ax, label="P1+P2 success rate (%)")
    for label, row in paper.table_rows("table4").items():
        ax.scatter(row["mean_distance_m"], row["mean_disengagement"], marker="x", color="grey")
        ax.annotate(f"paper {label}", (row["mean_distance_m"], row["mean_disengagement"]),
                    fontsize=7, color="grey", xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("mean final distance (m)")
    ax.set_ylabel("mean disengagement")
    ax.set_title("Distance against disengagement")
    if pts:
        ax.legend(loc="best", fontsize=7)
    with atomic.atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return target
