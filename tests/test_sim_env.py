from __future__ import annotations

import warnings

import approach_rl  # noqa: F401  (registers the envs)
import gymnasium as gym
import numpy as np
import pytest
from approach_rl import ACTIVITIES
from approach_rl.sim import END_REASONS
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step_env import LastStepEnv
from approach_rl.sim.navigator import scripted_actions
from approach_rl.sim.render import plot_episode
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv
from gymnasium.utils.env_checker import check_env

IDS = ["approach_rl/Approach-v0", "approach_rl/LastStep-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_check_env(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(env_id).unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id, cls", [(IDS[0], ApproachVectorEnv), (IDS[1], LastStepVectorEnv)])
def test_make_vec_returns_the_twin(env_id, cls):
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec, cls)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (3, 12) and obs.dtype == np.float32
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


def test_constructs_with_no_arguments_and_obs_in_space():
    for env in (ApproachEnv(), LastStepEnv()):
        obs, _ = env.reset(seed=1)
        assert env.observation_space.contains(obs)


def test_seeded_reset_is_deterministic():
    env = ApproachEnv()
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    v = ApproachVectorEnv(4)
    assert np.array_equal(v.reset(seed=3)[0], v.reset(seed=3)[0])


def test_reset_options_fix_the_activity():
    env = ApproachEnv()
    for k in range(6):
        _, info = env.reset(seed=k, options={"activity": k})
        assert info["activity"] == k
    v = ApproachVectorEnv(8)
    obs, info = v.reset(seed=0, options={"activity": 4})
    assert (info["activity"] == 4).all()
    for _ in range(30):  # auto-resets keep the activity of the reset's options
        obs, *_, info = v.step(scripted_actions(obs))
        assert (info["activity"] == 4).all()


def test_start_never_inside_the_stopping_range():
    v = ApproachVectorEnv(2000)
    _, info = v.reset(seed=0)
    hi = v.world.stop_hi[info["activity"]]
    assert (info["distance"] > hi).all()


def test_room_starts_cover_the_room():
    cfg = SimConfig(start="room")
    v = ApproachVectorEnv(4000, config=cfg)
    _, info = v.reset(seed=0)
    d = info["distance"]
    assert cfg.shoulder_width_m <= d.min() and d.max() <= cfg.room_radius_m
    # uniform over the disc's area: a quarter of the starts within half the radius
    assert abs((d < cfg.room_radius_m / 2).mean() - 0.25) < 0.03
    act = info["activity"]
    inside = (d >= v.world.stop_lo[act]) & (d <= v.world.stop_hi[act])
    assert 0.1 < inside.mean() < 0.5  # starts inside the stopping range happen
    obs, _ = v.reset(seed=1)
    assert (np.abs(obs[:, 1]) > np.deg2rad(150)).mean() > 0.1  # users behind the robot too
    with pytest.raises(Exception, match="room_radius_m"):
        ApproachEnv(config=SimConfig(start="room", room_radius_m=7.5))


@pytest.mark.parametrize("check, reason", [("every_step", "out_of_view"), ("end", "timeout")])
def test_view_check_every_step_ends_when_the_user_leaves_the_view(check, reason):
    env = ApproachEnv(config=SimConfig(view_check=check, start_bearing_deg=0.0,
                                       start_facing_spread_deg=0.0))
    obs, _ = env.reset(seed=0)
    assert abs(obs[1]) < 1e-6  # the user straight ahead, in view
    steps = 0
    while True:  # spin away in place: the user leaves the view on the first turn
        obs, r, term, trunc, info = env.step(1)
        steps += 1
        if term or trunc:
            break
    assert info["end_reason"] == reason and r == -10.0
    assert steps == (1 if check == "every_step" else env.world.cfg.max_steps)


def _run(env: ApproachEnv, policy, seed: int, options=None) -> tuple[str, list[float]]:
    obs, _ = env.reset(seed=seed, options=options)
    rewards = []
    for _ in range(200):
        obs, r, term, trunc, info = env.step(policy(obs))
        rewards.append(r)
        if term or trunc:
            return info["end_reason"], rewards
    raise AssertionError("episode did not end")


