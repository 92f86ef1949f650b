from __future__ import annotations

import csv

import numpy as np
import pandas as pd
import pytest
from approach_rl import ACTIVITIES
from approach_rl.cli.main import app
from approach_rl.evaluate import rollout
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.schema import ZONES_M, ls
from approach_rl.paths import Paths
from approach_rl.sim import oracle
from approach_rl.sim import rollout as sim_rollout
from typer.testing import CliRunner

runner = CliRunner()


class Scripted:
    """The simulation's scripted navigator behind a policy's ``act``."""

    meta = {"test": {"training": {"success_rate": 0.9}}}

    def act(self, obs, greedy=True, rng=None, u=None):
        from approach_rl.sim.navigator import scripted_actions

        return scripted_actions(obs)


class Always:
    meta: dict = {}

    def __init__(self, action: int) -> None:
        self.action = action

    def act(self, obs, greedy=True, rng=None, u=None):
        return np.full(len(obs), self.action, dtype=np.int64)


@pytest.fixture
def world():
    from approach_rl.policy.world import load_world
    from approach_rl.sim.user_model import UserModel

    def make(paths: Paths):
        paths.processed.mkdir(parents=True, exist_ok=True)
        UserModel.paper().save(paths.user_model)
        return load_world(paths, quiet=True)

    return make


def test_each_slot_plays_one_episode_and_batches_do_not_matter(tmp_path, world):
    w = world(Paths(processed=tmp_path))
    a = rollout.play(EvaluateConfig(episodes=300, batch_episodes=300), world=w, p1=Scripted(),
                     p2=Always(1)).episodes
    b = rollout.play(EvaluateConfig(episodes=300, batch_episodes=70), world=w, p1=Scripted(),
                     p2=Always(1)).episodes
    assert list(a["episode"]) == list(range(300))
    pd.testing.assert_frame_equal(a, b)
    assert a["p1_success"].mean() > 0.9  # the scripted navigator almost always arrives
    ok = a["p1_success"]
    assert (a.loc[ok, "ls_p2_action"] == 1).all() and a.loc[~ok, "ls_p2_action"].isna().all()
    # common random numbers: the "1" baseline and a P2 that always picks 1 agree exactly
    assert np.allclose(a.loc[ok, "ls_a1_reward"], a.loc[ok, "ls_p2_reward"])
    # the Oracle and Bayes columns hold those rules' choices on the episodes' hand-overs
    cfg = EvaluateConfig(episodes=300, batch_episodes=300)
    ep = sim_rollout.play(w.sim, sim_rollout.seed_keys(sim_rollout.eval_reset_seed(cfg.seed), 300),
                          Scripted().act)
    states = ep.final.take(np.flatnonzero(ep.success))
    assert list(a.loc[ok, "ls_oracle_action"]) == list(oracle.oracle_actions(states, world=w.sim))
    assert list(a.loc[ok, "ls_bayes_action"]) == list(oracle.bayes_actions(states, world=w.sim))
    constants = [a.loc[ok, f"ls_a{j}_reward"].mean() for j in range(4)]
    assert a.loc[ok, "ls_oracle_reward"].mean() > max(constants) + 0.01
    for j in range(4):  # common random numbers: a method's reward is its step's constant column
        chose = ok & (a["ls_oracle_action"] == j)
        assert np.allclose(a.loc[chose, "ls_oracle_reward"], a.loc[chose, f"ls_a{j}_reward"])
    assert a["p1_actions"].str.len().equals(a["p1_steps"])
    # the proxemic zones, binned by hand: where the robot stood after each of P1's steps and
    # after P2's last step, in Hall's zones [lo, hi)
    for i in range(40):
        stood = list(ep.distances[: ep.steps[i], i])
        if ok[i]:
            stood.append(a.loc[i, "ls_p2_distance_m"])
        for z, (lo, hi) in ZONES_M.items():
            assert a.loc[i, f"steps_{z}"] == sum(lo <= d < hi for d in stood), (i, z)
    assert a["steps_social"].sum() > 0 and a["steps_public"].sum() > 0
    # the path length, by hand: each forward move P1 made, then P2's last step (1 = 0.3 m)
    fwd = {letter: m for letter, m in zip(w.sim_config.action_letters, w.sim.move, strict=True)}
    for i in range(40):
        walked = sum(fwd[c] for c in a.loc[i, "p1_actions"]) + (w.sim.last_steps[1] if ok[i] else 0.0)
        assert a.loc[i, "path_length_m"] == pytest.approx(walked), i
    zones = a[["steps_intimate", "steps_personal", "steps_social", "steps_public"]].sum(axis=1)
    assert (zones == a["p1_steps"] + ok.astype(int)).all()
    assert set(a["activity"]) <= set(ACTIVITIES)


class Recording:
    """A P2 that answers greedy calls with 1 and sampling ones with 2, so a method that
    should sample is seen to."""

    meta: dict = {}

    def act(self, obs, greedy=True, rng=None, u=None):
        assert greedy or u is not None  # one uniform per test episode, not a batch generator
        return np.full(len(obs), 1 if greedy else 2, dtype=np.int64)


