from __future__ import annotations

import json

import pytest
from approach_rl import ACTIVITIES
from approach_rl import runner as pipeline
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from approach_rl.sim import derive
from approach_rl.sim.user_model import UserModel
from typer.testing import CliRunner

runner = CliRunner()


def _run(paths: Paths) -> UserModel:
    return pipeline.run_stage(derive.STAGE, Settings(), paths=paths).result


def _csv(path, rows):
    lines = ["participant,activity,distance_m,disengagement"] + [",".join(map(str, r)) for r in rows]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def _full_rows():
    rows = []
    for i, act in enumerate(ACTIVITIES):
        rows += [("p1", act, 1.5, 10 + i), ("p2", act, 1.5, 50 + i), ("p1", act, 2.5, 30), ("p2", act, 2.5, 90)]
    return rows


def test_ranges_from_a_small_csv(tmp_path):
    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed")
    _csv(paths.disengagement_csv, _full_rows() + [("p3", "Iron", 2.4, 100), ("p3", "Iron", 1.4, 0)])
    um = _run(paths)
    assert um.activities["PC"].near == (0.10, 0.50) and um.activities["PC"].far == (0.30, 0.90)
    assert um.activities["Iron"].near == (0.0, 0.54) and um.activities["Iron"].far == (0.30, 1.0)
    # thresholds and stopping ranges are the paper's
    assert um.activities["Iron"].stopping_range_m == (1.8, 3.0)
    assert UserModel.load(paths.user_model).activities == um.activities
    assert um.source == str(paths.disengagement_csv)


def test_without_csv_writes_the_paper_tables(tmp_path, monkeypatch):
    import approach_rl.sim.derive as derive

    said: list[str] = []
    monkeypatch.setattr(derive, "warn", said.append)
    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed")
    (tmp_path / "raw").mkdir()
    um = _run(paths)
    assert um.activities == UserModel.paper().activities
    assert json.loads(paths.user_model.read_text())["source"] == "paper"
    assert said == []
    # a raw folder that does not exist is most likely a mistyped --raw-dir: said, not silent
    _run(Paths(raw=tmp_path / "typo", processed=tmp_path / "processed2"))
    assert len(said) == 1 and f"the raw folder {tmp_path / 'typo'} does not exist" in said[0]


@pytest.mark.parametrize(
    "row, message",
    [
        (("p1", "Yoga", 1.5, 10), r"disengagement.csv:26: expected activity one of PC, .*got 'Yoga'"),
        (("p1", "PC", 1.5, 101), r"disengagement.csv:26: expected disengagement in 0-100, got '101'"),
        (("p1", "PC", 1.5, "high"), r"disengagement.csv:26: expected a number for disengagement"),
        (("p1", "PC", -1, 10), r"disengagement.csv:26: expected distance_m > 0"),
        # a third distance (or a unit slip) is not binned by the midpoint
        (("p1", "PC", 2.0, 10), r"disengagement.csv:26: expected distance_m within 0.25 m of \[sim\] "
                                r"near_recording_m = 1.5 or far_recording_m = 2.5 .*got '2.0'"),
        (("p1", "PC", 150, 10), r"disengagement.csv:26: expected distance_m within 0.25 m"),
    ],
)
def test_bad_rows_name_the_line(tmp_path, row, message):
    path = tmp_path / "disengagement.csv"
    _csv(path, _full_rows() + [row])
    with pytest.raises(InputError, match=message):
        derive.read_ranges(path, derive.SimConfig())


def test_empty_group_and_bad_header(tmp_path):
    path = tmp_path / "disengagement.csv"
    _csv(path, [r for r in _full_rows() if not (r[1] == "Couch" and r[2] == 2.5)])
    with pytest.raises(InputError, match=r"got none for Couch far \(2.5 m\)"):
        derive.read_ranges(path, derive.SimConfig())
    path.write_text("who,what\n")
    with pytest.raises(InputError, match="disengagement.csv:1: expected header"):
        derive.read_ranges(path, derive.SimConfig())


def test_cli_writes_then_skips(in_tmp):
    result = runner.invoke(app, ["derive-ranges"])
    assert result.exit_code == 0, result.output
    assert (in_tmp / "data/processed/user_model.json").exists()
    again = runner.invoke(app, ["derive-ranges"])
    assert "up to date" in again.output
    _csv(in_tmp / "data/raw/disengagement.csv", _full_rows())
    third = runner.invoke(app, ["derive-ranges"])
    assert third.exit_code == 0 and "ranges from" in third.output
    model = in_tmp / "data/processed/user_model.json"
    assert json.loads(model.read_text())["source"] == "data/raw/disengagement.csv"
    # a dropped input re-runs the stage too: without the CSV the paper's ranges come back
    (in_tmp / "data/raw/disengagement.csv").unlink()
    fourth = runner.invoke(app, ["derive-ranges"])
    assert fourth.exit_code == 0 and "up to date" not in fourth.output
    assert json.loads(model.read_text())["source"] == "paper"
    # so does the stage's own setting: a [sim.user_model] edit
    (in_tmp / "approach-rl.toml").write_text("[sim.user_model.PC]\nfar = [0.1, 0.3]\n")
    fifth = runner.invoke(app, ["derive-ranges"])
    assert fifth.exit_code == 0 and "up to date" not in fifth.output, fifth.output
    assert runner.invoke(app, ["derive-ranges"]).output.count("up to date") == 1


def test_cli_error_is_one_line(in_tmp):
    _csv(in_tmp / "data/raw/disengagement.csv", [("p1", "Yoga", 1.5, 10)])
    result = runner.invoke(app, ["derive-ranges"])
    assert result.exit_code == 2
    assert "expected activity one of" in result.output and "Traceback" not in result.output


def test_scores_already_scaled_to_0_1_are_refused(tmp_path):
    # Table 1's ranges are 0-1: a CSV of such scores made every range 100 times too small
    path = tmp_path / "disengagement.csv"
    _csv(path, [(p, a, d, v / 100) for p, a, d, v in _full_rows()])
    with pytest.raises(InputError, match=r"expected disengagement on Affectiva's 0-100 scale, got every score "
                                         r"at most 0.9: scores already scaled to 0-1\? multiply them by 100"):
        derive.read_ranges(path, derive.SimConfig())
