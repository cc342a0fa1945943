"""The First-Person model (paper §2.1): configurations seen from the learner's seat.

Each configuration D_m is expressed as the generalized relative distance between the expert
and each object, X̃ = [x^O − x^E, ẋ^O − ẋ^E] (stacked over objects), with its mean and
covariance, and carries the expert's action in it: the A^E that exploitation imitates.

The action is what the expert did there as a change: its mean acceleration along the road
and its mean lateral speed. (Its mean velocity, which Eq. 3 uses, is kept beside it.) As a
velocity, a learner that enters a configuration slower than the expert did would stay
slower; as an acceleration, it speeds up where the expert sped up.

Our addition: the state also holds the first person's room to the road's right and left
edges (`observation.room`: in lanes, capped, so that it reads alike on any road). Relative
distance alone cannot tell "the object ahead, room on my left" from "the object ahead, room
on my right", and that is what makes a right-side overtake a situation the expert never
showed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aif_sumo import observation


@dataclass(frozen=True)
class FirstPersonModel:
    """rel_mean: (M, 4n + 2); rel_cov: (M, 4n + 2, 4n + 2); velocity: (M, 2) the expert's
    mean [speed_s, speed_d] [m/s]; action: (M, 2) its mean [accel_s [m/s²], speed_d [m/s]];
    count: (M,) steps seen in each configuration."""

    rel_mean: np.ndarray
    rel_cov: np.ndarray
    velocity: np.ndarray
    action: np.ndarray
    count: np.ndarray


OBJECT_DIMS = 4  # [Δs, Δd, Δspeed_s, Δspeed_d] per object
EDGE_DIMS = 2  # the first person's room to the right and left road edges (observation.room)


def state_dim(n_objects: int) -> int:
    return OBJECT_DIMS * n_objects + EDGE_DIMS


def relative_state(ego_gs: np.ndarray, object_gs: list[np.ndarray], road: np.ndarray) -> np.ndarray:
    """(T, 4n + 2): [x^O − x^E, ẋ^O − ẋ^E] for each object, then E's room to the right and
    left edges.

    ego_gs, object_gs[i]: (T, 4) generalized states [s, d, speed_s, speed_d]; road: (T, 2)
    the road's width and the lane's where E is [m]."""
    right, left = observation.room(ego_gs[:, 1], road[:, 0], road[:, 1])
    return np.hstack([*(o - ego_gs for o in object_gs), right[:, None], left[:, None]])


def build_first_person(
    configuration: np.ndarray,
    relative: np.ndarray,
    ego_velocity: np.ndarray,
    ego_accel: np.ndarray,
    M: int,
    ridge: float = 1e-6,
) -> FirstPersonModel:
    """configuration: (N,) per step; relative: (N, 4n + 2); ego_velocity: (N, 2);
    ego_accel: (N,) the expert's acceleration along s [m/s²].

    A configuration seen in a single step borrows the covariance of all steps."""
    dim = relative.shape[1]
    mean = np.zeros((M, dim))
    pooled = np.cov(relative, rowvar=False) + ridge * np.eye(dim)
    cov = np.tile(pooled, (M, 1, 1))
    velocity = np.zeros((M, 2))
    action = np.zeros((M, 2))
    count = np.bincount(configuration, minlength=M)
    for m in range(M):
        rows = configuration == m
        mean[m] = relative[rows].mean(axis=0)
        velocity[m] = ego_velocity[rows].mean(axis=0)
        action[m] = ego_accel[rows].mean(), velocity[m, 1]
        if rows.sum() > 1:
            cov[m] = np.cov(relative[rows], rowvar=False) + ridge * np.eye(dim)
    return FirstPersonModel(mean, cov, velocity, action, count)


def acceleration(speed_s: np.ndarray, dt_s: float) -> np.ndarray:
    """(T,) forward differences of one trajectory's speed [m/s²]; the last repeats."""
    if len(speed_s) < 2:
        return np.zeros_like(speed_s)
    a = np.diff(speed_s) / dt_s
    return np.append(a, a[-1])
