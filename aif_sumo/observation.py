"""The learner's own view as one vector, in the road frame: per object its position and
velocity relative to the learner (Δs, Δd, Δspeed_s, Δspeed_d), then the learner's speed
along and across the road and its distances to both road edges. The Gymnasium environment
and behaviour cloning observe the same thing."""

from __future__ import annotations

import numpy as np

from aif_sumo.sim import VehicleState

PER_OBJECT = 4
OWN = 4


def size(n_objects: int) -> int:
    return PER_OBJECT * n_objects + OWN


def vector(me: VehicleState, objects: list[VehicleState | None]) -> np.ndarray:
    """The view of `me`; an object that is gone (None) is all zeros."""
    out = []
    for v in objects:
        out += (
            [0.0] * PER_OBJECT
            if v is None
            else [v.s - me.s, v.d - me.d, v.speed_s - me.speed_s, v.speed_d - me.speed_d]
        )
    out += [me.speed_s, me.speed_d, me.d, me.road_width_m - me.d]
    return np.array(out, dtype=np.float64)
