"""The training-curve figure: a long, noisy curve shows its trend, a short one its points."""

from __future__ import annotations

import numpy as np
from approach_rl import plotting
from approach_rl.policy import curves


def _drawn(monkeypatch, tmp_path, n: int):
    seen = {}
    monkeypatch.setattr(plotting, "save", lambda fig, target, **_: seen.setdefault("fig", fig) and target)
    rng = np.random.default_rng(0)
    rows = [{"update": i, "episodes": 512 * (i + 1), "success_rate": float(rng.random()),
             "mean_return": float(i), "mean_length": 1.0, "entropy": 1.0} for i in range(n)]
    curves.write_png(rows, tmp_path / "c.png", "P2")
    return rows, {line.get_label(): line for line in seen["fig"].axes[0].get_lines()}


def test_a_long_curve_draws_the_trailing_mean_of_its_updates(monkeypatch, tmp_path):
    rows, lines = _drawn(monkeypatch, tmp_path, 500)
    window = 500 // curves.SMOOTH_PARTS
    trail = lines[f"mean of the last {window} updates"].get_ydata()
    ys = np.array([r["success_rate"] for r in rows])
    assert np.isclose(trail[-1], ys[-window:].mean())
    assert np.isclose(trail[2], ys[:3].mean())  # before a full window: the mean so far
    assert np.isclose(lines["mean so far (the paper's count)"].get_ydata()[-1], ys.mean())


def test_a_short_curve_draws_its_updates_only(monkeypatch, tmp_path):
    _, lines = _drawn(monkeypatch, tmp_path, 88)  # P1's default count of updates
    assert not any(label.startswith("mean of the last") for label in lines)
    assert "per update" in lines
