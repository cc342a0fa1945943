"""What the AFP agent perceives (Eq. 1 and the generalized observation Z̃): the objects'
positions relative to the learner and its room to both road edges (z), and per object the
Null Force Filter's position and velocity (z̃), in compiled kernels: one call from Python
costs microseconds, and the agent makes one per step."""

from __future__ import annotations

import numpy as np
from numba import njit

from aif_sumo import observation
from aif_sumo.models import nff
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS


@njit(cache=True)
def relative(seen: np.ndarray, road: np.ndarray):
    """(z, rel): the sensed (s, d) of the learner (row 0) and the objects as z — the objects'
    (Δs, Δd), then the learner's room to both edges of the lanes it takes for its road
    (`observation.passing_lanes`; `road`: the road's and the lane's width [m]) — and the
    objects' rows of it, (n, 2)."""
    n = len(seen) - 1
    z = np.empty(2 * n + EDGE_DIMS)
    for i in range(n):
        z[2 * i] = seen[i + 1, 0] - seen[0, 0]
        z[2 * i + 1] = seen[i + 1, 1] - seen[0, 1]
    edge, width = observation.passing_lanes(seen, road)
    right, left = observation.room(seen[0, 1] - edge, width, road[1])
    z[2 * n] = right
    z[2 * n + 1] = left
    return z, z[: 2 * n].copy().reshape(n, 2)


@njit(cache=True)
def generalized(z: np.ndarray, position: np.ndarray, innovation: np.ndarray, dt_s: float):
    """z̃: per object the NFF's position and velocity (innovation / dt), then the edges."""
    n = len(position)
    out = np.empty(OBJECT_DIMS * n + EDGE_DIMS)
    for i in range(n):
        out[OBJECT_DIMS * i : OBJECT_DIMS * i + 2] = position[i]
        out[OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] = innovation[i] / dt_s
    out[OBJECT_DIMS * n :] = z[2 * n :]
    return out


@njit(cache=True)
def sense(seen, road, nff_x, K, dt_s):
    """(z, z̃, the NFFs' next state): `relative`, the NFFs' correction with the step's gain
    K and `generalized` (dt_s: the time since the last observation), in one compiled call
    (each call from Python costs microseconds)."""
    z, rel = relative(seen, road)
    x, innovation = nff.correct(nff_x, rel, K)
    return z, generalized(z, x[:, : rel.shape[1]], innovation, dt_s), x
