"""The learner's own view as one vector, in the road frame: per object its position and
velocity relative to the learner (Δs, Δd, Δspeed_s, Δspeed_d), then the learner's speed
along and across the road and the room it has on each side of the lanes a pass takes
(`passing_room`), as the AFP agent perceives it. On a two-way road it goes on with the
oncoming traffic as the learner's sensor delivers it (`sight`): the nearest oncoming car it
sees not yet past it, as the objects are, and how far ahead it sees the opposite lane
(`clear_ahead_m`). The Gymnasium environment, the deep RL baselines and behaviour cloning
observe the same thing.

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
ONCOMING = PER_OBJECT + 1  # the nearest oncoming car seen, and how far the eye reaches
REFERENCE_LANE_M = 3.2
ROOM_LANES = 1.5
ROOM_CAP_M = ROOM_LANES * REFERENCE_LANE_M
# sight beyond this is all alike (the tier's longest is 400 m: at a closing speed of 35 m/s,
# more than 10 s of oncoming road); unlimited sight reads as this
SIGHT_CAP_M = 500.0


def size(n_objects: int, two_way: bool = False) -> int:
    return PER_OBJECT * n_objects + OWN + (ONCOMING if two_way else 0)


def two_way(me: VehicleState) -> bool:
    """Whether the learner's road has an opposite lane where it is: on a scenario's route
    everywhere or nowhere (`Scenario.two_way`; the loader refuses a route two-way in part),
    so that a view keeps its size over an episode."""
    return me.centre_line_m < me.road_width_m


@njit(cache=True)
def room(d_m, road_width_m, lane_width_m):
    """(right, left): the room from the car's centre (d_m from the right edge) to each edge
    of the road, in metres of a REFERENCE_LANE_M lane, within [0, ROOM_CAP_M]. Scalars or
    arrays alike."""
    scale = REFERENCE_LANE_M / lane_width_m
    right = np.minimum(np.maximum(d_m * scale, 0.0), ROOM_CAP_M)
    return right, np.minimum(np.maximum((road_width_m - d_m) * scale, 0.0), ROOM_CAP_M)


@njit(cache=True)
def passing_lanes(seen: np.ndarray, road: np.ndarray):
    """(right edge, width) [m] of the lanes the learner takes for its road: from the lane of
    the object nearest along the road to its own, and where they share one, the lanes on
    either side of it. A two-lane road is itself; on a wider one, these are the lanes an
    overtake needs, as the expert's two-lane roads showed them: passing a car in the right
    lane of three, the middle lane reads as the passing lane of two, not as a lane with room
    to move on beside it. seen: the sensed (s, d) of the learner (row 0) and the objects;
    road: the road's and the lane's width [m]."""
    width, lane = road[0], road[1]
    lanes = max(1, round(width / lane))
    if lanes <= 2 or len(seen) < 2:
        return 0.0, width
    nearest = 1 + np.argmin(np.abs(seen[1:, 0] - seen[0, 0]))
    mine = min(max(int(seen[0, 1] // lane), 0), lanes - 1)
    its = min(max(int(seen[nearest, 1] // lane), 0), lanes - 1)
    lo, hi = min(mine, its), max(mine, its)
    if lo == hi:
        lo, hi = max(lo - 1, 0), min(hi + 1, lanes - 1)
    return lo * lane, (hi - lo + 1) * lane


def room_of(v: VehicleState) -> tuple[float, float]:
    """The room from `v` to the road's edges (`room`)."""
    right, left = room(v.d, v.road_width_m, v.lane_width_m)
    return float(right), float(left)


def passing_room(me: VehicleState, objects: list[VehicleState]) -> tuple[float, float]:
    """The room from `me` to the edges of the lanes it takes for its road
    (`passing_lanes`, with `objects` in view): what every learner sees of the road."""
    seen = np.array([(v.s, v.d) for v in (me, *objects)], dtype=np.float64)
    edge, width = passing_lanes(seen, np.array([me.road_width_m, me.lane_width_m]))
    right, left = room(me.d - edge, width, me.lane_width_m)
    return float(right), float(left)


def nearest_oncoming(me: VehicleState, oncoming: list[VehicleState]) -> VehicleState | None:
    """The nearest of the `oncoming` cars not yet past `me` (some of it still ahead of
    me's rear); None if there is none."""
    ahead = [o for o in oncoming if o.s + o.length / 2 > me.s - me.length / 2]
    return min(ahead, key=lambda o: o.s, default=None)


def vector(
    me: VehicleState,
    objects: list[VehicleState | None],
    oncoming: list[VehicleState] | None = None,
) -> np.ndarray:
    """The view of `me`; an object that is gone (None) is all zeros. `oncoming`: the
    oncoming cars seen, on a two-way road (None: a one-way road, whose view has no such
    part); with none seen, the nearest reads as all zeros."""
    out = []
    for v in objects:
        out += _relative(me, v)
    out += [me.speed_s, me.speed_d, *passing_room(me, [v for v in objects if v is not None])]
    if oncoming is not None:
        out += [*_relative(me, nearest_oncoming(me, oncoming)), sight_m(me)]
    return np.array(out, dtype=np.float64)


def view(states: dict[str, VehicleState], learner: str, objects: list[str]) -> np.ndarray:
    """`vector` of the learner in `states` (as its sensor delivers them), with the objects
    named in `objects` and, on a two-way road, the oncoming cars it sees."""
    me = states[learner]
    oncoming = [v for v in states.values() if v.role == "oncoming"] if two_way(me) else None
    return vector(me, [states.get(o) for o in objects], oncoming)


def sight_m(me: VehicleState) -> float:
    """How far ahead the learner sees the opposite lane, within SIGHT_CAP_M [m]."""
    return min(me.clear_ahead_m, SIGHT_CAP_M)


def _relative(me: VehicleState, v: VehicleState | None) -> list[float]:
    if v is None:
        return [0.0] * PER_OBJECT
    return [v.s - me.s, v.d - me.d, v.speed_s - me.speed_s, v.speed_d - me.speed_d]
