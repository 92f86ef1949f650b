"""The train-policy stage on the real simulation, at tiny budgets."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from approach_rl import errors, policy, settings, stages
from approach_rl import runner as pipeline
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from approach_rl.policy import PolicyNet, load_policy, save_policy, spec
from approach_rl.sim.navigator import scripted_actions
from typer.testing import CliRunner

runner = CliRunner()

TINY = {"episodes": 512, "episodes_per_update": 256, "test_episodes": 200,
        "epsilon_decay_episodes": 256}


def run(which, *, paths, seeds=1, resume=False, force=False, toml=None, navigator=None,
        **overrides) -> pipeline.StageOutcome:
    """``approach-rl train-policy <which>`` from Python: flags over the TOML, cached."""
    stage = policy.train_stage(which, seeds=seeds, resume=resume)
    cfg = settings.load(toml, policy={"navigator": navigator, which: overrides})
    return pipeline.run_stage(stage, cfg, paths=paths, force=force)


def train(which, **kwargs):
    return run(which, **kwargs).result


def scripted_p1(paths: Paths) -> None:
    """A P1 file whose net is the scripted navigator (turn while |alpha| > 15 deg, else FWD):
    P2 tests get a navigator that always arrives without training one for minutes."""
    net = PolicyNet(3)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.l1.weight[0, 1], net.l1.bias[0] = 40.0, -40.0 * np.deg2rad(15)
        net.l1.weight[1, 1], net.l1.bias[1] = -40.0, -40.0 * np.deg2rad(15)
        net.l2.weight[0, 0], net.l2.weight[1, 1] = 10.0, 10.0
        net.l3.bias[0] = 5.0
        net.l3.weight[1, 0], net.l3.weight[2, 1] = 10.0, 10.0
    save_policy(net, paths.policy_model("p1"), {"which": "p1", "config": {}})



def test_p1_writes_model_test_metrics_and_curves(paper_project, capsys):
    metrics = train("p1", paths=paper_project, **TINY)
    rep = paper_project.reports / "policy"
    saved = json.loads((rep / "p1_test.json").read_text())
    assert saved == metrics
    for key in ("success_rate", "per_activity", "mean_distance", "success_distance", "mean_reward"):
        assert key in saved
    assert set(saved["per_activity"]) == {"PC", "Phone", "TV", "Coffee", "Iron", "Couch"}
    assert saved["episodes"] == 200 and "scripted" in saved
    assert (rep / "p1_curves.csv").read_text().startswith("update,episodes,epsilon,success_rate")
    assert (rep / "p1_curves.png").stat().st_size > 0
    net = load_policy(paper_project.policy_model("p1"))
    assert net.meta["config"]["episodes"] == 512 and net.meta["actions"] == ["FWD", "L", "R"]
    a = net.act(np.zeros((5, 12), np.float32))
    assert a.shape == (5,) and a.dtype == np.int64
    blob = torch.load(paper_project.policy_model("p1"), weights_only=False)
    assert all(torch.equal(blob["state_dict"][k], v) for k, v in net.state_dict().items())
    capsys.readouterr()
    assert run("p1", paths=paper_project, **TINY).action == "up to date"
    assert "train-policy p1: up to date (nothing changed)" in capsys.readouterr().out


def test_hand_built_p1_is_the_scripted_navigator(tmp_path):
    paths = Paths(models=tmp_path)
    scripted_p1(paths)
    net = load_policy(paths.policy_model("p1"))
    obs = np.zeros((200, 12), np.float32)
    obs[:, 1] = np.linspace(-np.pi / 2, np.pi / 2, 200)
    away = np.abs(np.abs(obs[:, 1]) - np.deg2rad(15)) > 0.02
    assert (net.act(obs)[away] == scripted_actions(obs)[away]).all()


def test_p2_after_the_scripted_navigator(paper_project):
    metrics = train("p2", paths=paper_project, navigator="scripted", **TINY)
    for key in ("success_rate", "per_activity", "mean_distance", "success_distance", "mean_reward",
                "random_mean_reward", "oracle_mean_reward", "p2_share_best_constant_to_oracle",
                "p2_share_lookup_to_bayes", "table4"):
        assert key in metrics
    assert metrics["oracle_mean_reward"] >= metrics["random_mean_reward"]
    assert load_policy(paper_project.policy_model("p2")).meta["navigator"] == "scripted"


def test_p2_needs_p1_unless_scripted(paper_project):
    with pytest.raises(errors.MissingArtifactError, match=r"p1.pt not found: run `approach-rl train-policy p1` first"):
        train("p2", paths=paper_project, **TINY)


def test_missing_user_model_names_derive_ranges(in_tmp):
    with pytest.raises(errors.MissingArtifactError, match="run `approach-rl derive-ranges` first"):
        train("p1", paths=Paths(), **TINY)


def test_unknown_policy_is_a_config_error(paper_project):
    with pytest.raises(errors.ConfigError, match="expected p1 or p2"):
        train("p3", paths=paper_project)  # type: ignore[arg-type]


def test_cli_trains_p2_after_p1(paper_project):
    scripted_p1(paper_project)
    args = ["--episodes", "512", "--episodes-per-update", "256", "--test-episodes", "200"]
    r2 = runner.invoke(app, ["train-policy", "p2", *args])
    assert r2.exit_code == 0, r2.output
    assert load_policy(paper_project.policy_model("p2")).meta["navigator"] == "p1"


def test_cli_missing_p1_exits_with_a_one_line_message(paper_project):
    r = runner.invoke(app, ["train-policy", "p2", "--episodes", "256"])
    assert r.exit_code == 3
    assert "train-policy p1" in r.output and "Traceback" not in r.output


def test_seeds_report_mean_and_confidence_interval(paper_project):
    train("p1", paths=paper_project, seeds=2, **TINY)
    summary = json.loads((paper_project.reports / "policy" / "p1_seeds.json").read_text())
    sr = summary["metrics"]["success_rate"]
    assert summary["seeds"] == [0, 1] and sr["ci95_low"] <= sr["mean"] <= sr["ci95_high"]
    assert (paper_project.models / "p1_seed1.pt").exists()


def test_toml_table_sets_the_policy_config(paper_project, tmp_path):
    toml = tmp_path / "approach-rl.toml"
    toml.write_text("[policy.p1]\nepisodes = 512\nepisodes_per_update = 256\ntest_episodes = 100\n")
    train("p1", paths=paper_project, toml=toml)
    assert load_policy(paper_project.policy_model("p1")).meta["config"]["episodes"] == 512



def test_p2_only_sim_option_leaves_p1_up_to_date_and_p2_stale(paper_project, tmp_path):
    train("p1", paths=paper_project, **TINY)
    train("p2", paths=paper_project, navigator="scripted", **TINY)

    def state(which, toml=None):
        cfg = settings.load(toml, policy={"navigator": "scripted", which: TINY})
        return stages.status(f"train-policy {which}", spec(cfg, paper_project, which=which), paper_project)

    assert state("p1").up_to_date and state("p2").up_to_date
    toml = tmp_path / "approach-rl.toml"
    toml.write_text('[sim]\nr2_form = "literal"\np2_failure_reward = -2.0\n'
                    "last_steps_m = [0.0, 0.3, 0.6, 0.9, 1.2]\nnavigator_max_attempts = 100\n")
    assert state("p1", toml).up_to_date
    p2 = state("p2", toml)
    assert not p2.up_to_date and p2.reason.startswith("config changed: sim.last_steps_m [0.0, 0.3, 0.6, 0.9] -> ") and p2.reason.endswith(" and 1 more")
    # an option the approach does read still re-trains P1
    toml.write_text("[sim.actions]\nFWD = [0.5, 0.0]\nL = [0.0, 30.0]\nR = [0.0, -30.0]\n")
    p1 = state("p1", toml)
    assert not p1.up_to_date and "actions.FWD" in p1.reason and "[0.4, 0.0] -> [0.5, 0.0]" in p1.reason


def test_resume_of_several_seeds_keeps_the_seeds_that_had_finished(paper_project, monkeypatch):
    from approach_rl.policy import training as stage

    full = train("p1", paths=paper_project, seeds=2, **TINY)
    # an interruption during seed 1: its model is not written yet and the stage is not recorded
    (paper_project.models / "p1_seed1.pt").unlink()
    paper_project.lock.unlink()
    trained = []
    real = stage._train_one
    monkeypatch.setattr(stage, "_train_one", lambda which, stem, cfg, *a: trained.append(cfg.seed) or real(which, stem, cfg, *a))
    resumed = train("p1", paths=paper_project, seeds=2, resume=True, **TINY)
    assert trained == [1]  # seed 0 kept, only seed 1 trained again
    assert resumed == full
    seeds = json.loads((paper_project.reports / "policy" / "p1_seeds.json").read_text())
    assert seeds["seeds"] == [0, 1]
    # without --resume every seed trains again
    trained.clear()
    train("p1", paths=paper_project, seeds=2, force=True, **TINY)
    assert trained == [0, 1]


def test_p2_test_json_and_the_report_print_the_same_figures(paper_project):
    """One Table 4 computation: train-policy's test and evaluate agree on the same worlds."""
    from approach_rl import evaluate

    scripted_p1(paper_project)
    p2 = train("p2", paths=paper_project, **TINY)
    cfg = settings.load(evaluate={"episodes": TINY["test_episodes"],
                                  "batch_episodes": TINY["test_episodes"], "all_seeds": False})
    pipeline.run_stage(policy.other_reading_stage(), settings.load(policy={"p2": TINY}),
                       paths=paper_project)
    rep = pipeline.run_stage(evaluate.STAGE, cfg, paths=paper_project).result
    for key in ("p2_mean_reward", "random_mean_reward", "oracle_mean_reward",
                "p2_share_best_constant_to_oracle", "p2_share_lookup_to_bayes",
                "p2_share_random_to_oracle", "p1p2_success_rate_pct", "impact_pct"):
        assert p2[key] == rep.headline[key], key


