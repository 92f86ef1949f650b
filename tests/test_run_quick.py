"""`approach-rl run --quick` end to end, as CI runs it: every stage, the report, caching."""

from __future__ import annotations

import csv
import json

import pytest
from approach_rl import ACTIVITIES, runner, settings
from approach_rl.cli.main import app
from conftest import copy_project
from typer.testing import CliRunner

# the first run is conftest's quick_race, shared with test_reliability_folder (one quick run
# fewer in the suite); it is built once only if both modules run on one xdist worker
pytestmark = pytest.mark.xdist_group("quick_project")

cli = CliRunner()
ALL = [s.name for s in runner.STAGES]


def _actions(res: runner.RunResult) -> dict[str, str]:
    return {o.stage: o.action for o in res.outcomes}


@pytest.mark.slow
def test_run_quick_end_to_end_then_cached_then_only_dependents(quick_race, tmp_path, monkeypatch):
    root, done = quick_race
    out = next(out for rc, out, _ in done if rc == 0)
    assert "headline (ours vs the paper)" in out
    in_tmp = copy_project(root / "p", tmp_path / "p")
    monkeypatch.chdir(in_tmp)
    tables = in_tmp / "reports" / "tables"
    for name in ("table3", "table4", "fig4", "proxemics", "end_reasons"):
        assert (tables / f"{name}.csv").exists() and (tables / f"{name}.json").exists()
    assert [r[0] for r in csv.reader(open(tables / "table3.csv"))] == ["activity", "All",
                                                                       *ACTIVITIES]
    t4 = [r[0] for r in csv.reader(open(tables / "table4.csv"))]
    assert t4 == ["last_step", "Random", "0", "1", "2", "3", "Lookup", "Lookup+d", "P2", "P2 sampled", "Bayes", "Oracle"]
    head = json.loads((tables / "headline.json").read_text())
    assert head["episodes"] == settings.QUICK["evaluate"]["episodes"]
    md = (in_tmp / "reports" / "report.md").read_text()
    assert "## Table 3" in md and "ar/confusion" in md and "policy/p1_curves.png" in md

    second = cli.invoke(app, ["run", "--quick"])
    assert second.exit_code == 0, second.output
    for name in ALL:
        assert f"{name}: up to date (nothing changed)" in second.output
    assert "Nothing to do: every stage is up to date" in second.output

    (in_tmp / "approach-rl.toml").write_text("[evaluate]\nconfidence_level = 0.9\n")
    third = runner.run(settings.load(quick=True))
    assert third.ran == ["evaluate"]
    assert _actions(third)["train-policy p2"] == "up to date"

    # a P2-only [sim] option: P1 and everything before it stay up to date (status is what
    # run consults, so this does not pay for re-training both P2 to see it)
    (in_tmp / "approach-rl.toml").write_text(
        '[evaluate]\nconfidence_level = 0.9\n[sim]\nr2_form = "literal"\n')
    stale = {s.stage.name for s in runner.status(settings.load(quick=True)) if not s.up_to_date}
    assert stale == {"train-policy p2", "train-policy p2-other", "evaluate"}
