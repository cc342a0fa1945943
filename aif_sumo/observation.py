"""The learner's own view as one vector, in the road frame: per object its position and
velocity relative to the learner (Δs, Δd, Δspeed_s, Δspeed_d), then the learner's speed
along and across the road and the room it has on each side (`room`). The Gymnasium
environment and behaviour cloning observe the same thing.

The room is our reading where the paper is silent: to carry across roads, a learner must
see the same situation the same way on any road. So the distances to the road's edges are
told in lanes of the road where the car is (in metres of a REFERENCE_LANE_M lane, the
bundled roads' width, so that they keep their scale), and room beyond ROOM_LANES lanes is
all alike: a wider lane, or a fourth lane, is no new place.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aif_sumo.sim import VehicleState

PER_OBJECT = 4
OWN = 4
REFERENCE_LANE_M = 3.2
ROOM_LANES = 1.5
ROOM_CAP_M = ROOM_LANES * REFERENCE_LANE_M


def size(n_objects: int) -> int:
    return PER_OBJECT * n_objects + OWN


@njit(cache=True)
def room(d_m, road_width_m, lane_width_m):
    """(right, left): the room from the car's centre (d_m from the right edge) to each edge
    of the road, in metres of a REFERENCE_LANE_M lane, within [0, ROOM_CAP_M]. Scalars or
    arrays alike."""
    scale = REFERENCE_LANE_M / lane_width_m
    right = np.minimum(np.maximum(d_m * scale, 0.0), ROOM_CAP_M)
    return right, np.minimum(np.maximum((road_width_m - d_m) * scale, 0.0), ROOM_CAP_M)


def room_of(v: VehicleState) -> tuple[float, float]:
    right, left = room(v.d, v.road_width_m, v.lane_width_m)
    return float(right), float(left)


def vector(me: VehicleState, objects: list[VehicleState | None]) -> np.ndarray:
    """The view of `me`; an object that is gone (None) is all zeros."""
    out = []
    for v in objects:
        out += (
            [0.0] * PER_OBJECT
            if v is None
            else [v.s - me.s, v.d - me.d, v.speed_s - me.speed_s, v.speed_d - me.speed_d]
        )
    out += [me.speed_s, me.speed_d, *room_of(me)]
    return np.array(out, dtype=np.float64)
