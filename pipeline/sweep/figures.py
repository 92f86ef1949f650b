"""The sweep's figures: the trade-off (where each variant's P2 lands between distance and
disengagement, next to the paper's Table 4 points) and the per-key effects (each swept key's
values against the headline metrics, averaged over every other key and seed)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from approach_rl import plotting
from approach_rl.evaluate import paper
from approach_rl.stats import mean_ci

EFFECTS = (("p1_success_rate_pct", "P1 success (%)"), ("p1p2_success_rate_pct", "P1+P2 success (%)"),
           ("impact_pct", "Impact (%)"), ("p2_share_lookup_to_bayes", "P2 share, lookup to Bayes"))
"""The metrics on the effect plot's rows."""


def tradeoff(agg: list[dict[str, Any]], target: Path, swept: list[str] | None = None) -> Path:
    """Each grid point's P2 mean distance against mean disengagement, numbered, with a key of
    its swept values under the plot (two points at one place stay readable), hollow where a
    seed failed or was not evaluated (a mean over fewer seeds)."""
    pts = [r for r in agg if r.get("p2_mean_distance_m") is not None]
    keyed = bool(swept) and len(pts) > 1
    fig, ax = plotting.subplots(figsize=(6.4, 4.8 + (0.17 * len(pts) if keyed else 0)))
    if pts:
        xs, ys = [r["p2_mean_distance_m"] for r in pts], [r["p2_mean_disengagement"] for r in pts]
        full = [r.get("status", "ok") == "ok" for r in pts]
        rates = [r["p1p2_success_rate_pct"] for r in pts]
        low = min(rates)
        sc = ax.scatter(xs, ys, c=rates, cmap="viridis", s=60, vmin=min(low, 99.0), vmax=100.0,
                        label="sweep variants (P2, mean over seeds)")
        if not all(full):
            ax.scatter([x for x, f in zip(xs, full, strict=True) if not f],
                       [y for y, f in zip(ys, full, strict=True) if not f],
                       s=110, facecolors="none", edgecolors="black", label="a seed failed or not evaluated")
        if keyed:
            key = "\n".join(f"{n}: " + ", ".join(f"{k.rsplit('.', 1)[-1]} = {r.get(k)}" for k in swept)
                            for n, r in enumerate(pts, start=1))
            fig.text(0.02, 0.0, key, fontsize=7, va="top", family="monospace")
        fig.colorbar(sc, ax=ax, label="P1+P2 success rate (%)")
    paper_rows = paper.table_rows("table4")
    for row in paper_rows.values():
        ax.scatter(row["mean_distance_m"], row["mean_disengagement"], marker="x", color="grey")
    ax.set_xlabel("mean final distance (m)")
    ax.set_ylabel("mean disengagement")
    ax.set_title("Distance against disengagement")
    if pts:
        ax.legend(loc="best", fontsize=7)
    # numbered after the legend is placed, so no number sits under it
    numbered = list(zip(xs, ys, strict=True)) if keyed else []
    plotting.label_points(
        ax, numbered + [(r["mean_distance_m"], r["mean_disengagement"]) for r in paper_rows.values()],
        [str(n) for n in range(1, len(numbered) + 1)] + [f"paper {label}" for label in paper_rows],
        colors=["black"] * len(numbered) + ["grey"] * len(paper_rows), fontsize=7)
    return plotting.save(fig, target, dpi=120)


def effects(per_seed: list[dict[str, Any]], swept: list[str], target: Path) -> Path:
    """One column per swept key, one row per metric: for each value of the key, the mean over
    every variant and seed that has it, with its 95% interval. A marginal view: an effect that
    depends on another key shows as a wide interval, read the summary table for the cells."""
    ok = [r for r in per_seed if r.get("status") == "ok"]
    fig, axes = plotting.subplots(len(EFFECTS), len(swept), figsize=(2.6 * len(swept) + 0.8, 1.9 * len(EFFECTS)),
                             squeeze=False, sharey="row")
    for j, key in enumerate(swept):
        # keyed by their JSON text: a list value ([0.5, 1.0]) is not hashable
        values = list({json.dumps(r[key], sort_keys=True): r[key] for r in ok}.values())
        for i, (metric, label) in enumerate(EFFECTS):
            ax = axes[i][j]
            for x, v in enumerate(values):
                ys = [r[metric] for r in ok if r[key] == v and r.get(metric) is not None]
                mean, lo, hi = mean_ci(ys, rate=metric.endswith("_pct"))  # 0-100, as the summary's
                if ys:
                    ax.scatter([x] * len(ys), ys, s=8, color="lightgrey", zorder=1)
                    err = [[mean - lo], [hi - mean]] if lo == lo else None  # nan: one value
                    ax.errorbar([x], [mean], yerr=err, fmt="o", color="C0", capsize=3, zorder=2)
            ax.set_xticks(range(len(values)), [str(v) for v in values], fontsize=7)
            ax.set_xlim(-0.5, len(values) - 0.5)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            if i == 0:
                ax.set_title(key, fontsize=8)
            ax.tick_params(axis="y", labelsize=7)
    # a marginal view: where keys go together ([[cases]]), one key's column shows the other's
    # effect too, and the bar is a spread over unlike variants, not a sampling interval
    fig.suptitle("Mean over the runs with each value of a swept key (grey: each run; bar: t interval over "
                 "those runs, a spread over variants).\nKeys swept together ([[cases]]) show each "
                 "other's effect: read the summary table for the cells", fontsize=9)
    fig.tight_layout()
    return plotting.save(fig, target, dpi=120)
