from __future__ import annotations

import pytest
from approach_rl import config, policy, runner, settings
from approach_rl.errors import ConfigError
from approach_rl.paths import Paths
from approach_rl.policy.config import PoliciesConfig
from approach_rl.sim import derive


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"p1": {"episodes_per_update": 0}}, r"\[policy\.p1\] episodes_per_update = 0: expected an integer in \[1, inf\)"),
        ({"p2": {"test_episodes": 0}}, r"\[policy\.p2\] test_episodes = 0: expected an integer in \[1, "),
        ({"p1": {"lr": 0.0}}, r"lr = 0.0: expected a number in \(0, inf\)"),
        ({"p1": {"epsilon_start": 1.5}}, r"epsilon_start = 1.5: expected a number in \[0, 1\]"),
    ],
)
def test_bad_policy_values_are_one_line_config_errors(values, message):
    with pytest.raises(ConfigError, match=message):
        config.build(PoliciesConfig, values, where="policy")


def test_the_action_table_in_the_toml_alone_changes_both_policies_end_to_end(in_tmp):
    """A fourth P1 action (a 0.2 m half step) and three last steps, set in approach-rl.toml
    only: train-policy p1 and p2 and evaluate use them everywhere."""
    import pandas as pd
    from approach_rl import evaluate

    toml = in_tmp / "approach-rl.toml"
    # r1_step_cost = 0 (Eq. 5 as printed): with a cost per step two half steps never pay
    toml.write_text("[sim]\nlast_steps_m = [0.0, 0.3, 0.6]\nr1_step_cost = 0.0\n"
                    "[sim.actions]\nFWD = [0.4, 0.0]\nL = [0.0, 30.0]\nR = [0.0, -30.0]\n"
                    "HALF = [0.2, 0.0]\n")
    paths = Paths()
    kw = {"episodes": 8192, "episodes_per_update": 256, "test_episodes": 300,
          "epsilon_decay_episodes": 2048}  # run --quick's P1 budget: near 100% success
    # P2 only has to train under the new table, not well: a quarter of the budget
    cfg = settings.load(toml, policy={"p1": kw, "p2": {**kw, "episodes": 2048}},
                        evaluate={"episodes": 300, "batch_episodes": 300})
    runner.run_stage(derive.STAGE, cfg, paths=paths)
    p1 = runner.run_stage(policy.train_stage("p1"), cfg, paths=paths).result
    runner.run_stage(policy.train_stage("p2"), cfg, paths=paths)
    assert policy.load_policy(paths.policy_model("p1")).n_actions == 4
    assert policy.load_policy(paths.policy_model("p2")).meta["actions"] == [
        "last_step_0.0m", "last_step_0.3m", "last_step_0.6m"]
    runner.run_stage(policy.other_reading_stage(), cfg, paths=paths)
    rep = runner.run_stage(evaluate.STAGE, cfg, paths=paths).result
    df = pd.read_csv(paths.reports / "tables" / "episodes.csv")
    letters = set("".join(df["p1_actions"].fillna("")))
    assert letters <= set("FLRH") and "H" in letters, letters  # the half step was taken
    assert "ls_a2_action" in df and "ls_a3_action" not in df
    t4 = pd.read_csv(paths.reports / "tables" / "table4.csv")
    assert list(t4["last_step"]) == ["Random", "0", "1", "2", "Lookup", "Lookup+d", "P2", "P2 sampled", "Bayes", "Oracle"]
    assert p1["success_rate"] > 0 and rep.headline["handovers"] > 0