def test_seeds_past_the_last_world_seed_are_refused_before_training(tmp_path, monkeypatch):
    # the third seed used to fail after two had trained and replaced models/p1.pt
    from approach_rl.cli.main import app
    from typer.testing import CliRunner

    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["train-policy", "p1", "--seed", "8388606", "--seeds", "3"])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert "[policy.p1] seed = 8388606: expected at most 8388605 with --seeds 3" in " ".join(res.output.split())
    assert not (tmp_path / "models").exists() or not any((tmp_path / "models").iterdir())


def test_fewer_episodes_than_one_update_train_one_update_and_say_so(paper_project):
    r = runner.invoke(app, ["train-policy", "p1", "--episodes", "100", "--episodes-per-update", "256",
                            "--test-episodes", "100"])
    assert r.exit_code == 0, r.output
    assert "episodes = 100 is less than one update (episodes_per_update = 256): training 256 episodes" \
        in " ".join(r.output.split())
    test = json.loads((paper_project.reports / "policy" / "p1_test.json").read_text())
    assert test["training"]["episodes"] == 256


def test_p2_other_resumes_from_its_checkpoint_like_p2(monkeypatch):
    # it writes checkpoints like P2, so --resume must reach them (it used to be refused)
    from approach_rl.policy import training

    seen = []
    monkeypatch.setattr(training, "train", lambda *a, **k: seen.append((k["stem"], k["resume"])))
    policy.other_reading_stage(resume=True).execute(settings.load(), Paths())
    policy.other_reading_stage().execute(settings.load(), Paths())
    assert seen == [("p2_other", True), ("p2_other", False)]
    result = CliRunner().invoke(app, ["train-policy", "p2-other", "--seeds", "2"])
    assert result.exit_code != 0 and "--seeds applies to p1 and p2 only" in result.output
