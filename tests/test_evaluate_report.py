from __future__ import annotations

import csv
import json

import pytest
from _fake_episodes import fake_episodes
from approach_rl import ACTIVITIES, PAPER_CITATION, config
from approach_rl.errors import ConfigError
from approach_rl.evaluate import report
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.markdown import md_table
from approach_rl.evaluate.stage import TABLES
from approach_rl.paths import Paths


@pytest.fixture
def paths(tmp_path) -> Paths:
    return Paths(raw=tmp_path / "raw", processed=tmp_path / "processed",
                 models=tmp_path / "models", reports=tmp_path / "reports")


def _first_column(path):
    with open(path, newline="") as f:
        return [row[0] for row in csv.reader(f)]


def test_every_table_as_csv_and_json_with_paper_labels(paths):
    cfg = EvaluateConfig(figures=("fig4", "proxemics"), html=True)
    rep = report.write_report(fake_episodes(300), cfg=cfg, paths=paths)
    tdir = paths.reports / "tables"
    for name in TABLES:
        assert (tdir / f"{name}.csv").exists() and (tdir / f"{name}.json").exists()
    assert _first_column(tdir / "table3.csv") == ["activity", "All", *ACTIVITIES]
    assert _first_column(tdir / "table4.csv") == ["last_step", "Random", "0", "1", "2", "3",
                                                   "Lookup", "Lookup+d", "P2", "P2 sampled", "Bayes", "Oracle"]
    rows = json.loads((tdir / "table3.json").read_text())
    assert rows[0]["activity"] == "All" and rows[0]["paper_p1_success_rate_pct"] == 82.11
    # the paper's Table 3 counts its training episodes: no diff against our test episodes
    assert not [k for k in rows[0] if k.startswith("diff_")]
    assert rows[0]["paper_p1_mean_distance_m"] == 2.63
    episodes = list(csv.DictReader(open(tdir / "episodes.csv")))
    assert len(episodes) == 300
    assert {"activity", "start_d_m", "p1_actions", "p1_end_reason", "ls_p2_distance_m",
            "ls_p2_disengagement", "ls_p2_A"} <= set(episodes[0])
    head = json.loads((tdir / "headline.json").read_text())
    assert head["episodes"] == 300 == rep.headline["episodes"]
    md = (paths.reports / "report.md").read_text()
    for section in ("## Table 3", "## Table 4", "## Fig. 4", "## Fig. 3", "## Proxemics",
                    "## End reasons", "## Configuration"):
        assert section in md
    assert PAPER_CITATION in md
    # our test rates beside the paper's test-set figures, Table 3's and the training count beside
    assert "| 84.19 (Table 4, \"0\": P1 on its test episodes) |" in md and "77.41 (Table 4, P2); Table 3: 82.46" in md
    assert "| 82.11 (Table 3 and Sect. 4.2) |" in md and "scripted navigator on the same episodes" in md
    assert "so its values stand beside ours with no `diff`" in md and "(84.19% for P1, 77.41% for P1+P2)" in md
    assert "generated demo data" not in md  # these fake episodes have no synth marker
    assert "train-ar and train-policy left no" in md  # this folder has no recognizer reports
    assert "figures/fig4.png" in md and (paths.reports / "figures" / "fig4.png").exists()
    assert "<table>" in (paths.reports / "report.html").read_text()
    # each share with its interval, and a reader told what one seed's intervals leave out
    share, lo, hi = (head[f"p2_share_lookup_to_bayes{s}"] for s in ("", "_lo", "_hi"))
    assert f"| {share:.3f} [{lo:.3f}, {hi:.3f}] |" in md
    assert "here one trained policy each, so the intervals cover the test episodes only" in md
    assert "torch " in md and "`[sim] p2_failure_reward = null` is the form's default: -0.5 under `product`" in md


