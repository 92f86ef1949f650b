"""`run` and `status` over a registry of two toy stages: caching, re-running dependents only."""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass

import pytest
from approach_rl import atomic, config, runner, stages
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from typer.testing import CliRunner

cli = CliRunner()


@dataclass(frozen=True)
class ToyConfig:
    value: int = 1
    """A number written into the stage's output."""


def _toy_module(name: str, upstream: str | None) -> types.ModuleType:
    mod = types.ModuleType(name)
    mod.ToyConfig = ToyConfig
    mod.calls = []

    def spec(cfg, paths):
        inputs = [paths.processed / f"{upstream}.txt"] if upstream else []
        return stages.StageSpec(name, config=config.to_dict(cfg), inputs=inputs,
                                outputs=[paths.processed / f"{name}.txt"])

    def run(cfg=None, *, paths=Paths(), force=False, config_file=None):
        cfg = cfg or config.load(ToyConfig, name, config_file)
        st = spec(cfg, paths)
        if stages.up_to_date(st, paths, force=force):
            return None
        mod.calls.append(cfg.value)
        atomic.write_text(paths.processed / f"{name}.txt", f"{cfg.value}\n")
        stages.record(st, paths)
        return None

    mod.spec, mod.run = spec, run
    return mod


@pytest.fixture
def toys(monkeypatch, in_tmp):
    a, b = _toy_module("toy_a", None), _toy_module("toy_b", "toy_a")
    monkeypatch.setitem(sys.modules, "toy_a", a)
    monkeypatch.setitem(sys.modules, "toy_b", b)
    monkeypatch.setattr(runner, "STAGES", (
        runner.Stage("toy_a", "toy-a", "toy_a", "toy_a", "toy_a:ToyConfig"),
        runner.Stage("toy_b", "toy-b", "toy_b", "toy_b", "toy_b:ToyConfig"),
    ))
    monkeypatch.setattr(runner, "QUICK", {"toy_b": {"value": 7, "not_a_field": 1}})
    return a, b


def test_second_run_does_nothing_and_says_so(toys):
    a, b = toys
    first = runner.run()
    assert first.ran == ["toy_a", "toy_b"]
    second = cli.invoke(app, ["run"])
    assert second.exit_code == 0, second.output
    assert "Nothing to do: every stage is up to date" in second.output
    assert a.calls == [1] and b.calls == [1]


def test_changed_value_reruns_only_dependents(toys, in_tmp):
    a, b = toys
    runner.run()
    (in_tmp / "approach-rl.toml").write_text("[toy_b]\nvalue = 5\n")
    assert [s.up_to_date for s in runner.status()] == [True, False]
    res = runner.run()
    assert res.ran == ["toy_b"] and a.calls == [1] and b.calls == [1, 5]
    (in_tmp / "approach-rl.toml").write_text("[toy_a]\nvalue = 2\n[toy_b]\nvalue = 5\n")
    st = runner.status()
    assert st[0].reason == "config changed"
    assert not st[1].up_to_date and "toy_a" in st[1].reason
    assert runner.run().ran == ["toy_a", "toy_b"]


def test_quick_overrides_skip_unknown_keys_and_force_reruns(toys):
    a, b = toys
    runner.run(quick=True)
    assert b.calls == [7]
    assert runner.run(quick=True).ran == []
    assert runner.run(quick=True, force=True).ran == ["toy_a", "toy_b"]


def test_until_stops_early_and_rejects_unknown_stage(toys):
    assert runner.run(until="toy_a").ran == ["toy_a"]
    result = cli.invoke(app, ["run", "--until", "nope"])
    assert result.exit_code == 1 and "--until: expected one of toy_a, toy_b" in result.output


def test_failed_stage_is_reported_with_its_message(toys, monkeypatch):
    from approach_rl import errors

    a, _ = toys

    def broken(cfg=None, **kwargs):
        raise errors.missing("data/raw/manifest.csv", "synth")

    monkeypatch.setattr(a, "run", broken)
    result = cli.invoke(app, ["run"])
    assert result.exit_code == 3
    assert "Stopped at toy_a" in result.output
    assert "run `approach-rl synth` first" in result.output
