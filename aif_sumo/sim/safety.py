"""SUMO's own safety margins, in the road frame: what makes a pass safe.

A vType's `minGap` is the gap its driver keeps to the vehicle ahead in its lane, from its
front bumper to the leader's rear; `minGapLat` the lateral gap it keeps to a vehicle
alongside (SUMO's defaults for a passenger car: 2.5 m and 0.6 m). A learner that breaks
either while passing has crowded the other car: its pass is a near miss, not an overtake.

Two vehicles are *alongside* while their footprints overlap along the road, and *in line*
(they share a lane, as SUMO's sublane model finds a leader) while they overlap across it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the adapter reads its vehicles' Margins from here
    from aif_sumo.sim.adapter import VehicleState


@dataclass(frozen=True)
class Margins:
    min_gap_m: float  # vType minGap [m]
    min_gap_lat_m: float  # vType minGapLat [m]


def alongside(a: VehicleState, b: VehicleState) -> bool:
    return abs(a.s - b.s) < (a.length + b.length) / 2


def in_line(a: VehicleState, b: VehicleState) -> bool:
    return abs(a.d - b.d) < (a.width + b.width) / 2


def lateral_clearance(a: VehicleState, b: VehicleState) -> float | None:
    """The gap across the road between two vehicles alongside [m] (None if they are not)."""
    if not alongside(a, b):
        return None
    return max(abs(a.d - b.d) - (a.width + b.width) / 2, 0.0)


def gap_in_line(a: VehicleState, b: VehicleState) -> tuple[float, str] | None:
    """(gap [m], the follower's id) from the follower's front bumper to the leader's rear,
    for two vehicles in line and not alongside (None otherwise)."""
    if not in_line(a, b) or alongside(a, b):
        return None
    follower = a if a.s < b.s else b
    return abs(a.s - b.s) - (a.length + b.length) / 2, follower.id


def broken_margin(
    me: VehicleState, others: list[VehicleState], margins: dict[str, Margins]
) -> str | None:
    """Which of SUMO's margins the learner `me` breaks against any of `others` this step:
    "minGapLat" (its own, to a car alongside), "minGap" (the follower's, in line), or None.
    `margins`: by vehicle id."""
    for o in others:
        lateral = lateral_clearance(me, o)
        if lateral is not None and lateral < margins[me.id].min_gap_lat_m:
            return "minGapLat"
        line = gap_in_line(me, o)
        if line is not None and line[0] < margins[line[1]].min_gap_m:
            return "minGap"
    return None
