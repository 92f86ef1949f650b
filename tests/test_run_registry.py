"""`run` and `status` over a registry of two toy stages: caching, re-running dependents only."""

from __future__ import annotations

import sys
import types

import pytest
from approach_rl import atomic, errors, runner, settings, stages
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from typer.testing import CliRunner

cli = CliRunner()


class Toy:
    """A stage writing one number from a real table: toy_a reads [synth] seed, toy_b [evaluate]
    seed and toy_a's output."""

    def __init__(self, name: str, table: str, upstream: str | None) -> None:
        self.calls: list[int] = []
        self.table, self.upstream = table, upstream
        self.stage = stages.Stage(name, self.spec, self.execute)

    def value(self, cfg: Settings) -> int:
        return getattr(cfg, self.table).seed

    def spec(self, cfg: Settings, paths: Paths) -> stages.StageSpec:
        inputs = [paths.processed / f"{self.upstream}.txt"] if self.upstream else []
        return stages.StageSpec({"value": self.value(cfg)}, inputs=inputs,
                                outputs=[paths.processed / f"{self.stage.name}.txt"])

    def execute(self, cfg: Settings, paths: Paths) -> int:
        self.calls.append(self.value(cfg))
        atomic.write_text(paths.processed / f"{self.stage.name}.txt", f"{self.value(cfg)}\n")
        return self.value(cfg)


@pytest.fixture
def toys(monkeypatch, in_tmp):
    a, b = Toy("toy_a", "synth", None), Toy("toy_b", "evaluate", "toy_a")
    monkeypatch.setattr(runner, "STAGES", (a.stage, b.stage))
    monkeypatch.setattr(settings, "QUICK", {"evaluate": {"seed": 7}})
    return a, b


def test_second_run_does_nothing_and_says_so(toys):
    a, b = toys
    first = runner.run(settings.load())
    assert first.ran == ["toy_a", "toy_b"] and [o.result for o in first.outcomes] == [0, 1]
    second = cli.invoke(app, ["run"])
    assert second.exit_code == 0, second.output
    assert "toy_a: up to date (nothing changed)" in second.output
    assert "Nothing to do: every stage is up to date" in second.output
    assert a.calls == [0] and b.calls == [1]


def test_changed_value_reruns_only_dependents(toys, in_tmp):
    a, b = toys
    runner.run(settings.load())
    (in_tmp / "approach-rl.toml").write_text("[evaluate]\nseed = 5\n")
    assert [s.up_to_date for s in runner.status(settings.load())] == [True, False]
    res = runner.run(settings.load())
    assert res.ran == ["toy_b"] and a.calls == [0] and b.calls == [1, 5]
    (in_tmp / "approach-rl.toml").write_text("[synth]\nseed = 2\n[evaluate]\nseed = 5\n")
    st = runner.status(settings.load())
    assert st[0].reason.startswith("config changed: ") and "value 0 -> 2" in st[0].reason, st[0].reason
    assert not st[1].up_to_date and st[1].reason == "will re-run if toy_a changes its outputs"
    assert runner.run(settings.load()).ran == ["toy_a", "toy_b"]


def test_quick_applies_over_the_file_and_force_reruns(toys):
    a, b = toys
    runner.run(settings.load(quick=True))
    assert b.calls == [7]
    assert runner.run(settings.load(quick=True)).ran == []
    assert runner.run(settings.load(quick=True), force=True).ran == ["toy_a", "toy_b"]
    assert [o.reason for o in runner.run(settings.load(quick=True), force=True).outcomes] == [
        "forced", "forced"]


def test_a_single_stage_runs_through_the_same_check(toys, capsys):
    a, _ = toys
    cfg = settings.load()
    assert runner.run_stage(a.stage, cfg).action == "ran"
    again = runner.run_stage(a.stage, cfg)
    assert (again.action, again.result) == ("up to date", None)
    assert capsys.readouterr().out.strip().endswith("toy_a: up to date (nothing changed)")
    assert runner.run_stage(a.stage, cfg, force=True).action == "ran" and a.calls == [0, 0]


