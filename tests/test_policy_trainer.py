"""REINFORCE and the training loop on the real collectors, at small budgets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from approach_rl import config, errors, policy, runner, seeding, settings
from approach_rl.errors import ConfigError
from approach_rl.policy.collect import LastStepTable, P1Collector, P2Collector, leave_one_out
from approach_rl.policy.config import P2Config, PoliciesConfig, PolicyConfig
from approach_rl.policy.net import PolicyNet, sample
from approach_rl.policy.optim import Adam
from approach_rl.policy.reinforce import (
    Batch,
    behaviour_actions,
    centre,
    discounted_returns,
    entropy_coef_at,
    epsilon,
    loss,
    lr_at,
    update,
)
from approach_rl.policy.trainer import _stop, train_loop
from approach_rl.sim import core
from approach_rl.sim.last_step import apply_last_step
from approach_rl.sim.navigator import resolve_navigator
from approach_rl.sim.rollout import (
    eval_reset_seed,
    generate_handovers,
    play,
    seed_keys,
    train_reset_seed,
)
from approach_rl.sim.user_model import UserModel

WORLD = core.World.build(user_model=UserModel.paper())
TINY = PolicyConfig(episodes=256 * 12, episodes_per_update=256, lr=1e-2, epsilon_start=0.2,
                    epsilon_decay_episodes=1_500, checkpoint_every_updates=3)


def _greedy_success(net: PolicyNet, n: int = 2_000) -> float:
    keys = seed_keys(eval_reset_seed(5), n)
    return float(play(WORLD, keys, lambda obs: net.act(obs, greedy=True)).success.mean())


def _uniform_success(n: int = 2_000) -> float:
    g = seeding.rng(0, "uniform")
    keys = seed_keys(eval_reset_seed(5), n)
    return float(play(WORLD, keys, lambda obs: g.integers(0, 3, len(obs))).success.mean())


def test_discounted_returns_stop_at_episode_end():
    r = np.array([[0.0, 1.0], [0.0, 5.0], [10.0, 7.0]])
    alive = np.array([[True, True], [True, False], [True, False]])
    g = discounted_returns(r, alive, 0.5)
    assert g[:, 0].tolist() == [2.5, 5.0, 10.0]
    assert g[:, 1].tolist() == [1.0, 0.0, 0.0]


def test_centre_normalize_baseline_none():
    g = np.array([1.0, 2.0, 3.0])
    assert np.allclose(centre(g, "baseline"), [-1, 0, 1])
    assert np.allclose(centre(g, "normalize"), [-1.2247449, 0, 1.2247449])
    assert centre(g, "none") is g


def test_epsilon_decreases_linearly_then_stays():
    cfg = PolicyConfig(epsilon_start=0.4, epsilon_end=0.1, epsilon_decay_episodes=100)
    assert [epsilon(cfg, e) for e in (0, 50, 100, 1000)] == pytest.approx([0.4, 0.25, 0.1, 0.1])


def test_sampling_follows_the_probabilities():
    rng = seeding.rng(1, "t")
    p = np.tile([0.2, 0.5, 0.3], (20_000, 1))
    counts = np.bincount(sample(p, rng.random(20_000)), minlength=3) / 20_000
    assert counts == pytest.approx([0.2, 0.5, 0.3], abs=0.02)
    assert (behaviour_actions(p, 0.0, rng, "greedy") == 1).all()
    explored = behaviour_actions(p, 1.0, rng)
    assert np.bincount(explored, minlength=3) / 20_000 == pytest.approx([1 / 3] * 3, abs=0.02)


def test_sampling_is_the_inverse_cdf_draw_exactly():
    # sample() counts cumulative sums column by column for speed; it must pick the action the
    # textbook cumsum form picks, bit for bit (training runs and their model files stay the same)
    rng = np.random.default_rng(3)
    for k in (2, 3, 4, 7):
        for dtype in (np.float32, np.float64):
            p = rng.dirichlet(np.full(k, 0.3), 5_000).astype(dtype)
            p[::7] = np.eye(k)[rng.integers(k)]
            u = rng.random(5_000)
            u[::11], u[::13] = 0.0, np.nextafter(1.0, 0.0)
            cdf = np.cumsum(p, axis=1)
            want = np.minimum((u[:, None] * cdf[:, -1:] >= cdf).sum(axis=1), k - 1)
            got = sample(p, u)
            assert got.dtype == np.int64 and (got == want).all(), (k, dtype)


def test_train_and_test_seeds_never_meet():
    n = 64
    train_seeds = {train_reset_seed(s, k, n) + i for s in range(3) for k in range(100) for i in range(n)}
    test_seeds = {eval_reset_seed(t) + i for t in range(3) for i in range(9_000)}
    assert len(train_seeds) == 3 * 100 * n and not train_seeds & test_seeds


def test_lr_and_entropy_schedules():
    base = PolicyConfig(lr=1e-2, entropy_coef=0.1)
    assert lr_at(base, 7, 10) == 1e-2 and entropy_coef_at(base, 7, 10) == 0.1
    cos = dataclasses.replace(base, lr_schedule="cosine", entropy_schedule="linear",
                              entropy_coef_end=0.02)
    assert [lr_at(cos, k, 11) for k in (0, 5, 10)] == pytest.approx([1e-2, 0.5e-2, 0.0])
    assert [entropy_coef_at(cos, k, 11) for k in (0, 10)] == pytest.approx([0.1, 0.02])
    assert lr_at(cos, 0, 1) == 1e-2


def test_a_non_finite_loss_stops_training_with_an_error():
    net = PolicyNet(3)
    batch = Batch(obs=np.zeros((4, 12), np.float32), actions=np.zeros(4, np.int64),
                  weights=np.array([np.nan, 1, 1, 1]))
    with pytest.raises(errors.ApproachRLError, match="diverged"):
        update(net, Adam(net.parameters(), lr=1e-2), batch, lr=1e-2, entropy_coef=0.0)


@pytest.mark.parametrize("returns", ["none", "normalize"])
def test_p1_batch_is_every_step_of_every_episode_once(returns):
    cfg = dataclasses.replace(TINY, gamma=0.9, returns=returns)
    collect, net = P1Collector(WORLD, cfg), PolicyNet(3)
    batch, stats = collect(0, net, lambda p: p.argmax(1))
    ep = play(WORLD, collect.keys(0), lambda obs: net.probs(obs).argmax(1), trace=True)
    assert len(batch.obs) == ep.steps.sum() and stats["mean_length"] == ep.steps.mean()
    np.testing.assert_array_equal(batch.obs, ep.obs[ep.alive])
    np.testing.assert_array_equal(batch.actions, ep.actions[ep.alive])
    # each step's weight is its own discounted return (gamma 0.9), centred as configured,
    # written out by hand over each episode's rewards
    g = []
    for i in range(ep.rewards.shape[1]):
        r = ep.rewards[ep.alive[:, i], i]
        g.append([sum(r[u] * 0.9 ** (u - t) for u in range(t, len(r))) for t in range(len(r))])
    by_time = np.full(ep.rewards.shape, np.nan)
    for i, gi in enumerate(g):
        by_time[ep.alive[:, i], i] = gi
    expect = by_time[ep.alive]
    if returns == "normalize":
        expect = (expect - expect.mean()) / (expect.std() + 1e-8)
    assert batch.weights == pytest.approx(expect, rel=1e-9, abs=1e-9)


def test_short_training_beats_uniform_random_by_a_clear_margin():
    result = train_loop(P1Collector(WORLD, TINY), 3, TINY, which="p1")
    trained, uniform = _greedy_success(result.net), _uniform_success()
    assert trained > uniform + 0.2, (trained, uniform)
    assert result.episodes == TINY.episodes and len(result.curve) == 12


def test_two_runs_with_one_seed_give_identical_weights():
    a = train_loop(P1Collector(WORLD, TINY), 3, TINY, which="p1").net.state_dict()
    b = train_loop(P1Collector(WORLD, TINY), 3, TINY, which="p1").net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    other = dataclasses.replace(TINY, seed=1)
    c = train_loop(P1Collector(WORLD, other), 3, other, which="p1").net.state_dict()
    assert not torch.equal(a["l1.weight"], c["l1.weight"])


class _Killed(Exception):
    pass


@pytest.mark.parametrize("which", ["p1", "p2"])
def test_resume_after_interruption_equals_uninterrupted(tmp_path, which):
    cfg = TINY if which == "p1" else P2Config(episodes=256 * 6, episodes_per_update=256,
                                              checkpoint_every_updates=2)
    make = (lambda: P1Collector(WORLD, cfg)) if which == "p1" else (
        lambda: P2Collector(WORLD, cfg, "scripted"))
    n_actions = 3 if which == "p1" else 4
    full = train_loop(make(), n_actions, cfg, which=which)
    stop_after = 4 if which == "p1" else 2  # the last checkpoint is then update 3's / 2's

    def die(k, row):
        if k == stop_after:
            raise _Killed

    ckpt = tmp_path / "x.ckpt"
    with pytest.raises(_Killed):
        train_loop(make(), n_actions, cfg, which=which, checkpoint_path=ckpt, on_update=die)
    resumed = train_loop(make(), n_actions, cfg, which=which, checkpoint_path=ckpt, resume=True)
    assert resumed.resumed_from == (3 if which == "p1" else 2)
    a, b = full.net.state_dict(), resumed.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert resumed.curve == full.curve


def test_a_run_without_resume_says_it_replaces_an_interrupted_runs_checkpoint(tmp_path, monkeypatch):
    import approach_rl.policy.trainer as trainer

    said: list[str] = []
    monkeypatch.setattr(trainer, "warn", said.append)
    ckpt = tmp_path / "p1.ckpt"
    cfg = dataclasses.replace(TINY, episodes=256 * 3)
    train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt)
    assert said == []  # nothing there to lose
    train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt)
    assert len(said) == 1 and str(ckpt) in said[0] and "--resume" in said[0]


def test_a_damaged_checkpoint_says_what_to_do(tmp_path):
    ckpt = tmp_path / "p1.ckpt"
    cfg = dataclasses.replace(TINY, episodes=256 * 3)
    train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt)
    ckpt.write_bytes(ckpt.read_bytes()[: ckpt.stat().st_size // 2])  # a copy cut short
    with pytest.raises(errors.InputError, match=r"p1.ckpt: .*; delete it, or rerun without --resume") as e:
        train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt, resume=True)
    assert "\n" not in str(e.value)


def test_resume_refuses_a_checkpoint_of_another_config(tmp_path):
    ckpt = tmp_path / "p1.ckpt"
    cfg = dataclasses.replace(TINY, episodes=256 * 3)
    train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt, fingerprint="a")
    with pytest.raises(errors.ConfigError, match="another config"):
        train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1", checkpoint_path=ckpt,
                   fingerprint="b", resume=True)


def test_stopping_rule_compares_the_last_window_with_the_one_before():
    cfg = dataclasses.replace(TINY, stop_window_updates=2, stop_tolerance=0.01, stop_min_episodes=0)

    def curve(rates):
        return [{"success_rate": r, "episodes": 256 * (i + 1)} for i, r in enumerate(rates)]

    assert not _stop(curve([0.1, 0.2, 0.5, 0.6]), cfg)  # still rising
    assert not _stop(curve([0.6, 0.5, 0.2, 0.1]), cfg)  # falling
    assert _stop(curve([0.1, 0.1, 0.5, 0.5, 0.501, 0.5]), cfg)  # the last two windows agree
    assert not _stop(curve([0.5, 0.5, 0.5]), cfg)  # fewer than two windows yet
    late = dataclasses.replace(cfg, stop_min_episodes=256 * 7)
    assert not _stop(curve([0.5] * 6), late) and _stop(curve([0.5] * 7), late)


def test_stopping_rule_ends_training_once_success_is_flat():
    cfg = dataclasses.replace(TINY, episodes=256 * 40, stop_window_updates=2, stop_tolerance=0.5,
                              stop_min_episodes=256 * 5)
    result = train_loop(P1Collector(WORLD, cfg), 3, cfg, which="p1")
    assert result.stopped_early and result.updates == 5


def test_leave_one_out_baseline_on_a_hand_made_batch():
    r = np.array([[1.0, -1.0], [2.0, -1.0], [6.0, -0.4]])  # K = 3 samples of 2 states
    w = leave_one_out(r)
    assert w[:, 0].tolist() == pytest.approx([1 - 4, 2 - 3.5, 6 - 1.5])
    assert w[:, 1].tolist() == pytest.approx([-1 + 0.7, -1 + 0.7, -0.4 + 1.0])
    with pytest.raises(ValueError, match="at least 2 samples"):
        leave_one_out(r[:1])


@pytest.mark.parametrize("returns", ["none", "normalize"])
def test_k_samples_share_the_hand_overs_and_their_random_draws(returns):
    cfg = P2Config(episodes_per_update=64, samples_per_state=4, returns=returns)
    collect = P2Collector(WORLD, cfg, "scripted")
    # % 3 over 4 x 64 rows: the samples of one state take different last steps
    batch, _ = collect(3, PolicyNet(4), lambda p: np.arange(len(p)) % 3)
    rows = batch.obs[batch.obs_index]  # the K samples of a state share its observation row
    assert batch.obs.shape == (64, 12) and rows.shape == (256, 12)
    assert (rows[:64] == rows[64:128]).all()
    states = collect.states(3)
    r = np.stack([apply_last_step(states, batch.actions[k * 64:(k + 1) * 64], world=WORLD)["reward"]
                  for k in range(4)])
    expect = leave_one_out(r).reshape(-1)
    if returns == "normalize":
        expect = expect / (r.std() + 1e-8)
    assert np.abs(expect).max() > 0.1  # rewards that differ, so the weights are not all 0
    assert batch.weights == pytest.approx(expect)


def test_the_pool_built_in_one_batch_is_each_update_built_alone():
    cfg = P2Config(episodes=5 * 32, episodes_per_update=32, handover_pool_updates=3, seed=4)
    collect = P2Collector(WORLD, cfg, "scripted")
    assert collect.states(4) is collect.states(1) and len(collect.pool) == 3
    for k in range(3):
        alone = generate_handovers(WORLD, seed_keys(train_reset_seed(4, k, 32), 32), resolve_navigator("scripted", WORLD.cfg))
        states, table = collect.pool[k]
        for f in dataclasses.fields(alone):
            np.testing.assert_array_equal(getattr(states, f.name), getattr(alone, f.name), err_msg=f"{k} {f.name}")
        expect = LastStepTable.of(alone, WORLD)
        np.testing.assert_array_equal(table.reward, expect.reward)
        np.testing.assert_array_equal(table.success, expect.success)


def test_shared_observation_rows_give_the_loss_of_the_tiled_batch():
    cfg = P2Config(episodes_per_update=64, samples_per_state=4)
    collect = P2Collector(WORLD, cfg, "scripted")
    net = PolicyNet(4)
    batch, _ = collect(1, net, lambda p: np.random.default_rng(0).integers(0, 4, len(p)))
    assert np.abs(batch.weights).max() > 0.1  # samples of a state differ: the policy-gradient term counts
    tiled = Batch(obs=batch.obs[batch.obs_index], actions=batch.actions, weights=batch.weights)
    batch.logits = None  # the collector's graph serves one backward; each loss runs its own
    grads = []
    for b in (batch, tiled):
        net.zero_grad()
        total, h = loss(net, b, 0.3)
        total.backward()
        grads.append((float(total.detach()), h, [p.grad.clone() for p in net.parameters()]))
    (shared, h_shared, g_shared), (full, h_full, g_full) = grads
    assert shared == pytest.approx(full, rel=1e-6) and h_shared == pytest.approx(h_full, rel=1e-6)
    for a, b in zip(g_shared, g_full, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)


def train(which, *, paths, navigator=None, force=False, **overrides):
    """``approach-rl train-policy <which>`` from Python, flags over the defaults."""
    cfg = settings.load(None, policy={"navigator": navigator, which: overrides})
    return runner.run_stage(policy.train_stage(which), cfg, paths=paths, force=force).result



def test_p2_trains_and_beats_a_uniform_random_last_step(paper_project):
    metrics = train("p2", paths=paper_project, navigator="scripted", episodes=24_576,
                    episodes_per_update=1_024, test_episodes=1_500, lr_schedule="constant",
                    entropy_coef=0.01, entropy_schedule="constant", checkpoint_every_updates=0)
    gain = metrics["mean_reward"] - metrics["random_mean_reward"]
    gap = metrics["oracle_mean_reward"] - metrics["random_mean_reward"]
    assert gain > 0.5 * gap, metrics["p2_share_random_to_oracle"]


def test_p2_runs_are_reproducible(paper_project):
    kw = {"samples_per_state": 3, "episodes": 2_048, "episodes_per_update": 512, "test_episodes": 200}
    a = train("p2", paths=paper_project, navigator="scripted", force=True, **kw)
    b = train("p2", paths=paper_project, navigator="scripted", force=True, **kw)
    assert a == b


def test_bad_p2_settings_are_config_errors():
    with pytest.raises(ConfigError, match=r"\[policy\.p2\] samples_per_state = 0: expected an integer in \[1, inf\)"):
        config.build(PoliciesConfig, {"p2": {"samples_per_state": 0}}, where="policy")
