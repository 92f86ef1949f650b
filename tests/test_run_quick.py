"""`approach-rl run --quick` end to end, as CI runs it: every stage, the report, caching."""

from __future__ import annotations

import csv
import json

import pytest
from approach_rl import ACTIVITIES, runner
from approach_rl.cli.main import app
from typer.testing import CliRunner

cli = CliRunner()


def _ran(output: str) -> set[str]:
    return {name for name in (s.name for s in runner.STAGES)
            if any(line.startswith(f"│ {name} ") and "│ ran " in line
                   for line in output.splitlines())}


@pytest.mark.slow
def test_run_quick_end_to_end_then_cached_then_only_dependents(in_tmp):
    first = cli.invoke(app, ["run", "--quick"], terminal_width=200)
    assert first.exit_code == 0, first.output
    assert _ran(first.output) == {s.name for s in runner.STAGES}
    tables = in_tmp / "reports" / "tables"
    for name in ("table3", "table4", "fig4", "proxemics", "end_reasons"):
        assert (tables / f"{name}.csv").exists() and (tables / f"{name}.json").exists()
    assert [r[0] for r in csv.reader(open(tables / "table3.csv"))] == ["activity", "All",
                                                                       *ACTIVITIES]
    t4 = [r[0] for r in csv.reader(open(tables / "table4.csv"))]
    assert t4 == ["last_step", "Random", "0", "1", "2", "3", "P2", "Oracle"]
    head = json.loads((tables / "headline.json").read_text())
    assert head["episodes"] == runner.QUICK["evaluate"]["episodes"]
    assert "headline (ours vs the paper)" in first.output
    md = (in_tmp / "reports" / "report.md").read_text()
    assert "## Table 3" in md and "ar/confusion" in md and "policy/p1_curves.png" in md

    second = cli.invoke(app, ["run", "--quick"], terminal_width=200)
    assert second.exit_code == 0, second.output
    assert _ran(second.output) == set()
    assert "Nothing to do: every stage is up to date" in second.output

    (in_tmp / "approach-rl.toml").write_text("[evaluate]\nconfidence_level = 0.9\n")
    third = cli.invoke(app, ["run", "--quick"], terminal_width=200)
    assert third.exit_code == 0, third.output
    assert _ran(third.output) == {"evaluate"}

    (in_tmp / "approach-rl.toml").write_text(
        '[evaluate]\nconfidence_level = 0.9\n[sim]\nr2_form = "product"\n')
    fourth = cli.invoke(app, ["run", "--quick"], terminal_width=200)
    assert fourth.exit_code == 0, fourth.output
    ran = _ran(fourth.output)
    assert {"train-policy p2", "evaluate"} <= ran
    assert not ran & {"synth", "ingest", "train-ar", "derive-ranges"}
