"""Training curves: CSV and PNG in reports/policy/, TensorBoard when it is installed."""

from __future__ import annotations

import csv
import importlib.util
from itertools import accumulate
from pathlib import Path

from approach_rl import atomic, plotting
from approach_rl.console import log

PANELS = (
    ("success_rate", "success rate"),
    ("mean_return", "mean return"),
    ("mean_length", "episode length (steps)"),
    ("entropy", "policy entropy (nats)"),
)


SMOOTH_FROM = 200
"""Curves of at least this many updates also draw a trailing mean (P2's 4,688; P1's 88 do not)."""
SMOOTH_PARTS = 50
"""The trailing mean spans 1/50 of the updates: P2's 4,688 give 93, enough to show a trend
that the per-update noise hides, short enough to show a late rise."""


def write_csv(curve: list[dict[str, float]], target: Path) -> Path:
    with atomic.atomic_path(target) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            if curve:
                w = csv.DictWriter(f, fieldnames=list(curve[0]))
                w.writeheader()
                w.writerows(curve)
    return target


def write_png(curve: list[dict[str, float]], target: Path, title: str,
              paper_success: float | None = None) -> Path:
    """The curves, one panel each; the success panel also draws the running mean over every
    training episode so far (the paper's count, the headline's training figure) and, given
    ``paper_success`` (a fraction), the paper's figure for that count."""
    # a panel whose curve cannot move says nothing (P2's episodes are one step long)
    panels = [(k, label) for k, label in PANELS if len({r[k] for r in curve}) > 1 or k != "mean_length"]
    # two by two where there are four: four in a row came out ~1,760 px wide, its text
    # unreadable once a report scales it to a page
    cols = 2 if len(panels) == 4 else len(panels)
    fig, axes = plotting.subplots(len(panels) // cols, cols, figsize=(4 * cols, 3.2 * (len(panels) // cols)),
                                  squeeze=False)
    x = [r["episodes"] for r in curve]
    window = len(curve) // SMOOTH_PARTS if len(curve) >= SMOOTH_FROM else 0
    for ax, (key, label) in zip(axes.flat, panels, strict=True):
        ys = [r[key] for r in curve]
        if window > 1:
            # P2's thousands of noisy updates are a solid band: the trailing mean shows the trend
            ax.plot(x, ys, lw=0.6, alpha=0.35, color="tab:blue", label="per update")
            sums = [0.0, *accumulate(ys)]
            trail = [(sums[i + 1] - sums[max(0, i + 1 - window)]) / min(i + 1, window) for i in range(len(ys))]
            ax.plot(x, trail, lw=1.4, color="tab:blue", label=f"mean of the last {window} updates")
        else:
            ax.plot(x, ys, lw=1.2, label="per update")
        if key == "success_rate":
            # cumulative, not a sum per row: P2's 4,688 rows made the quadratic form cost 3 s
            running = [s / (i + 1) for i, s in enumerate(accumulate(r["success_rate"] for r in curve))]
            ax.plot(x, running, lw=1.0, ls="--", color="black", label="mean so far (the paper's count)")
            if paper_success is not None:
                ax.axhline(paper_success, ls=":", color="tab:red", lw=1.0,
                           label=f"paper: {paper_success:.2%} over its training episodes")
            ax.legend(fontsize=7, loc="lower right")
            if any(r.get("epsilon", 0) > 0 for r in curve):
                label = "success rate (training episodes, exploring)"
        ax.set_xlabel("episodes")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))  # 1e6, not 1000000 run together
        ax.xaxis.get_major_locator().set_params(nbins=5)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return plotting.save(fig, target, tight=False)


def write_tensorboard(curve: list[dict[str, float]], log_dir: Path) -> Path | None:
    """One scalar per curve column under ``charts/``; a no-op without tensorboard."""
    if importlib.util.find_spec("tensorboard") is None:
        log.debug("tensorboard not installed: no event files written")
        return None
    from torch.utils.tensorboard import SummaryWriter

    with SummaryWriter(log_dir=str(log_dir)) as writer:
        for row in curve:
            for key, value in row.items():
                if key not in ("update", "episodes"):
                    writer.add_scalar(f"charts/{key}", value, int(row["episodes"]))
    return log_dir
