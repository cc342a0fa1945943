"""Collisions: SUMO's own reports, cross-checked by footprint overlap in the road frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# SUMO's collision types (simulation.getCollisions) in the words of this project.
_SUMO_KINDS = {"collision": "rear-end", "frontal": "frontal", "side": "side-swipe"}
# any contact with an oncoming car, whatever its geometry: its own collision type
HEAD_ON = "head-on"


@dataclass(frozen=True)
class Collision:
    a: str
    b: str
    kind: str  # "rear-end" | "side-swipe" | "frontal" | "head-on" | another SUMO type
    source: str  # "sumo" | "footprint"


TOUCH_M = 1e-6  # footprints this close are in contact: touching is a collision


def footprint_kind(ds_m: float, dd_m: float, length_m: float, width_m: float) -> str | None:
    """The kind of contact between two road-aligned rectangles (overlapping or touching), or
    None if they are apart.

    ds_m, dd_m: centre-to-centre offsets along and across the road; length_m, width_m: the sums
    of the two half-lengths and half-widths. The shallower penetration tells the side of contact.
    """
    overlap_s = length_m - abs(ds_m)
    overlap_d = width_m - abs(dd_m)
    if overlap_s < -TOUCH_M or overlap_d < -TOUCH_M:
        return None
    return "rear-end" if overlap_s < overlap_d else "side-swipe"


def from_sumo(collider: str, victim: str, sumo_type: str) -> Collision:
    return Collision(collider, victim, _SUMO_KINDS.get(sumo_type, sumo_type), "sumo")


def clearance(ds_m: float, dd_m: float, length_m: float, width_m: float) -> float:
    """The distance between two road-aligned rectangles [m], 0 when they touch; arguments as
    `footprint_kind`."""
    return float(np.hypot(max(abs(ds_m) - length_m, 0.0), max(abs(dd_m) - width_m, 0.0)))