def test_p2_is_greedy_and_p2_sampled_samples(tmp_path, world):
    w = world(Paths(processed=tmp_path))
    a = rollout.play(EvaluateConfig(episodes=200, batch_episodes=200), world=w, p1=Scripted(),
                     p2=Recording()).episodes
    ok = a["p1_success"]
    assert (a.loc[ok, "ls_p2_action"] == 1).all()
    assert (a.loc[ok, "ls_p2_sampled_action"] == 2).all()


def test_p2_sampled_draws_do_not_depend_on_the_batch_size(tmp_path, world):
    # docs said greedy results do not change with batch_episodes; P2 sampled's row did (a
    # generator per batch): now one uniform per test episode, like Random's step
    import torch
    from approach_rl.policy.net import PolicyNet

    torch.manual_seed(0)
    p2 = PolicyNet(4, 12)
    w = world(Paths(processed=tmp_path))
    one, three = (rollout.play(EvaluateConfig(episodes=300, batch_episodes=b), world=w, p1=Scripted(),
                               p2=p2).episodes for b in (300, 100))
    ok = one["p1_success"].to_numpy(bool)
    assert ok.sum() > 200 and len(set(one.loc[ok, "ls_p2_sampled_action"])) > 1  # it samples
    for col in ("ls_p2_sampled_action", "ls_p2_sampled_reward", ls("Random", "action")):
        assert one[col].equals(three[col]), col


TINY_P2 = ('[policy]\nnavigator = "scripted"\n'
           "[policy.p2]\nepisodes = 2048\nepisodes_per_update = 1024\ntest_episodes = 200\n")
"""evaluate trains P2 under the other reading first: a small one, after the scripted navigator."""


def _fake_models(paths: Paths, monkeypatch) -> None:
    """Policy files that exist (for the stage's inputs); loading them gives scripted actors."""
    import approach_rl.policy.net as net

    # imported before the patch: a module first imported under it (evaluate trains p2-other)
    # would bind the fake with `from ... import load_policy` for the rest of the session
    import approach_rl.policy.training  # noqa: F401

    paths.models.mkdir(parents=True, exist_ok=True)
    for which, k in (("p1", 3), ("p2", 4)):
        net.save_policy(net.PolicyNet(k, 12), paths.policy_model(which), {"which": which})
    monkeypatch.setattr(net, "load_policy",
                        lambda p, actions=None: Scripted() if "p1" in str(p) else Always(2))


def test_evaluate_cli_writes_tables_and_caches(in_tmp, world, monkeypatch):
    paths = Paths()
    world(paths)
    _fake_models(paths, monkeypatch)
    # figures are tested once, here; the report's own test covers the rest
    (in_tmp / "approach-rl.toml").write_text('[evaluate]\nfigures = ["trajectories"]\n' + TINY_P2)
    result = runner.invoke(app, ["evaluate", "--episodes", "200"])
    assert result.exit_code == 0, result.output
    # the other reading's P2 was trained first, for the report's Readings section
    assert "train-policy p2-other (literal r2): mean reward" in result.output and paths.policy_model("p2_other").exists()
    summary = pd.read_csv("reports/tables/readings/summary.csv")
    assert list(summary.columns) == ["figure", "paper", "product", "literal"]
    # our test rate beside the paper's test figure, as in the headline
    assert summary.set_index("figure")["paper"].iloc[0] == 77.41 and "test" in summary["figure"].iloc[0]
    md = open("reports/report.md").read()
    # the default form's Fig. 4 is the report's own: printed once, the other form's beside it
    assert "### Fig. 4 under `literal`" in md and "### Fig. 4 under `product`" not in md
    rows = [r[0] for r in csv.reader(open("reports/tables/table3.csv"))]
    assert rows == ["activity", "All", *ACTIVITIES]
    t3 = pd.read_csv("reports/tables/table3.csv", keep_default_na=False)
    assert list(t3["range_m"]) == ["", "0.3-1.5", "1.2-2.4", "0.6-1.8", "1.5-2.7", "1.8-3", "0.9-2.1"]
    t4 = pd.read_csv("reports/tables/table4.csv", dtype={"last_step": str})
    assert list(t4["last_step"]) == ["Random", "0", "1", "2", "3", "Lookup", "Lookup+d", "P2", "P2 sampled", "Bayes", "Oracle"]
    published = t4.set_index("last_step")["paper_success_rate_pct"]
    assert list(published[["Random", "0", "1", "2", "3", "P2"]]) == [72.76, 84.19, 79.71, 71.02, 58.04, 77.41]
    assert published[["Lookup", "P2 sampled", "Bayes", "Oracle"]].isna().all()
    assert len(pd.read_csv("reports/tables/episodes.csv")) == 200
    assert (in_tmp / "reports" / "figures" / "trajectories.png").exists()
    again = runner.invoke(app, ["evaluate", "--episodes", "200"])
    assert again.exit_code == 0 and "evaluate: up to date (nothing changed)" in again.output
    other = runner.invoke(app, ["evaluate", "--episodes", "150"])
    assert "evaluate: up to date" not in other.output
    assert len(pd.read_csv("reports/tables/episodes.csv")) == 150