def test_success_too_far_and_timeout_are_reached():
    env = ApproachEnv()
    reason, rewards = _run(env, lambda o: int(scripted_actions(o[None])[0]), seed=0)
    assert reason == "success" and rewards[-1] == 10.0
    turns = iter([1] * 6)  # face away from the user, then walk
    reason, rewards = _run(env, lambda o: next(turns, 0), seed=0)
    assert reason == "too_far" and rewards[-1] == -10.0
    reason, rewards = _run(env, lambda o: 1, seed=0)  # spin in place
    assert reason == "timeout" and len(rewards) == env.world.cfg.max_steps
    cost = env.world.cfg.r1_step_cost  # a turn in place costs only the step cost
    assert rewards[:-1] == [-cost] * (len(rewards) - 1) and rewards[-1] == -10.0


def test_out_of_view_and_behind_are_reached():
    found = set()
    narrow = ApproachEnv(config=SimConfig(fov_deg=5.0))
    loose = ApproachEnv(config=SimConfig(start_facing_spread_deg=180.0))
    nav = lambda o: int(scripted_actions(o[None])[0])  # noqa: E731
    for seed in range(40):
        found.add(_run(narrow, nav, seed)[0])
        found.add(_run(loose, nav, seed)[0])
    assert {"out_of_view", "behind"} <= found


def test_terminated_versus_truncated():
    env = ApproachEnv(config=SimConfig(max_steps=3))
    env.reset(seed=0)
    out = [env.step(1) for _ in range(3)]
    assert out[-1][2] is False and out[-1][3] is True and out[-1][4]["end_reason"] == "timeout"
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(1)


def test_last_step_too_close():
    cfg = SimConfig(last_steps_m=(0.0, 0.3, 0.6, 1.5))
    env = LastStepEnv(config=cfg)
    env.reset(seed=0, options={"activity": 4})  # Iron, 1.8-3.0 m: 1.5 m lands below 1.8
    _, r, term, trunc, info = env.step(3)
    assert info["end_reason"] == "too_close" and r == cfg.last_step_failure_reward and term and not trunc


def test_every_end_reason_named():
    assert END_REASONS == ("", "success", "too_far", "too_close", "out_of_view", "behind", "timeout")


def test_invalid_action_is_a_clear_error():
    env = ApproachEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected 0..2 \(FWD, L, R\), got 5"):
        env.step(5)


def test_rendering():
    env = ApproachEnv(render_mode="rgb_array")
    obs, _ = env.reset(seed=2)
    for _ in range(3):
        obs, *_ = env.step(int(scripted_actions(obs[None])[0]))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    episode = env.episode()
    fig = plot_episode(**episode)
    assert fig.axes[0].get_title().startswith(ACTIVITIES[episode["activity"]])
    last = LastStepEnv(render_mode="rgb_array")
    last.reset(seed=0)
    last.step(1)
    assert last.render().shape[2] == 3


def test_config_errors_name_the_key(tmp_path):
    from approach_rl.errors import ConfigError
    from approach_rl.settings import load

    toml = tmp_path / "c.toml"
    toml.write_text("[sim.actions]\nFWD = [0.4, 0.0]\nL = [0.0, 200.0]\nR = [0.0, -30.0]\n")
    with pytest.raises(ConfigError, match=r"\[sim\]: actions: turns must be in \(-180, 180\)"):
        load(toml)
    toml.write_text("[sim]\nfov = 50\n")
    with pytest.raises(ConfigError, match="unknown key"):
        load(toml)
    with pytest.raises(ConfigError, match="too_far_m must exceed the farthest start"):
        ApproachEnv(config=SimConfig(too_far_m=5.0))


