from __future__ import annotations

import numpy as np
import pytest
import torch
from approach_rl import errors, seeding
from approach_rl.policy.config import PolicyConfig
from approach_rl.policy.net import PolicyNet, sample
from approach_rl.policy.reinforce import behaviour_actions, discounted_returns, epsilon, weights
from approach_rl.policy.rollout import rollout
from approach_rl.policy.trainer import eval_reset_seed, train_loop, train_reset_seed
from test_policy_toy import ToyVectorEnv

TINY = PolicyConfig(
    episodes=256 * 12,
    episodes_per_update=256,
    lr=1e-2,
    epsilon_start=0.2,
    epsilon_decay_episodes=1_500,
    checkpoint_every_updates=3,
    num_threads=1,
)


def _uniform_success(env: ToyVectorEnv) -> float:
    net = PolicyNet(3)
    rng = seeding.rng(0, "uniform")
    _, ep = rollout(env, net.probs, lambda p: rng.integers(0, 3, p.shape[0]), seed=99, gamma=1.0,
                    max_steps=100, collect=False)
    return float(ep.success.mean())


def _greedy_success(env: ToyVectorEnv, net: PolicyNet) -> float:
    _, ep = rollout(env, net.probs, lambda p: p.argmax(1), seed=99, gamma=1.0, max_steps=100,
                    collect=False)
    return float(ep.success.mean())


def test_discounted_returns_stop_at_episode_end():
    r = np.array([[0.0, 1.0], [0.0, 5.0], [10.0, 7.0]])
    alive = np.array([[True, True], [True, False], [True, False]])
    g = discounted_returns(r, alive, 0.5)
    assert g[:, 0].tolist() == [2.5, 5.0, 10.0]
    assert g[:, 1].tolist() == [1.0, 0.0, 0.0]


def test_weights_normalize_and_baseline():
    g = np.array([1.0, 2.0, 3.0])
    assert np.allclose(weights(g, "baseline"), [-1, 0, 1])
    assert np.isclose(weights(g, "normalize").std(), 1.0)
    assert weights(g, "none") is g


def test_epsilon_decreases_linearly_then_stays():
    cfg = PolicyConfig(epsilon_start=0.4, epsilon_end=0.1, epsilon_decay_episodes=100)
    assert [epsilon(cfg, e) for e in (0, 50, 100, 1000)] == pytest.approx([0.4, 0.25, 0.1, 0.1])


def test_sampling_follows_the_probabilities():
    rng = seeding.rng(1, "t")
    p = np.tile([0.2, 0.5, 0.3], (20_000, 1))
    counts = np.bincount(sample(p, rng.random(20_000)), minlength=3) / 20_000
    assert counts == pytest.approx([0.2, 0.5, 0.3], abs=0.02)
    greedy = behaviour_actions(p, 0.0, rng, "greedy")
    assert (greedy == 1).all()
    explored = behaviour_actions(p, 1.0, rng)
    assert np.bincount(explored, minlength=3) / 20_000 == pytest.approx([1 / 3] * 3, abs=0.02)


def test_train_and_test_seeds_never_meet():
    n = 64  # env i of a reset with seed s is seeded s + i
    train = {train_reset_seed(s, k, n) + i for s in range(3) for k in range(100) for i in range(n)}
    test = {eval_reset_seed(t) + i for t in range(3) for i in range(9_000)}
    assert len(train) == 3 * 100 * n and not train & test


def test_short_training_beats_uniform_random_by_a_clear_margin():
    env = ToyVectorEnv(256)
    result = train_loop(env, TINY, which="p1")
    test_env = ToyVectorEnv(2_000)
    trained, uniform = _greedy_success(test_env, result.net), _uniform_success(test_env)
    assert trained > uniform + 0.2, (trained, uniform)
    assert result.episodes == TINY.episodes and len(result.curve) == 12


def test_two_runs_with_one_seed_give_identical_weights():
    a = train_loop(ToyVectorEnv(256), TINY, which="p1").net.state_dict()
    b = train_loop(ToyVectorEnv(256), TINY, which="p1").net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    c = train_loop(ToyVectorEnv(256), PolicyConfig(**{**TINY.__dict__, "seed": 1}), which="p1")
    assert not torch.equal(a["l1.weight"], c.net.state_dict()["l1.weight"])


class _Killed(Exception):
    pass


def test_resume_after_interruption_equals_uninterrupted(tmp_path):
    ckpt = tmp_path / "p1.ckpt"
    full = train_loop(ToyVectorEnv(256), TINY, which="p1")

    def die(k, row):
        if k == 6:  # after the checkpoint of update 6, before update 7 is saved
            raise _Killed

    with pytest.raises(_Killed):
        train_loop(ToyVectorEnv(256), TINY, which="p1", checkpoint=ckpt, on_update=die)
    resumed = train_loop(ToyVectorEnv(256), TINY, which="p1", checkpoint=ckpt, resume=True)
    assert resumed.resumed_from == 6
    a, b = full.net.state_dict(), resumed.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert resumed.curve == full.curve


def test_resume_refuses_a_checkpoint_of_another_config(tmp_path):
    ckpt = tmp_path / "p1.ckpt"
    cfg = PolicyConfig(**{**TINY.__dict__, "episodes": 256 * 3})
    train_loop(ToyVectorEnv(256), cfg, which="p1", checkpoint=ckpt, fingerprint="a")
    with pytest.raises(errors.ConfigError, match="another config"):
        train_loop(ToyVectorEnv(256), cfg, which="p1", checkpoint=ckpt, fingerprint="b", resume=True)


def test_stopping_rule_ends_training_once_success_is_flat():
    cfg = PolicyConfig(**{**TINY.__dict__, "episodes": 256 * 40, "stop_window_updates": 2,
                          "stop_tolerance": 0.5, "stop_min_episodes": 256 * 5})
    result = train_loop(ToyVectorEnv(256), cfg, which="p1")
    assert result.stopped_early and result.updates == 5


def test_p2_trains_on_one_step_episodes():
    cfg = PolicyConfig(episodes=512 * 10, episodes_per_update=512, lr=2e-2, gamma=1.0,
                       num_threads=1)
    result = train_loop(ToyVectorEnv(512, last_step=True), cfg, which="p2")
    assert result.net.n_actions == 4
    assert result.curve[-1]["mean_length"] == 1.0
    assert result.curve[-1]["mean_return"] > result.curve[0]["mean_return"]


def test_lr_and_entropy_schedules():
    import dataclasses

    from approach_rl.policy.reinforce import entropy_coef_at, lr_at

    base = PolicyConfig(lr=1e-2, entropy_coef=0.1)
    assert lr_at(base, 7, 10) == 1e-2 and entropy_coef_at(base, 7, 10) == 0.1
    cos = dataclasses.replace(base, lr_schedule="cosine", lr_end_factor=0.1)
    assert lr_at(cos, 0, 11) == pytest.approx(1e-2)
    assert lr_at(cos, 5, 11) == pytest.approx(0.55e-2)
    assert lr_at(cos, 10, 11) == pytest.approx(1e-3)
    lin = dataclasses.replace(base, lr_schedule="linear", entropy_schedule="linear",
                              entropy_coef_end=0.02)
    assert lr_at(lin, 5, 11) == pytest.approx(0.5e-2) and lr_at(lin, 10, 11) == pytest.approx(0.0)
    assert entropy_coef_at(lin, 0, 11) == pytest.approx(0.1)
    assert entropy_coef_at(lin, 10, 11) == pytest.approx(0.02)
    assert lr_at(lin, 0, 1) == pytest.approx(1e-2)
