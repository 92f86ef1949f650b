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
        ({"p1": {"episodes_per_update": 0}}, r"\[policy\.p1\]: episodes_per_update: expected at least 1"),
        ({"p2": {"test_episodes": 0}}, r"test_episodes: expected at least 1"),
        ({"p1": {"lr": 0.0}}, r"lr: expected > 0"),
        ({"p1": {"epsilon_start": 1.5}}, r"epsilon_start: expected a value in \[0, 1\]"),
    ],
)
def test_bad_policy_values_are_one_line_config_errors(values, message):
    with pytest.raises(ConfigError, match=message):
        config.build(PoliciesConfig, values, where="policy")


def test_p2_refuses_a_step_table_it_cannot_act_on(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[sim]\nlast_steps_m = [0.0, 0.3, 0.6]\n")
    paths = Paths()
    cfg = settings.load(policy={"navigator": "scripted",
                                "p2": {"episodes": 256, "episodes_per_update": 256,
                                       "test_episodes": 64}})
    runner.run_stage(derive.STAGE, cfg, paths=paths)
    with pytest.raises(ConfigError, match=r"\[sim\] last_steps_m: P2 has 4 actions, got 3"):
        runner.run_stage(policy.train_stage("p2"), cfg, paths=paths)