def test_until_stops_early_and_rejects_unknown_stage(toys):
    assert runner.run(settings.load(), until="toy_a").ran == ["toy_a"]
    # a bad --until is a setting like any other: exit 2, as for every config error
    result = cli.invoke(app, ["run", "--until", "nope"])
    assert result.exit_code == 2 and "--until: expected one of toy_a, toy_b" in result.output


def test_failed_stage_is_reported_with_its_message(toys, monkeypatch):
    a, _ = toys

    def broken(cfg, paths):
        raise errors.missing("data/raw/manifest.csv", "synth")

    monkeypatch.setattr(runner, "STAGES", (stages.Stage("toy_a", a.spec, broken),))
    result = cli.invoke(app, ["run"])
    assert result.exit_code == 3
    assert "Stopped at toy_a" in result.output
    assert "run `approach-rl synth` first" in result.output


def test_an_attribute_error_in_a_spec_is_a_bug_not_a_missing_stage(toys, monkeypatch):
    def spec(cfg, paths):
        return cfg.no_such_table

    monkeypatch.setattr(runner, "STAGES", (stages.Stage("toy_a", spec, lambda c, p: None),))
    with pytest.raises(AttributeError, match="no_such_table"):
        runner.status(settings.load())


def test_quick_lands_over_the_file_and_flags_over_both(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[policy.p1]\nepisodes = 10\nlr = 0.5\n")
    cfg = settings.load(quick=True, policy={"p1": {"lr": 0.25, "gamma": None}})
    assert cfg.policy.p1.episodes == settings.QUICK["policy"]["p1"]["episodes"]
    assert (cfg.policy.p1.lr, cfg.policy.p1.gamma) == (0.25, Settings().policy.p1.gamma)
    assert cfg.evaluate.episodes == settings.QUICK["evaluate"]["episodes"]


def test_unknown_tables_and_keys_are_errors(in_tmp):
    with pytest.raises(errors.ConfigError, match=r"\[evaluate\]: unknown key\(s\) sed"):
        settings.load(evaluate={"sed": 1})
    (in_tmp / "approach-rl.toml").write_text("[evluate]\nseed = 1\n")
    with pytest.raises(errors.ConfigError, match=r"approach-rl.toml: unknown table\(s\) evluate"):
        settings.load()


def test_run_resume_reaches_the_stages_that_keep_checkpoints(monkeypatch, in_tmp):
    seen: list[bool] = []

    def execute(cfg: Settings, paths: Paths, *, resume: bool) -> None:
        seen.append(resume)
        atomic.write_text(paths.processed / "toy_r.txt", "x\n")

    mod = types.ModuleType("toy_resume")
    mod.execute = execute
    monkeypatch.setitem(sys.modules, "toy_resume", mod)
    plain = Toy("toy_a", "synth", None)
    resumable = stages.Stage("toy_r", lambda c, p: stages.StageSpec({}, outputs=[p.processed / "toy_r.txt"]),
                             stages.deferred("toy_resume", resume=False))
    monkeypatch.setattr(runner, "STAGES", (plain.stage, resumable))
    assert runner.run(settings.load(), resume=True).ran == ["toy_a", "toy_r"]
    assert seen == [True] and plain.calls == [0]
    for args, expected in ((["run", "--force"], False), (["run", "--force", "--resume"], True)):
        result = cli.invoke(app, args)
        assert result.exit_code == 0, result.output
        assert seen[-1] is expected


def test_resuming_flips_exactly_the_train_policy_stages():
    for stage in runner.STAGES:
        before, after = (dict(s.execute.kwargs).get("resume") if isinstance(s.execute, stages.Deferred) else None
                         for s in (stage, stages.resuming(stage)))
        if stage.name.startswith("train-policy"):
            assert (before, after) == (False, True), stage.name
        else:
            assert stages.resuming(stage) is stage, stage.name
