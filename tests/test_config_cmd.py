from __future__ import annotations

import sys

import pytest
from approach_rl import config, runner
from approach_rl.cli.main import app
from approach_rl.evaluate import configfile
from typer.testing import CliRunner

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

cli = CliRunner()


def test_show_prints_every_stage_table_at_its_defaults():
    result = cli.invoke(app, ["config", "--show"])
    assert result.exit_code == 0, result.output
    doc = tomllib.loads(result.output)
    tables = runner.config_tables()
    assert {t for t, _ in tables} >= {"evaluate"}
    for table, cls in tables:
        assert config.build(cls, config.section(doc, table), where=table) == cls()
    assert "# Test episodes: 9,000 as in the paper's Table 4" in result.output


def test_writes_the_file_and_refuses_to_overwrite(in_tmp):
    result = cli.invoke(app, ["config"])
    assert result.exit_code == 0, result.output
    text = (in_tmp / "approach-rl.toml").read_text()
    assert "[evaluate]" in text
    again = cli.invoke(app, ["config"])
    assert again.exit_code == 1 and "pass --force" in again.output
    assert cli.invoke(app, ["config", "--force"]).exit_code == 0
    # the written file is what every stage then reads
    assert runner.status() is not None


def test_field_docs_include_base_classes():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Base:
        a: int = 1
        """first"""

    @dataclass(frozen=True)
    class Child(Base):
        b: float = 2.0
        """second"""

    assert configfile.field_docs(Child) == {"a": "first", "b": "second"}


@pytest.mark.parametrize("value, text", [
    (True, "true"), (3, "3"), (2.0, "2.0"), (1e-3, "0.001"), (float("inf"), "inf"),
    ("a\"b", '"a\\"b"'), ((1, 2.5), "[1, 2.5]"),
])
def test_toml_values(value, text):
    assert configfile.value(value) == text


def test_dumps_round_trips():
    doc = {"sim": {"r2_form": "product", "user_model": {"PC": {"near": [0.1, 0.2]}}},
           "policy": {"p1": {"episodes": 10}}}
    assert tomllib.loads(configfile.dumps(doc)) == doc