def test_report_links_other_stages_figures(paths):
    (paths.reports / "policy").mkdir(parents=True)
    (paths.reports / "policy" / "p1_curves.png").write_bytes(b"png")
    (paths.reports / "ar").mkdir(parents=True)
    (paths.reports / "ar" / "confusion_wearable_grouped.png").write_bytes(b"png")
    (paths.reports / "ar" / "metrics.json").write_text(json.dumps(
        {"wearable": {"grouped": {"accuracy_mean": 0.95, "accuracy_std": 0.01, "macro_f1": 0.9,
                                  "n_windows": 100, "n_participants": 4}}}))
    report.write_report(fake_episodes(50), cfg=EvaluateConfig(figures=(), html=False),
                        paths=paths)
    md = (paths.reports / "report.md").read_text()
    assert "(policy/p1_curves.png)" not in md  # training_curves not selected
    report.write_report(fake_episodes(50), paths=paths,
                        cfg=EvaluateConfig(figures=("training_curves", "confusion"), html=False))
    md = (paths.reports / "report.md").read_text()
    assert "(policy/p1_curves.png)" in md and "(ar/confusion_wearable_grouped.png)" in md
    assert "| wearable | grouped | 95.00 +- 1.00 |" in md
    assert not (paths.reports / "report.html").exists()


def test_md_table_merges_intervals_and_signs_differences():
    import pandas as pd

    df = pd.DataFrame({"activity": ["All"], "x_pct": [80.0], "x_pct_lo": [70.0],
                       "x_pct_hi": [90.0], "paper_x_pct": [82.11], "diff_x_pct": [-2.11]})
    text = md_table(df)
    assert "| All | 80.0 [70.0, 90.0] | 82.11 | -2.1 |" in text


def test_config_validation():
    with pytest.raises(ConfigError, match="figures: unknown nope"):
        config.build(EvaluateConfig, {"figures": ["nope"]}, where="evaluate")
    with pytest.raises(ConfigError, match="confidence_level"):
        config.build(EvaluateConfig, {"confidence_level": 1.5}, where="evaluate")


def test_a_rate_short_of_100_percent_never_prints_as_100():
    from approach_rl.evaluate.markdown import percent

    assert percent(100 * 8998 / 9000) == "99.98"  # two failures in 9,000
    assert percent(100.0) == "100.0" and percent(90.84) == "90.8"
    assert percent(100 * 2 / 9000) == "0.02" and percent(None) == "n/a"


def test_tables_print_a_rate_short_of_100_percent_as_such():
    """One failed last step in 9,000 rounds to 100.0 at Table 3's one decimal: the cell and
    its interval take the decimals that show it; rows of different figures keep their own."""
    import pandas as pd

    df = pd.DataFrame({"activity": ["All", "PC"], "x_pct": [100 * 8999 / 9000, 100.0],
                       "x_pct_lo": [99.94, 99.7], "x_pct_hi": [100.0, 100.0]})
    assert md_table(df).splitlines()[2:] == ["| All | 99.99 [99.94, 100.00] |", "| PC | 100.0 [99.7, 100.0] |"]
    rows = pd.DataFrame({"figure": ["rate (%)", "share"], "paper": [77.41, float("nan")], "p": [99.989, 0.95123]})
    rows.attrs["row_digits"] = [2, 3]
    assert md_table(rows).splitlines()[2:] == ["| rate (%) | 77.41 | 99.99 |", "| share |  | 0.951 |"]


def test_confidence_level_sets_every_interval(tmp_path):
    df = fake_episodes(300)
    widths = {}
    for level in (0.9, 0.99):
        p = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed",
                  models=tmp_path / "models", reports=tmp_path / f"reports{level}")
        report.write_report(df, cfg=EvaluateConfig(figures=(), confidence_level=level), paths=p)
        row = json.loads((p.reports / "tables" / "table3.json").read_text())[0]
        widths[level] = (row["p1_success_rate_pct_hi"] - row["p1_success_rate_pct_lo"],
                         row["p1_mean_distance_m_hi"] - row["p1_mean_distance_m_lo"])
    assert widths[0.9][0] < widths[0.99][0] and widths[0.9][1] < widths[0.99][1]
