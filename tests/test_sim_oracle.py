from __future__ import annotations

import numpy as np
import pytest
from approach_rl.sim import core, oracle, rng
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import apply_last_step
from approach_rl.sim.navigator import resolve_navigator
from approach_rl.sim.oracle import expected_last_step_rewards, oracle_actions
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.rollout import generate_handovers


def _states(world: core.World, n: int, seed: int = 0):
    keys = rng.episode_keys(rng.seed_key(np.arange(seed, seed + n)), np.zeros(n, np.uint64))
    return generate_handovers(world, keys, resolve_navigator("scripted", world.cfg))


@pytest.mark.parametrize("form", ["literal", "product"])
def test_oracle_matches_monte_carlo(form):
    world = core.World.build(SimConfig(r2_form=form))
    states = _states(world, 300)
    expected = expected_last_step_rewards(states, world=world)
    assert expected.shape == (300, 4)
    g = np.random.default_rng(0)

    def fresh():  # the same states with other episode keys: fresh draws after the step
        s = states.take(np.arange(300))
        s.key = g.integers(0, 2**63, size=300).astype(np.uint64)
        return s

    for k in range(4):
        draws = [apply_last_step(fresh(), np.full(300, k), world=world)["reward"] for _ in range(200)]
        mc = np.mean(draws, axis=0)
        assert np.abs(mc - expected[:, k]).max() < 0.05
        assert abs(mc.mean() - expected[:, k].mean()) < 0.005


@pytest.mark.parametrize("form", ["product", "literal"])
def test_default_failure_reward_keeps_the_oracle_from_failing(form):
    world = core.World.build(SimConfig(r2_form=form))
    states = _states(world, 2000)
    out = apply_last_step(states, oracle_actions(states, world=world), world=world)
    assert out["success"].all()
    moved = oracle_actions(states, world=world) > 0
    assert 0.3 < moved.mean() < 1.0  # it does step closer, often


def test_last_step_is_a_pure_function_of_the_states():
    world = core.World.build()
    states = _states(world, 50)
    a = apply_last_step(states, np.full(50, 2), world=world)
    b = apply_last_step(states, np.full(50, 2), world=world)
    assert np.array_equal(a["reward"], b["reward"])
    with pytest.raises(ValueError, match="expected 50 actions"):
        apply_last_step(states, np.zeros(3, int), world=world)
    with pytest.raises(ValueError, match="must be in 0..3"):
        apply_last_step(states, np.full(50, 7), world=world)


def test_bayes_rule_is_the_oracle_when_every_vector_names_its_pool():
    world = core.World.build()
    states = _states(world, 2000)
    post = oracle.activity_posterior(states, world=world)
    assert np.allclose(post.sum(axis=1), 1) and (post.argmax(axis=1) == states.activity).all()
    assert np.array_equal(oracle.bayes_actions(states, world=world),
                          oracle_actions(states, world=world))


def test_bayes_rule_weighs_activities_that_share_a_vector():
    """Pools whose vectors are all alike tell P2 nothing: the posterior is the prior (uniform
    over the activities whose stopping range holds the distance), and the Bayes rule's
    expected reward falls between the lookup's and the oracle's."""
    k = len(core.ACTIVITIES)
    same = np.full((k * 8, k), 1.0 / k, np.float32)
    y = np.repeat(np.arange(k), 8)
    pools = PredictionPools.from_arrays({"camera": (same, y), "wearable": (same, y)}, source="flat")
    world = core.World.build(predictions=pools)
    states = _states(world, 3000)
    post = oracle.activity_posterior(states, world=world)
    d = states.distance[:, None]
    inside = (d >= world.stop_lo) & (d <= world.stop_hi)
    assert np.allclose(post, inside / inside.sum(axis=1, keepdims=True))
    expected = expected_last_step_rewards(states, world=world)
    rows = np.arange(len(states))
    bayes = expected[rows, oracle.bayes_actions(states, world=world)].mean()
    best_constant = expected.mean(axis=0).max()
    assert best_constant <= bayes + 1e-12 and bayes < expected.max(axis=1).mean()


def test_bayes_likelihood_is_a_vectors_share_of_its_pool():
    """One vector shared by every activity's pool, once each, in pools of 2 to 7 vectors: for a
    hand-over showing it, P(activity) is proportional to 1 / (that pool's size), among the
    activities whose stopping range holds the distance."""
    k = len(core.ACTIVITIES)
    shared = np.full(k, 1.0 / k, np.float32)
    rows, y = [], []
    for a in range(k):
        rows.append(shared)
        y.append(a)
        for j in range(a + 1):  # vectors of this pool alone
            v = np.full(k, (0.5 - 0.01 * j) / (k - 1), np.float32)
            v[a] = 0.5 + 0.01 * j
            rows.append(v)
            y.append(a)
    X, y = np.stack(rows), np.asarray(y)
    pools = PredictionPools.from_arrays({"camera": (X, y), "wearable": (X, y)}, source="shared")
    world = core.World.build(predictions=pools)
    states = _states(world, 3000)
    post = oracle.activity_posterior(states, world=world)
    showing = (states.obs[:, 6:] == shared).all(axis=1)
    assert 100 < showing.sum() < 3000
    d = states.distance[showing, None]
    size = np.arange(2, k + 2)
    weight = ((d >= world.stop_lo) & (d <= world.stop_hi)) / size
    assert np.allclose(post[showing], weight / weight.sum(axis=1, keepdims=True))
    assert (post[~showing].max(axis=1) == 1).all()  # a pool's own vector names it