def test_missing_policy_names_the_command(in_tmp, world):
    world(Paths())
    result = runner.invoke(app, ["evaluate", "--episodes", "10"])
    assert result.exit_code == 3
    assert "models/p1.pt not found: evaluate needs a trained P1 and P2; run `approach-rl run`" in result.output
    assert "train-policy p2-other" not in result.output  # nothing was trained for a run that cannot finish
    assert not Paths().policy_model("p2_other").exists()


def test_extra_policy_seeds_are_tested_and_get_intervals(in_tmp, world, monkeypatch):
    import json

    import approach_rl.policy.net as net

    # imported before the patch: a module first imported under it (evaluate trains p2-other)
    # would bind the fake with `from ... import load_policy` for the rest of the session
    import approach_rl.policy.training  # noqa: F401
    from approach_rl import stages
    from approach_rl.evaluate.seeds import policy_pairs

    paths = Paths()
    world(paths)
    _fake_models(paths, monkeypatch)
    for which, k in (("p1", 3), ("p2", 4)):
        net.save_policy(net.PolicyNet(k, 12), paths.policy_model(which, 5), {})
        summary = paths.policy_seeds(which)
        summary.parent.mkdir(parents=True, exist_ok=True)
        summary.write_text(json.dumps({"seeds": [0, 5]}))
        # as `train-policy --seeds 2` records it
        stages.record(f"train-policy {which}", stages.StageSpec(
            {}, outputs=[paths.policy_model(which), summary]), paths)
    (in_tmp / "approach-rl.toml").write_text("[evaluate]\nfigures = []\nhtml = false\n" + TINY_P2)
    assert [s for s, _, _ in policy_pairs(paths)] == [0, 5]
    result = runner.invoke(app, ["evaluate", "--episodes", "60"])
    assert result.exit_code == 0, result.output
    assert set(pd.read_csv("reports/tables/episodes.csv")["seed"]) == {0, 5}
    assert "p1_success_rate_pct_seeds_lo" in pd.read_csv("reports/tables/table3.csv").columns
    # a later one-seed training run of P1 leaves the summary behind: the extra seed is stale
    stages.record("train-policy p1", stages.StageSpec({}, outputs=[paths.policy_model("p1")]),
                  paths)
    assert [s for s, _, _ in policy_pairs(paths)] == [0]


def test_policies_for_other_actions_stop_evaluate_before_p2_other_trains(in_tmp, world):
    # the CLI used to retrain and overwrite p2_other.pt first, then fail on p2.pt's outputs
    import approach_rl.policy.net as net

    paths = Paths()
    world(paths)
    paths.models.mkdir(parents=True, exist_ok=True)
    for which, k in (("p1", 3), ("p2", 4)):
        net.save_policy(net.PolicyNet(k, 12), paths.policy_model(which), {"sim_config": {}})
    (in_tmp / "approach-rl.toml").write_text("[sim]\nlast_steps_m = [0.0, 0.3]\n" + TINY_P2)
    result = runner.invoke(app, ["evaluate", "--episodes", "10"])
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "models/p2.pt: expected a policy for last_step_0.0m, last_step_0.3m" in " ".join(result.output.split())
    assert not paths.policy_model("p2_other").exists()


def test_a_policy_trained_in_another_world_is_named(in_tmp, world, monkeypatch):
    import approach_rl.policy.net as net
    from approach_rl import config
    from approach_rl.evaluate.stage import check_policies
    from approach_rl.sim.config import SimConfig

    paths = Paths()
    paths.models.mkdir(parents=True, exist_ok=True)
    for which, k in (("p1", 3), ("p2", 4)):
        net.save_policy(net.PolicyNet(k, 12), paths.policy_model(which),
                        {"sim_config": config.to_dict(SimConfig())})
    said = []
    monkeypatch.setattr("approach_rl.evaluate.stage.warn", said.append)
    check_policies(paths, SimConfig(), other=False)
    assert said == []
    # a P2-only setting: P1 does not read it, so only P2 is named
    check_policies(paths, SimConfig(r2_form="literal"), other=False)
    assert len(said) == 1 and "models/p2.pt was trained in another world ([sim] r2_form" in said[0]
    said.clear()
    check_policies(paths, SimConfig(fov_deg=30.0), other=False)
    assert [s.split(" was ")[0] for s in said] == ["models/p1.pt", "models/p2.pt"]
    assert "fov_deg 55.0 -> 30.0" in said[0] and "approach-rl train-policy p1" in said[0]


def test_a_new_prediction_cache_makes_evaluate_stale(tmp_path):
    from approach_rl import settings
    from approach_rl.evaluate.stage import spec

    p = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed",
              models=tmp_path / "models", reports=tmp_path / "reports")
    cfg = settings.load(quick=True)
    assert p.ar_predictions not in spec(cfg, p).inputs  # the stand-in recognizer: no file
    p.processed.mkdir(parents=True)
    p.ar_predictions.write_bytes(b"cache")
    assert p.ar_predictions in spec(cfg, p).inputs
