"""P2's multi-sample estimators: the leave-one-out baseline and the all-action gradient."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from approach_rl import config, policy, runner, settings
from approach_rl.errors import ConfigError
from approach_rl.paths import Paths
from approach_rl.policy.config import P2Config, PoliciesConfig
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.p2_batch import all_action_weights, leave_one_out, p2_batch, reward_scale
from approach_rl.policy.reinforce import Batch, loss
from approach_rl.sim.user_model import UserModel

# a budget that trains in about a second; the last steps it learns close ~88% of the gap
SHORT = {"episodes": 24_576, "episodes_per_update": 1_024, "test_episodes": 1_500,
         "epsilon_decay_episodes": 4_096, "lr_schedule": "constant", "entropy_coef": 0.01,
         "entropy_schedule": "constant", "checkpoint_every_updates": 0}


def train(which, *, paths, navigator, force=False, **overrides):
    cfg = settings.load(policy={"navigator": navigator, which: overrides})
    return runner.run_stage(policy.train_stage(which), cfg, paths=paths, force=force).result


@pytest.fixture
def project(in_tmp):
    paths = Paths()
    UserModel.paper().save(paths.user_model)
    return paths


def test_leave_one_out_baseline_on_a_hand_made_batch():
    # K = 3 samples (rows) of 2 states (columns)
    r = np.array([[1.0, -1.0], [2.0, -1.0], [6.0, -0.4]])
    w = leave_one_out(r)
    assert w[:, 0].tolist() == pytest.approx([1 - 4, 2 - 3.5, 6 - 1.5])
    assert w[:, 1].tolist() == pytest.approx([-1 + 0.7, -1 + 0.7, -0.4 + 1.0])
    assert w == pytest.approx(3 / 2 * (r - r.mean(axis=0)))
    with pytest.raises(ValueError, match="at least 2 samples"):
        leave_one_out(r[:1])


def test_all_action_weights_give_the_expected_policy_gradient():
    torch.manual_seed(0)
    net = PolicyNet(4)
    obs = torch.randn(5, 12)
    r = np.random.default_rng(0).normal(size=(5, 4))
    p = net.probs(obs.numpy())
    w = all_action_weights(p, r)
    assert w.sum(axis=1) == pytest.approx(np.zeros(5), abs=1e-5)  # centred under pi
    batch = Batch(obs=np.repeat(obs.numpy(), 4, axis=0), actions=np.tile(np.arange(4), 5),
                  returns=r.reshape(-1), episodes=5, weights=w.reshape(-1))
    total, _ = loss(net, batch, P2Config(entropy_coef=0.0))
    got = torch.autograd.grad(total, net.l3.bias)[0]
    # the gradient of -mean_s sum_a pi(a|s) r(s, a), by autograd through the softmax
    exact = -(torch.softmax(net(obs), dim=-1) * torch.as_tensor(r, dtype=torch.float32)).sum(1).mean()
    want = torch.autograd.grad(exact, net.l3.bias)[0]
    assert torch.allclose(got, want, atol=1e-6)


def test_reward_scale_is_the_std_under_the_policy():
    r = np.array([[0.0, 1.0], [0.0, 1.0]])
    assert reward_scale(r, np.array([[0.5, 0.5], [0.5, 0.5]])) == pytest.approx(0.5)
    assert reward_scale(r, np.array([[1.0, 0.0], [1.0, 0.0]])) == pytest.approx(0.0)
    assert reward_scale(r.reshape(1, -1)) == pytest.approx(0.5)


def test_k_samples_share_the_hand_overs_and_their_random_draws(project):
    from approach_rl.policy.world import last_step_env, load_world
    from approach_rl.sim.last_step import apply_last_step

    env = last_step_env(load_world(project, quiet=True), 64, "scripted")
    net = PolicyNet(4)
    batch, ep = p2_batch(env, net.probs, lambda p: np.arange(len(p)) % 4, seed=3,
                         estimator="sampled", samples_per_state=4, returns="none")
    assert batch.obs.shape == (256, 12) and batch.episodes == 64 and len(ep.success) == 64
    assert (batch.obs[:64] == batch.obs[64:128]).all()
    # sample k of state i is row k n + i; each replays the state with its own key's draws
    states = env._states
    r = batch.returns.reshape(4, 64)
    for k in range(4):
        again = apply_last_step(states, batch.actions[k * 64:(k + 1) * 64], world=env.world)
        assert (again["reward"] == r[k]).all()
    assert batch.weights == pytest.approx(leave_one_out(r).reshape(-1))


@pytest.mark.parametrize("options", [{"samples_per_state": 4}, {"estimator": "all_actions"}],
                         ids=["k4-leave-one-out", "all-actions"])
def test_multi_sample_p2_trains_and_beats_a_uniform_random_last_step(project, options):
    metrics = train("p2", paths=project, navigator="scripted", **SHORT, **options)
    gain = metrics["mean_reward"] - metrics["random_mean_reward"]
    gap = metrics["oracle_mean_reward"] - metrics["random_mean_reward"]
    assert gain > 0.5 * gap, metrics["gap_closed"]


def test_multi_sample_runs_are_reproducible(project):
    a = train("p2", paths=project, navigator="scripted", force=True, samples_per_state=3,
              episodes=2_048, episodes_per_update=512, test_episodes=200)
    b = train("p2", paths=project, navigator="scripted", force=True, samples_per_state=3,
              episodes=2_048, episodes_per_update=512, test_episodes=200)
    assert a == b


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"samples_per_state": 0}, "samples_per_state: expected at least 1"),
        ({"samples_per_state": 4, "returns": "value"}, r'"value" \(a learned V\(s\)\) is for one'),
        ({"estimator": "exact"}, "estimator"),
    ],
)
def test_bad_estimator_settings_are_config_errors(values, message):
    with pytest.raises(ConfigError, match=message):
        config.build(PoliciesConfig, {"p2": values}, where="policy")


class _Killed(Exception):
    pass


def test_multi_sample_resume_after_interruption_equals_uninterrupted(project, tmp_path):
    from approach_rl.policy.trainer import train_loop
    from approach_rl.policy.world import last_step_env, load_world

    world = load_world(project, quiet=True)
    cfg = P2Config(episodes=256 * 6, episodes_per_update=256, checkpoint_every_updates=2)
    full = train_loop(last_step_env(world, 256, "scripted"), cfg, which="p2")

    def die(k, row):
        if k == 2:  # update 3 done, the last checkpoint is update 2's
            raise _Killed

    ckpt = tmp_path / "p2.ckpt"
    with pytest.raises(_Killed):
        train_loop(last_step_env(world, 256, "scripted"), cfg, which="p2", checkpoint=ckpt,
                   on_update=die)
    resumed = train_loop(last_step_env(world, 256, "scripted"), cfg, which="p2", checkpoint=ckpt,
                         resume=True)
    assert resumed.resumed_from == 2
    a, b = full.net.state_dict(), resumed.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert resumed.curve == full.curve
