"""SUMO's own safety margins, in the road frame: what makes a pass safe.

A vType's `minGap` is the gap its driver keeps to the vehicle ahead in its lane, from its
front bumper to the leader's rear; `minGapLat` the lateral gap it keeps to a vehicle
alongside (SUMO's defaults for a passenger car: 2.5 m and 0.6 m). A learner that breaks
either while passing has crowded the other car: its pass is a near miss, not an overtake.

Two vehicles are *alongside* while their footprints overlap along the road, and *in line*
(they share a lane, as SUMO's sublane model finds a leader) while they overlap across it.

On a two-way road a pass through the opposite lane must also end with time to spare: back
in its own lane, the learner leaves at least `CLEARANCE_S` to the nearest oncoming car (the
clearance that road design's passing-sight-distance rules assume).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the adapter reads its vehicles' Margins from here
    from aif_sumo.sim.adapter import VehicleState


CLEARANCE_S = 1.0  # the time a pass leaves to the oncoming car once back in its lane [s]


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
        # no one follows a car coming the other way: in line with it, what counts is the
        # head-on collision, and the clearance a pass leaves (`oncoming_time_gap_s`)
        line = gap_in_line(me, o) if o.role != "oncoming" else None
        if line is not None and line[0] < margins[line[1]].min_gap_m:
            return "minGap"
    return None


def over_centre_line(v: VehicleState) -> bool:
    """Whether any of `v`'s footprint is in the opposite direction's lanes."""
    return v.d + v.width / 2 > v.centre_line_m


def oncoming_time_gap_s(me: VehicleState, oncoming: list[VehicleState]) -> float:
    """The time until the nearest of the `oncoming` cars ahead would reach `me`, front to
    front at their closing speed [s] (inf if none is closing)."""
    gaps = [
        ((o.s - o.length / 2) - (me.s + me.length / 2)) / (me.speed_s - o.speed_s)
        for o in oncoming
        if o.s > me.s and me.speed_s > o.speed_s
    ]
    return max(min(gaps), 0.0) if gaps else float("inf")
