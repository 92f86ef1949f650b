from __future__ import annotations

import sys
from dataclasses import dataclass

from approach_rl import config, runner, settings
from approach_rl.cli.main import app
from approach_rl.settings import Settings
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
    assert list(doc) == ["synth", "ingest", "ar", "sim", "policy", "evaluate"]
    assert config.build(Settings, doc) == Settings()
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
    assert settings.load() == Settings()
    assert len(runner.status(settings.load())) == len(runner.STAGES)
    # a folder: "pass --force" used to be the advice, and --force then failed on the folder
    (in_tmp / "d").mkdir()
    for args in (["config", "-o", "d"], ["config", "-o", "d", "--force"]):
        r = cli.invoke(app, args)
        assert r.exit_code == 2 and "d is a folder: give a file name, e.g. --out d/approach-rl.toml" in r.output, r.output


def test_field_docs_include_base_classes():
    @dataclass(frozen=True)
    class Base:
        a: int = 1
        """first"""

    @dataclass(frozen=True)
    class Child(Base):
        b: float = 2.0
        """second"""

    assert config.field_docs(Child) == {"a": "first", "b": "second"}


def test_template_keeps_non_default_values_and_unset_fields():
    @dataclass(frozen=True)
    class Table:
        steps_m: tuple[float, ...] = (0.0, 0.3)
        """Step sizes."""
        name: str | None = None
        """Unset unless given."""

    @dataclass(frozen=True)
    class Doc:
        t: Table = Table()

    text = config.template(Doc(Table(steps_m=(1.5, float("inf")), name='a"b')))
    assert "# Step sizes." in text and "# Unset unless given." in text
    assert tomllib.loads(text) == {"t": {"steps_m": [1.5, float("inf")], "name": 'a"b'}}
    assert "# name =   (unset by default)" in config.template(Doc())


def test_template_of_user_model_edits_reads_back(in_tmp):
    # sweep writes each variant's config with config.template: [sim.user_model.PC] edits used
    # to stop it with "ActivityOverride is not TOML serializable"
    (in_tmp / "approach-rl.toml").write_text(
        "[sim.user_model.PC]\nthreshold_m = 1.0\n[sim.user_model.TV]\nnear = [0.1, 0.2]\n")
    cfg = settings.load()
    text = config.template(cfg)
    assert "[sim.user_model.PC]\nthreshold_m = 1.0" in text and "stopping_range_m" not in text.split("[sim.user_model.PC]")[1].split("[policy")[0]
    (in_tmp / "again.toml").write_text(text)
    assert config.to_dict(settings.load(in_tmp / "again.toml")) == config.to_dict(cfg)


def test_a_list_setting_given_one_value_shows_the_bracket_syntax(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[sim]\nstart_gap_m = 0.5\n")
    r = cli.invoke(app, ["status"])
    assert r.exit_code == 2
    assert "[sim] start_gap_m = 0.5: expected a list, written in brackets: [0.5, ...]" in " ".join(r.output.split())
