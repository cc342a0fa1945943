"""One seed per run, passed down explicitly: every generator derives from it and a name."""

from __future__ import annotations

import zlib

import numpy as np

SPLITS = ("train", "test")


def episode_seeds(split: str, count: int) -> list[int]:
    """Seeds of the first `count` episodes of a split: train seeds are even, test seeds odd,
    so the two streams never overlap."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, not {split!r}")
    offset = SPLITS.index(split)
    return [2 * i + offset for i in range(count)]


def derive_rng(run_seed: int, *keys: str | int) -> np.random.Generator:
    """The generator for one use of the run seed, named by `keys` (stage, scenario, seed...)."""
    entropy = [k if isinstance(k, int) else zlib.crc32(k.encode()) for k in keys]
    return np.random.default_rng([run_seed, *entropy])


def episode_rng(run_seed: int, scenario: str, seed: int) -> np.random.Generator:
    """The one generator of an episode, from the run seed, the scenario and the episode seed."""
    return derive_rng(run_seed, scenario, seed)
