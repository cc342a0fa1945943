"""One seed per run, passed down explicitly: every generator derives from it and a name."""

from __future__ import annotations

import zlib

import numpy as np

# Three disjoint splits of episode seeds: learners train on "train", every setting is chosen
# on "validation", and "test" is only looked at to report. Test seeds are odd, the others
# even: train 0, 4, 8, …, validation 2, 6, 10, …, test 1, 3, 5, ….
SPLITS = ("train", "validation", "test")
_STRIDE = {"train": (4, 0), "validation": (4, 2), "test": (2, 1)}


def episode_seeds(split: str, count: int) -> list[int]:
    """Seeds of the first `count` episodes of a split."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, not {split!r}")
    stride, offset = _STRIDE[split]
    return [stride * i + offset for i in range(count)]


def split_of(seed: int) -> str:
    """The split an episode seed belongs to."""
    return "test" if seed % 2 else ("train" if seed % 4 == 0 else "validation")


def training_seed(run_seed: int, k: int) -> int:
    """The seed of training run k (of `[run] training_seeds`): every draw of that run (its
    start positions, its learner, SUMO) derives from it, so the runs are independent."""
    return run_seed + k


def derive_rng(run_seed: int, *keys: str | int) -> np.random.Generator:
    """The generator for one use of the run seed, named by `keys` (stage, scenario, seed...)."""
    entropy = [k if isinstance(k, int) else zlib.crc32(k.encode()) for k in keys]
    return np.random.default_rng([run_seed, *entropy])


def episode_rng(run_seed: int, scenario: str, seed: int) -> np.random.Generator:
    """The one generator of an episode, from the run seed, the scenario and the episode seed."""
    return derive_rng(run_seed, scenario, seed)
