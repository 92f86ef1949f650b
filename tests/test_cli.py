from __future__ import annotations

from approach_rl import __version__
from approach_rl.cli.main import app
from typer.testing import CliRunner

runner = CliRunner()


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output


def test_help_lists_commands():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "approach-rl run" in result.output or "run" in result.output


def test_error_keeps_table_name_and_exits_nonzero(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[sim]\nfov_deg = -1\n")
    result = runner.invoke(app, ["derive-ranges"])
    assert result.exit_code != 0
    assert "[sim]: fov_deg must be in (0, 360]" in result.output
    assert "Traceback" not in result.output
