from __future__ import annotations

from approach_rl import runner, settings
from approach_rl.cli.main import app
from typer.testing import CliRunner

cli = CliRunner()


def test_status_on_an_empty_project_lists_every_stage(in_tmp):
    rows = runner.status(settings.load())
    assert [r.stage.name for r in rows] == [s.name for s in runner.STAGES]
    assert rows[0].stage.name == "synth" and not rows[0].skipped
    assert all(not r.up_to_date for r in rows)
    assert rows[1].reason.startswith("waits for an earlier stage") and "synth" in rows[1].reason
    result = cli.invoke(app, ["status"])
    assert result.exit_code == 0, result.output
    for name in ("synth", "ingest", "train-ar", "derive-ranges", "evaluate"):
        assert name in result.output
    assert "would run:" in result.output


def test_status_skips_synth_for_the_users_own_data(in_tmp):
    (in_tmp / "data" / "raw").mkdir(parents=True)
    (in_tmp / "data" / "raw" / "manifest.csv").write_text(
        "recording,modality,participant,activity,start_s,end_s,fps\n")
    rows = runner.status(settings.load())
    assert rows[0].skipped and "your own data" in rows[0].reason
    assert "expected at least one segment row" in rows[1].reason


def test_status_reads_the_config_file(in_tmp):
    (in_tmp / "c.toml").write_text("[evaluate]\nepisods = 3\n")
    result = cli.invoke(app, ["status", "--config", "c.toml"])
    assert result.exit_code == 2 and "unknown key(s) episods" in result.output


def test_the_commands_shown_act_on_the_folders_given():
    # they dropped --raw-dir and friends, so following them wrote to data/raw
    from pathlib import Path

    import typer
    from approach_rl.cli.status import _options

    commands = typer.main.get_command(app).commands
    given = {"raw_dir": Path("o/raw"), "processed_dir": Path("o/proc"), "models_dir": Path("models"),
             "reports_dir": Path("reports")}
    assert _options(commands["synth"], None, given) == " --processed-dir o/proc --out o/raw"
    assert _options(commands["ingest"], Path("my.toml"), given) == " -c my.toml --raw-dir o/raw --processed-dir o/proc"
    assert _options(commands["train-policy"], None, given) == " --raw-dir o/raw --processed-dir o/proc"
    defaults = {k: Path(v) for k, v in (("raw_dir", "data/raw"), ("processed_dir", "data/processed"),
                                        ("models_dir", "models"), ("reports_dir", "reports"))}
    assert _options(commands["evaluate"], None, defaults) == ""
    spaced = {**defaults, "raw_dir": Path("my raw")}  # copied into a shell, it must still work
    assert _options(commands["ingest"], Path("a b.toml"), spaced) == " -c 'a b.toml' --raw-dir 'my raw'"
