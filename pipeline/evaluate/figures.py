"""The report's own figures (matplotlib, no display): Fig. 4, proxemics, end reasons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from approach_rl import plotting
from approach_rl.evaluate.markdown import percent
from approach_rl.evaluate.schema import ZONES_M, ls
from approach_rl.stats import mean_ci

FEW_EPISODES = 10
"""Fig. 4 draws a mean over fewer episodes than this hatched and pale: one or two episodes
make a bar as tall as a thousand do, and its sd is missing or meaningless."""


def plot_fig4(fig4: pd.DataFrame, target: Path, steps_m: tuple[float, ...] | None = None,
              reading: str | None = None) -> Path:
    """Like the paper's Fig. 4: per activity, one bar per P2 action, three panels; ``steps_m``
    (``[sim] last_steps_m``) names each action by its size in the legend; ``reading`` (the
    ``r2_form`` P2 was trained under) goes in the title, so a copied figure still says it.
    Frequencies carry their Wilson interval; the bars of an action taken in fewer than
    :data:`FEW_EPISODES` episodes are hatched. The steps are ordered sizes, so their colours
    run along one ordered (colour-blind safe) scale."""
    data = fig4[fig4["activity"] != "All"]
    acts = list(dict.fromkeys(data["activity"]))
    fig, axes = plotting.subplots(1, 3, figsize=(13, 3.6))
    actions = sorted(set(data["action"]))
    width = 0.8 / max(1, len(actions))
    x = np.arange(len(acts))
    thin_any = False
    for a in actions:
        sub = data[data["action"] == a].set_index("activity").reindex(acts)
        off = x + (a - (len(actions) - 1) / 2) * width
        label = f"{a}: {steps_m[a]:g} m" if steps_m is not None and a < len(steps_m) else f"last step {a}"
        freq = sub["freq_pct"].to_numpy(float)
        # clipped: at 0% or 100% the interval's edge and the share differ by a rounding step
        ci = np.clip(np.nan_to_num([freq - sub["freq_pct_lo"].to_numpy(float),
                                    sub["freq_pct_hi"].to_numpy(float) - freq]), 0.0, None)
        color = plotting.ordered_color(a, len(actions))
        bars = axes[0].bar(off, freq, width, label=label, yerr=ci, capsize=2, error_kw={"lw": 0.7},
                           color=color)
        episodes = sub["episodes"].fillna(0).to_numpy()
        thin = (episodes > 0) & (episodes < FEW_EPISODES)  # 0 episodes: no bar to hatch
        thin_any |= bool(thin.any())
        drawn_all = [bars]
        for ax, col, err in ((axes[1], "mean_distance_m", sub["sd_distance_m"].fillna(0)),
                             (axes[2], "mean_pred_prob", None)):
            drawn_all.append(ax.bar(off, sub[col], width, yerr=err, capsize=2 if err is not None else 0,
                                    color=color))
        for drawn in drawn_all:
            for patch, few in zip(drawn.patches, thin, strict=True):
                if few:
                    patch.set_alpha(0.35)
                    patch.set_hatch("///")
    for ax, title in zip(axes, ("Freq (%), 95% CI", "Dist (m), mean +- sd", "Pred Prob (A)"), strict=True):
        ax.set_xticks(x, acts)
        ax.set_title(title)
    # below the panels: inside the first one it covered the tallest bars
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, title="P2's last step" if steps_m is not None else
               "P2's action (0 = stay; [sim] last_steps_m gives the sizes)",
               fontsize=8, loc="lower center", ncol=len(labels), bbox_to_anchor=(0.5, -0.12))
    note = f"; hatched: fewer than {FEW_EPISODES} episodes" if thin_any else ""
    trained = f"; P2 trained with r2_form = {reading}" if reading else ""
    fig.suptitle(f"P2's last step per activity (successful episodes{note}{trained})", y=1.04)
    return plotting.save(fig, target)


def plot_table4(t4: pd.DataFrame, episodes: pd.DataFrame, target: Path, level: float = 0.95) -> Path:
    """Table 4 as the trade-off the paper argues (Sect. 4.4): each last-step method's mean final
    distance, as its change from always staying (row ``0``), against its mean disengagement;
    the distance interval is the paired one (every method steps from the same hand-overs), the
    disengagement one the table's. Each point names the method and the share of its last steps
    that succeeded. The paper's rows are hollow, on the same change-from-row-0 basis: its row 0
    ends at another distance than its Table 3's P1, so only the changes compare."""
    fig, ax = plotting.subplots(1, 1, figsize=(8, 5))
    rows = t4.set_index(t4["last_step"].astype(str))
    paper_base = rows.loc["0"].get("paper_mean_distance_m")
    handed = episodes["p1_success"].to_numpy(bool)
    stay = episodes[ls("0", "distance_m")].to_numpy(float)[handed]
    ours: dict[tuple[float, float, str], list[str]] = {}
    paper_pts: list[tuple[float, float]] = []
    paper_names: list[str] = []
    for name, r in rows.iterrows():
        dx, lo, hi = mean_ci(episodes[ls(name, "distance_m")].to_numpy(float)[handed] - stay, level)
        xerr = None if not np.isfinite(lo) or hi - lo == 0 else [[dx - lo], [hi - dx]]  # row 0: exactly 0
        ax.errorbar(dx, r["mean_disengagement"], fmt="o", color="tab:blue", ms=5, capsize=2, lw=0.8,
                    xerr=xerr, yerr=[[r["mean_disengagement"] - r["mean_disengagement_lo"]],
                                     [r["mean_disengagement_hi"] - r["mean_disengagement"]]])
        # rows that end exactly alike (the Bayes rule where it knows the activity: the oracle)
        # share one point and one label
        ours.setdefault((dx, r["mean_disengagement"], percent(r["last_step_success_rate_pct"])), []).append(name)
        if pd.notna(r.get("paper_mean_distance_m")) and pd.notna(paper_base):
            px = r["paper_mean_distance_m"] - paper_base
            ax.plot(px, r["paper_mean_disengagement"], "o", mfc="none", color="tab:red", ms=6)
            paper_pts.append((px, r["paper_mean_disengagement"]))
            paper_names.append(f"paper {name}")
    ax.plot([], [], "o", color="tab:blue", label="ours, 95% CI, paired in distance, most within the dots (last-step success in brackets)")
    ax.plot([], [], "o", mfc="none", color="tab:red", label="the paper's Table 4")
    ax.axvline(0.0, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("mean final distance minus always staying's (m): left is closer")
    ax.set_ylabel("mean disengagement (higher: the user less drawn to the robot)")
    ax.set_title("Table 4: how close each last step ends against how little it distracts", fontsize=10)
    # under the axes: inside, it covered the paper's lowest point wherever it went
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    ax.grid(alpha=0.3)
    plotting.label_points(ax, [(x, y) for x, y, _ in ours] + paper_pts,
                          [f"{' = '.join(names)} ({rate}%)" for (_, _, rate), names in ours.items()] + paper_names,
                          colors=["black"] * len(ours) + ["tab:red"] * len(paper_pts))
    return plotting.save(fig, target)


def plot_proxemics(prox: pd.DataFrame, target: Path) -> Path:
    """Share of steps per proxemic zone, per activity (P1+P2): zones from near to far along one
    ordered colour scale, the legend in the stacks' order. (The end reasons are a table: a few
    failures in 9,000 do not show in a 100% stack.)"""
    fig, ax = plotting.subplots(1, 1, figsize=(8, 3.8))
    labels = list(prox["activity"])
    bottom = np.zeros(len(labels))
    for i, (zone, (lo, hi)) in enumerate(ZONES_M.items()):
        v = prox[f"share_{zone}_pct"].to_numpy(float)
        edge = f"{lo:g}-{hi:g} m" if np.isfinite(hi) else f"> {lo:g} m"
        ax.bar(labels, v, bottom=bottom, label=f"{zone} ({edge})", color=plotting.ordered_color(i, len(ZONES_M)))
        bottom += np.nan_to_num(v)
    ax.set_ylabel("share of steps (%)")
    # beside the bars, not on them: the stacks reach 100%; top to bottom as the stack
    handles, names = ax.get_legend_handles_labels()
    ax.legend(handles[::-1], names[::-1], fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title("Where the robot stood (P1+P2)")
    fig.tight_layout()
    return plotting.save(fig, target)


def robot_path(letters: str, last_step_m: float, *, actions: dict[str, tuple[float, float]]) -> np.ndarray:
    """(k, 2) robot positions from the origin, heading +x, replaying P1's action letters
    (``SimConfig.actions``: move, then turn, > 0 counter-clockwise) and P2's step."""
    by_letter = {name[0]: (move, np.deg2rad(turn)) for name, (move, turn) in actions.items()}
    x = y = heading = 0.0
    pts = [(x, y)]
    for a in letters:
        move, turn = by_letter[a]
        if move:
            x, y = x + move * np.cos(heading), y + move * np.sin(heading)
            pts.append((x, y))
        heading += turn
    if last_step_m > 0:
        pts.append((x + last_step_m * np.cos(heading), y + last_step_m * np.sin(heading)))
    return np.asarray(pts)


def plot_trajectories(examples: list[dict], *, sim_cfg, user_model, target: Path) -> Path:
    """Like the paper's Figs. 2-3: the robot's path, the user's shoulders and facing, and the
    stopping-range annulus (success region) around the user."""
    k = max(1, len(examples))
    cols = min(3, k)
    rows = int(np.ceil(k / cols))
    fig, axes = plotting.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for ax in axes.flat[k:]:
        ax.axis("off")
    for ax, ex in zip(axes.flat, examples, strict=False):
        o = np.asarray(ex["start_obs"], dtype=float)
        rs, lsh = o[2:4], o[4:6]
        centre = (rs + lsh) / 2
        step = 0.0 if ex["p2_action"] is None else float(sim_cfg.last_steps_m[ex["p2_action"]])
        # P1's path and P2's step drawn apart: where P1 handed over is what the report is about
        path = robot_path(ex["p1_actions"], 0.0, actions=sim_cfg.actions)
        whole = robot_path(ex["p1_actions"], step, actions=sim_cfg.actions)
        lo, hi = user_model.activities[ex["activity"]].stopping_range_m
        theta = np.linspace(0, 2 * np.pi, 200)
        ring = np.concatenate([np.c_[hi * np.cos(theta), hi * np.sin(theta)],
                               np.c_[lo * np.cos(theta[::-1]), lo * np.sin(theta[::-1])]])
        ax.fill(centre[0] + ring[:, 0], centre[1] + ring[:, 1], color="orange", alpha=0.3, lw=0,
                label="stopping range (inside it: too close)")
        ax.plot(path[:, 0], path[:, 1], "k--", marker=".", label="P1's path")
        ax.plot(*path[0], "bs", label="robot start")
        ax.plot(*path[-1], "kD", markersize=5, label="P1 hands over")
        if step > 0:
            ax.plot(whole[-2:, 0], whole[-2:, 1], "-", color="tab:green", lw=2.5, label="P2's last step")
        ax.plot([rs[0], lsh[0]], [rs[1], lsh[1]], "r-", lw=3, label="shoulders")
        side = lsh - rs
        facing = np.array([side[1], -side[0]]) / max(np.linalg.norm(side), 1e-9)
        ax.annotate("", centre + 0.5 * facing, centre, arrowprops={"arrowstyle": "->", "color": "r"})
        ax.plot([], [], "r", marker=r"$\rightarrow$", ls="none", markersize=10, label="user's facing")
        ax.set_aspect("equal")
        ax.set_xlabel("x, ahead of the robot's start (m)", fontsize=9)
        ax.set_ylabel("y, to its left (m)", fontsize=9)
        p2 = f", P2 step {step:g} m" if ex["p2_action"] is not None else ""
        ax.set_title(f"{ex['activity']}: {ex['end_reason']}{p2}", fontsize=10)
    # below the panels: inside one it covered that episode's path
    handles, names = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, names, fontsize=9, loc="lower center", ncol=4, bbox_to_anchor=(0.5, -0.06))
    fig.suptitle("The first successful test episode of each activity (a failure where none "
                 "succeeded): P1, then P2's step; robot starting at (0, 0) facing +x")
    fig.tight_layout(rect=(0, 0, 1, 0.96))  # the axis labels must not run into the next row's titles
    return plotting.save(fig, target)
