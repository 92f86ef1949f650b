"""Fig. 4 must not let a bar over one or two episodes pass for a measured mean."""

from __future__ import annotations

import pandas as pd
from approach_rl import plotting
from approach_rl.evaluate import figures
from matplotlib.container import ErrorbarContainer


def _fig4_rows(episodes_of_action_3: int) -> pd.DataFrame:
    rows = []
    for act in ("PC", "TV"):
        counts = [40, 30, 30 - episodes_of_action_3, episodes_of_action_3]
        for a, k in enumerate(counts):
            rows.append({"activity": act, "action": a, "successes": 100, "episodes": k,
                         "freq_pct": float(k), "freq_pct_lo": k - 1.0, "freq_pct_hi": k + 2.0,
                         "mean_distance_m": 1.0 + a, "sd_distance_m": 0.1 if k > 1 else float("nan"),
                         "mean_pred_prob": 0.5})
    return pd.DataFrame(rows)


def _drawn(monkeypatch, tmp_path, df, reading=None):
    seen = {}

    def keep(fig, target, **_):
        seen["fig"] = fig
        return target

    monkeypatch.setattr(plotting, "save", keep)
    figures.plot_fig4(df, tmp_path / "fig4.png", (0.0, 0.3, 0.6, 0.9), reading=reading)
    return seen["fig"]


def test_fig4_hatches_bars_of_few_episodes(monkeypatch, tmp_path):
    fig = _drawn(monkeypatch, tmp_path, _fig4_rows(1))
    freq, dist, prob = fig.axes[:3]
    for ax in (dist, prob):
        hatched = [p for p in ax.patches if p.get_hatch()]
        # action 3 in both activities: 1 episode each
        assert len(hatched) == 2 and all(p.get_height() in (4.0, 0.5) for p in hatched)
    # the frequency bar of so few episodes too: its share is as uncertain as its mean
    assert len([p for p in freq.patches if p.get_hatch()]) == 2
    assert "hatched: fewer than 10 episodes" in fig._suptitle.get_text()
    # the frequencies carry their interval: one error bar per bar
    assert sum(isinstance(c, ErrorbarContainer) and c.has_yerr for c in freq.containers) == 4


def test_fig4_without_thin_bars_says_nothing_of_hatching(monkeypatch, tmp_path):
    fig = _drawn(monkeypatch, tmp_path, _fig4_rows(15))
    assert not any(p.get_hatch() for ax in fig.axes for p in ax.patches)
    assert "hatched" not in fig._suptitle.get_text()


def test_fig4_says_nothing_of_hatching_for_actions_never_taken(monkeypatch, tmp_path):
    # an action of 0 episodes draws no bar: the title must not announce a hatched one
    fig = _drawn(monkeypatch, tmp_path, _fig4_rows(0))
    assert "hatched" not in fig._suptitle.get_text()


def test_fig4_names_the_reading_p2_was_trained_under(monkeypatch, tmp_path):
    # fig4_literal.png had fig4.png's title: copied alone, it passed for the default P2
    fig = _drawn(monkeypatch, tmp_path, _fig4_rows(15), reading="literal")
    assert "P2 trained with r2_form = literal" in fig._suptitle.get_text()


def test_trajectories_draw_p2s_step_apart_from_p1s_path(monkeypatch, tmp_path):
    # P2's step was one more dot on P1's line: P1 seemed to drive deep into the range itself
    import numpy as np
    from approach_rl.sim.config import SimConfig
    from approach_rl.sim.user_model import UserModel

    seen = {}
    monkeypatch.setattr(plotting, "save", lambda fig, target, **_: seen.setdefault("fig", fig) and target)
    ex = {"activity": "Couch", "start_obs": [4.0, 0.0, 4.0, -0.2, 4.0, 0.2] + [0.0] * 6,
          "p1_actions": "FFFF", "p2_action": 3, "end_reason": "success"}
    figures.plot_trajectories([ex], sim_cfg=SimConfig(), user_model=UserModel.paper(), target=tmp_path / "t.png")
    ax = seen["fig"].axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert np.allclose(lines["P1's path"].get_xdata()[-1], 1.6)  # four 0.4 m moves
    assert np.allclose(lines["P2's last step"].get_xdata(), [1.6, 2.5])  # then 0.9 m
    assert "P2 step 0.9 m" in ax.get_title()


def test_table4_figure_puts_rows_on_the_change_from_always_staying(monkeypatch, tmp_path):
    from _fake_episodes import fake_episodes
    from approach_rl.evaluate import tables

    seen = {}
    monkeypatch.setattr(plotting, "save", lambda fig, target, **_: seen.setdefault("fig", fig) and target)
    df = fake_episodes(200)
    t4 = tables.table4(df)
    figures.plot_table4(t4, df, tmp_path / "t4.png")
    ax = seen["fig"].axes[0]
    # the annotated point of each name; rows that end exactly alike share a label "A = B (r%)"
    texts = {name: t.xy for t in ax.texts for name in t.get_text().split(" (")[0].split(" = ")}
    assert set(t4["last_step"].astype(str)) <= set(texts)  # every row named
    assert texts["0"][0] == 0.0  # always staying is the origin of the distance axis
    assert "paper 0" in texts and texts["paper 0"][0] == 0.0  # the paper's rows from its own row 0


def test_labels_of_points_that_end_alike_do_not_print_over_each_other(tmp_path):
    # Bayes, Oracle and P2 end within a few mm of each other: their labels used to overlap
    fig, ax = plotting.subplots(1, 1, figsize=(6, 4))
    points = [(0.0, 0.5), (0.0, 0.5), (0.001, 0.5), (0.5, 0.2), (1.0, 0.9)]
    ax.plot([p[0] for p in points], [p[1] for p in points], "o")
    drawn = plotting.label_points(ax, points, ["Bayes", "Oracle", "P2 (99.9%)", "paper 3", "edge"])
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in drawn]
    frame = ax.get_window_extent(renderer)
    assert [t.get_text() for t in drawn] == ["Bayes", "Oracle", "P2 (99.9%)", "paper 3", "edge"]
    assert [t.xy for t in drawn] == points  # each label still points at its own point
    for i, a in enumerate(boxes):
        assert frame.contains(a.x0, a.y0) and frame.contains(a.x1, a.y1)  # inside the axes
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)
    plotting.save(fig, tmp_path / "labels.png")
