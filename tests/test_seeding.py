"""Named random streams: each name its own generator, and the same name the same one."""

from __future__ import annotations

import numpy as np
from approach_rl.seeding import rng, torch_generator


def test_each_stream_name_draws_its_own_numbers():
    # names of equal length too: a stream id that kept only the length would pass otherwise
    names = [("p1",), ("p2",), ("shuffle",), ("augment",), (1,), (2,), ("p1", 1), ("p1", 2)]
    draws = [tuple(rng(0, *n).integers(0, 2**62, 4).tolist()) for n in names]
    assert len(set(draws)) == len(names)
    assert rng(0, "p1").random() != rng(1, "p1").random()  # the seed counts as well


def test_a_trailing_zero_is_not_a_stream_of_its_own():
    # numpy's SeedSequence ignores trailing zero words: no stream may be another's prefix
    # followed by 0 (none is today: a counter is always the last of one fixed-length name)
    assert rng(0, "p1").random() == rng(0, "p1", 0).random()


def test_the_same_stream_repeats_and_torch_follows_it():
    assert np.array_equal(rng(3, "policy", "p2", 7).random(5), rng(3, "policy", "p2", 7).random(5))
    a, b = torch_generator(3, "weights"), torch_generator(3, "weights")
    assert a.initial_seed() == b.initial_seed() != torch_generator(3, "other").initial_seed()