def test_registered_time_limit_and_the_envs_own_limit_end_the_same_step():
    limit = SimConfig().max_steps
    assert gym.spec(IDS[0]).max_episode_steps == limit and gym.spec(IDS[1]).max_episode_steps is None
    env = gym.make(IDS[0])
    env.reset(seed=0)
    out = [env.step(1) for _ in range(limit)]  # spin in place: only the limit ends it
    assert not any(term or trunc for _, _, term, trunc, _ in out[:-1])
    _, r, term, trunc, info = out[-1]
    # the env's own timeout (penalty, end reason) on the step the TimeLimit truncates
    assert trunc and not term and r == -10.0 and info["end_reason"] == "timeout" and info["steps"] == limit
    env.reset(seed=1)  # the TimeLimit's count restarts with the env's
    assert not any(env.step(1)[3] for _ in range(limit - 1)) and env.step(1)[3]
    # make_vec hands the registered limit to the twin as its own (no wrapper counting again)
    vec = gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.world.cfg.max_steps == limit
    short = gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=4)
    short.reset(seed=0)
    trunc = [short.step(np.ones(2, int))[3] for _ in range(4)]
    assert not np.any(trunc[:3]) and trunc[3].all()
    from approach_rl.errors import ConfigError

    with pytest.raises(ConfigError, match="max_episode_steps=50 disagrees with \\[sim\\] max_steps=7"):
        gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point", config=SimConfig(max_steps=7))


def _project(tmp_path):
    """A project folder with its own user model (PC's stopping range moved to 2.0-2.5 m)."""
    from approach_rl.paths import Paths
    from approach_rl.sim.config import ActivityOverride
    from approach_rl.sim.user_model import UserModel

    paths = Paths(processed=tmp_path / "data" / "processed")
    paths.processed.mkdir(parents=True)
    UserModel.paper().with_overrides({"PC": ActivityOverride(stopping_range_m=(2.0, 2.5))}).save(paths.user_model)
    return paths


def test_project_dir_uses_the_projects_user_model(tmp_path):
    paths = _project(tmp_path)
    default = gym.make(IDS[0]).unwrapped.world
    for world in (gym.make(IDS[0], project_dir=tmp_path).unwrapped.world,
                  gym.make(IDS[1], project_dir=str(tmp_path)).unwrapped.world,
                  gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                               project_dir=tmp_path).world,
                  gym.make_vec(IDS[1], num_envs=2, vectorization_mode="vector_entry_point",
                               project_dir=tmp_path).world):
        assert (world.stop_lo[0], world.stop_hi[0]) == (2.0, 2.5) != (default.stop_lo[0], default.stop_hi[0])
        assert len(world.pools.proba) == len(default.pools.proba)  # no ar_predictions.h5: the stand-in
    # with ar_predictions.h5 present the project's pools are used too: 5 windows per activity
    import h5py

    y = np.repeat(np.arange(6), 5)
    proba = np.full((30, 6), 0.1, np.float32)
    proba[np.arange(30), y] = 0.5
    with h5py.File(paths.ar_predictions, "w") as f:
        for m in ("wearable", "camera"):
            f[f"{m}/proba"], f[f"{m}/y"] = proba, y
    world = ApproachEnv(project_dir=tmp_path).world
    assert len(world.pools.proba) == 60 and len(default.pools.proba) != 60
    assert (world.stop_lo[0], world.stop_hi[0]) == (2.0, 2.5)
    from approach_rl.errors import ConfigError

    with pytest.raises(ConfigError, match="no such folder"):
        ApproachEnv(project_dir=tmp_path / "missing")


def test_room_start_below_the_range_fails_too_close_when_stepping_closer():
    from approach_rl.sim import core

    world = core.World.build(SimConfig(start="room"))
    b, *_ = core.start(world, np.arange(4000, dtype=np.uint64))
    below = np.flatnonzero((b.d < b.stop_lo) & (np.abs(b.alpha) < 0.3) & (b.x > 0))
    assert below.size
    e = b.take(below[:1])
    d0 = float(e.d[0])
    _, _, code, _, _ = core.step(world, e, np.array([1]))  # a turn: d unchanged, not over
    assert code[0] == 0 and abs(float(e.d[0]) - d0) < 1e-9
    e = b.take(below[:1])
    _, r, code, _, _ = core.step(world, e, np.array([0]))  # forward, towards the user
    assert END_REASONS[int(code[0])] == "too_close" and r[0] == world.cfg.r1_failure


