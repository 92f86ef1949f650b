from __future__ import annotations

import numpy as np
import pytest
from approach_rl import ACTIVITIES
from approach_rl.errors import ApproachRLError
from approach_rl.sim import END_REASONS
from approach_rl.sim.config import SimConfig
from approach_rl.sim.navigator import scripted_actions
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv


def test_scripted_actions_turn_toward_the_user():
    obs = np.zeros((3, 12), np.float32)
    obs[:, 1] = [0.5, -0.5, 0.1]
    assert scripted_actions(obs).tolist() == [1, 2, 0]


def test_scripted_navigator_succeeds_in_at_least_98_percent_per_activity():
    env = ApproachVectorEnv(3000)
    obs, info = env.reset(seed=123)
    activity = info["activity"].copy()
    code = np.zeros(3000, np.int64)
    for _ in range(env.world.cfg.max_steps):
        obs, *_, info = env.step(scripted_actions(obs))
        first = (code == 0) & (info["end_code"] != 0)
        code[first] = info["end_code"][first]
    assert (code != 0).all()
    for k, name in enumerate(ACTIVITIES):
        rate = (code[activity == k] == END_REASONS.index("success")).mean()
        assert rate >= 0.98, f"{name}: {rate:.3f}"


def test_callable_navigator_and_giving_up():
    calls = []

    def nav(obs):
        calls.append(obs.shape)
        return scripted_actions(obs)

    env = LastStepVectorEnv(4, navigator=nav)
    env.reset(seed=0)
    assert calls and calls[0] == (4, 12)
    spinner = LastStepVectorEnv(
        2, config=SimConfig(navigator_max_attempts=3), navigator=lambda obs: np.ones(len(obs), int)
    )
    with pytest.raises(ApproachRLError, match="navigator failed"):
        spinner.reset(seed=0)
    with pytest.raises(ValueError, match="navigator"):
        LastStepVectorEnv(2, navigator="p9")


def test_a_navigator_that_cannot_succeed_is_named_with_how_it_failed():
    # a navigator that only turns: no approach reaches a stopping range (a max_steps too short
    # for any approach is refused by the config itself); the message says how they ended
    import numpy as np
    from approach_rl.errors import ApproachRLError
    from approach_rl.sim import core, rollout
    from approach_rl.sim.config import SimConfig

    w = core.World.build(SimConfig(max_steps=5, navigator_max_attempts=3))
    with pytest.raises(ApproachRLError, match=r"failed 3 approaches in a row for 50 of 50 hand-overs "
                       r"\(the last tries ended 100% timeout\).*max_steps"):
        rollout.generate_handovers(w, rollout.seed_keys(0, 50), lambda obs: np.ones(len(obs), dtype=np.int64))
