"""Settings that can only fail are refused before any stage runs, in one line (config review)."""

from __future__ import annotations

import pytest
import typer
from approach_rl import runner, settings
from approach_rl.cli._common import friendly_errors
from approach_rl.cli.main import app
from approach_rl.errors import ConfigError
from approach_rl.sim.config import SimConfig
from typer.testing import CliRunner

cli = CliRunner()
SEVEN = '[ingest]\nactivities = ["PC", "Phone", "TV", "Coffee", "Iron", "Couch", "Walk"]\n'


def test_a_step_limit_no_approach_can_meet_is_refused():
    # max_steps = 1 trained P1 for its whole budget, then P2's navigator failed every approach
    with pytest.raises(ConfigError, match=r"max_steps = 1: expected at least 2, the moves of 0.4 m"):
        SimConfig(max_steps=1)
    SimConfig(max_steps=2)
    SimConfig(max_steps=1, start="room", too_far_m=7.0)  # a room start may begin in range


def test_a_run_reaching_the_simulation_needs_the_papers_activities(in_tmp):
    (in_tmp / "approach-rl.toml").write_text(SEVEN)
    r = cli.invoke(app, ["run"])
    assert r.exit_code == 2 and "[ingest] activities = " in r.output and "--until train-ar" in r.output, r.output
    assert not (in_tmp / "data").exists()  # refused before synth and ingest
    runner.check_paper_activities(settings.load(None, ingest={"activities": ["pc", "phone", "tv", "coffee", "iron", "couch"]}))


@pytest.mark.parametrize("names", [["", "x"], [" PC", "Phone"], ["PC "]])
def test_activity_names_with_spaces_around_them_are_refused(names):
    with pytest.raises(ConfigError, match="without leading or trailing spaces"):
        settings.load(None, ingest={"activities": names})


def test_running_out_of_memory_is_one_line():
    @friendly_errors
    def huge() -> None:
        raise MemoryError("Unable to allocate 41.9 TiB")

    with pytest.raises(typer.Exit) as exc:
        huge()
    assert exc.value.exit_code == 1


def test_config_path_errors_and_key_typos_are_exit_2(in_tmp):
    r = cli.invoke(app, ["status", "-c", str(in_tmp)])
    assert r.exit_code == 2 and "expected a config file (TOML), got a folder" in r.output, r.output
    (in_tmp / "approach-rl.toml").write_text('[policy.p1]\n"episodes " = 16\n')
    r = cli.invoke(app, ["status"])
    assert r.exit_code == 2 and "'episodes ' (did you mean episodes?)" in r.output, r.output


def test_export_checks_every_name_before_any_model(in_tmp):
    r = cli.invoke(app, ["export", "p1", "p3"])  # no models at all: the name is the first error
    assert r.exit_code == 2 and "got 'p3'" in r.output, r.output


def test_room_radius_is_checked_only_where_it_is_used():
    SimConfig(room_radius_m=0.3)  # constrained starts never read it
    with pytest.raises(ConfigError, match=r"room_radius_m \(0.3\) must exceed shoulder_width_m \(0.4\) under start"):
        SimConfig(room_radius_m=0.3, start="room")


def test_config_show_and_out_together_are_refused(in_tmp):
    r = cli.invoke(app, ["config", "--show", "--out", "x.toml"])
    assert r.exit_code == 2 and "give one of them" in r.output
    assert not (in_tmp / "x.toml").exists()


def test_greedy_exploitation_without_exploration_is_refused():
    # P2's default has no epsilon: every sample was the arg-max, and only the entropy trained
    with pytest.raises(ConfigError, match=r"exploit = \"greedy\" needs epsilon_start > 0"):
        settings.load(None, policy={"p2": {"exploit": "greedy"}})
    settings.load(None, policy={"p2": {"exploit": "greedy", "epsilon_start": 0.2}})
    settings.load(None, policy={"p1": {"exploit": "greedy"}})  # P1 explores by default


def test_thread_count_and_checkpoint_interval_do_not_stale_a_policy(tmp_path):
    from approach_rl import policy
    from approach_rl.paths import Paths

    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "p", models=tmp_path / "m", reports=tmp_path / "r")
    base = policy.spec(settings.load(None), paths, which="p1").config
    other = policy.spec(settings.load(None, policy={"p1": {"num_threads": 2, "checkpoint_every_updates": 3}}),
                        paths, which="p1").config
    assert base == other
    assert policy.spec(settings.load(None, policy={"p1": {"lr": 0.02}}), paths, which="p1").config != base


def test_config_show_with_the_default_out_named_is_refused_too(in_tmp):
    r = cli.invoke(app, ["config", "--show", "-o", "approach-rl.toml"])
    assert r.exit_code == 2 and "give one of them" in r.output
    assert cli.invoke(app, ["config"]).exit_code == 0 and (in_tmp / "approach-rl.toml").exists()


def test_a_batch_too_large_for_memory_names_max_steps_too():
    # the key the message names is the batch's, but max_steps is often the one that changed
    with pytest.raises(ConfigError, match=r"more than the .* of memory available: lower it, or \[sim\] max_steps = 100,000,000"):
        settings.load(None, sim={"max_steps": 10**8})
