"""The one place randomness is seeded. Every random draw takes a generator made here."""

from __future__ import annotations

import zlib

import numpy as np


def rng(seed: int, *stream: str | int) -> np.random.Generator:
    """An independent numpy generator for ``seed`` and a named stream.

    Different stream names give statistically independent generators from one seed, so adding a
    draw in one place never shifts the numbers another place sees. One exception, numpy's:
    ``SeedSequence`` ignores trailing zeros, so ``rng(s, "a")`` and ``rng(s, "a", 0)`` are one
    generator; a stream that ends in a counter must not also be used without it.
    """
    keys = [zlib.crc32(s.encode()) if isinstance(s, str) else int(s) for s in stream]
    return np.random.default_rng(np.random.SeedSequence([int(seed), *keys]))


def torch_generator(seed: int, *stream: str | int):
    """A torch CPU generator seeded from the same stream scheme as :func:`rng`."""
    import torch

    g = torch.Generator()
    g.manual_seed(int(rng(seed, *stream).integers(2**62)))
    return g