def test_project_dir_reads_the_projects_sim_settings(tmp_path):
    # the envs read user_model.json and the cache, not approach-rl.toml: a project's own
    # [sim] (another r2 form, no step cost) was silently replaced by the defaults
    (tmp_path / "approach-rl.toml").write_text('[sim]\nfov_deg = 60\nr2_form = "literal"\n'
                                               'p2_failure_reward = -10\nmax_steps = 80\n')
    worlds = [gym.make(IDS[0], project_dir=tmp_path).unwrapped.world,
              gym.make(IDS[1], project_dir=tmp_path).unwrapped.world,
              gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point", project_dir=tmp_path).world,
              gym.make_vec(IDS[1], num_envs=2, vectorization_mode="vector_entry_point", project_dir=tmp_path).world]
    assert [(w.cfg.fov_deg, w.cfg.r2_form) for w in worlds] == [(60.0, "literal")] * 4
    # make_vec passes the registered limit (50) unasked: the project's 80 stands; another replaces it
    assert worlds[2].cfg.max_steps == 80
    assert gym.make_vec(IDS[0], num_envs=1, vectorization_mode="vector_entry_point", project_dir=tmp_path,
                        max_episode_steps=20).world.cfg.max_steps == 20
    # the action spaces come from the world too: five last steps in the file, five actions
    (tmp_path / "approach-rl.toml").write_text('[sim]\nlast_steps_m = [0.0, 0.2, 0.4, 0.6, 0.8]\n'
                                               '[policy.p2]\nepisodes_per_update = 99999999\n')
    vec = gym.make_vec(IDS[1], num_envs=2, vectorization_mode="vector_entry_point", project_dir=tmp_path)
    assert vec.single_action_space.n == 5 == gym.make(IDS[1], project_dir=tmp_path).action_space.n
    (tmp_path / "approach-rl.toml").write_text('[sim]\nfov_deg = 60\n')
    given = SimConfig()  # a config passed in wins over the project's file
    assert ApproachEnv(config=given, project_dir=tmp_path).world.cfg == given
    from approach_rl.errors import ConfigError

    (tmp_path / "approach-rl.toml").write_text('[sim]\nfov_deg = "wide"\n')
    with pytest.raises(ConfigError, match=r"approach-rl.toml: \[sim\] fov_deg"):
        ApproachEnv(project_dir=tmp_path)


@pytest.mark.parametrize("options, message", [
    ({"activity": 2.7}, "activity: expected an integer in 0..5"),  # was read as 2
    ({"activty": 2}, "options: expected 'activity', got activty"),  # was ignored: a random activity
    ({"activity": [0, 1, 2]}, "activity: expected an integer in 0..5"),  # was numpy's broadcast error
    ({"activity": 6}, "activity must be in 0..5"),
])
def test_reset_options_are_checked_in_the_single_envs(options, message):
    for env in (ApproachEnv(), LastStepEnv()):
        with pytest.raises(ValueError, match=message):
            env.reset(seed=0, options=options)


@pytest.mark.parametrize("reply", [
    lambda o: np.full(len(o), -1),  # was read as R (from the end)
    lambda o: np.full(len(o), 0.7),  # was cast to FWD
    lambda o: np.zeros((len(o), 1), np.int64),
    lambda o: 0,
])
def test_a_navigator_reply_that_is_not_one_action_per_observation_is_refused(reply):
    with pytest.raises(ValueError, match=r"the navigator or policy played: expected \d+ integer actions in 0..2"):
        LastStepEnv(navigator=reply).reset(seed=0)


def test_a_trained_p1_net_is_a_navigator_as_it_is():
    # docs/simulation.md names "a trained P1"; passing the net (callable: it gives logits) crashed
    import torch
    from approach_rl.policy.net import PolicyNet

    torch.manual_seed(0)
    net = PolicyNet(n_actions=3)
    last = [m for m in net.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():  # a net that walks straight on: the default starts face the user
        last.weight.zero_()
        last.bias.copy_(torch.tensor([5.0, 0.0, 0.0]))
    obs, info = LastStepEnv(navigator=net).reset(seed=0)
    assert obs.shape == (12,) and info["activity_name"] in ACTIVITIES
