"""What the learner's eyes reach on a two-way road: oncoming cars within a sight distance and
not hidden behind another vehicle.

In the road frame, from the learner's eye (the middle of its front bumper), every vehicle is
its box [s ± length/2] × [d ± width/2]. An oncoming car is seen while a sight line from the
eye reaches one of its corners past no other box, within `sight_m` ahead or behind; and the
learner knows how far along the opposite lane it sees (`clear_ahead_m`), so that pulling out
a little, past the edge of a truck ahead, shows more of the road. The slow cars and the
truck it follows are always seen (they are what hides the rest). On a bend the road itself
limits sight: a scenario says so with a shorter `aif.sight_m`.
"""

from __future__ import annotations

import math

from aif_sumo.sim import VehicleState


def seen(states: dict[str, VehicleState], sight_m: float) -> dict[str, VehicleState]:
    """`states` as the learner sees them: the oncoming cars it cannot see left out, and its
    own state with `clear_ahead_m`, how far ahead it sees the opposite lane."""
    me = next((v for v in states.values() if v.role == "learner"), None)
    if me is None:
        return states
    eye = (me.s + me.length / 2, me.d)
    others = [v for v in states.values() if v is not me]
    out = {}
    for vid, v in states.items():
        if v is me:
            continue
        if v.role == "oncoming" and not visible(eye, v, [o for o in others if o is not v], sight_m):
            continue
        out[vid] = v
    lane_d = me.centre_line_m + me.lane_width_m / 2  # the nearest opposite lane's middle
    clear = clear_ahead_m(eye, lane_d, [o for o in others if o.role != "oncoming"], sight_m)
    new = object.__new__(VehicleState)
    new.__dict__.update(me.__dict__, clear_ahead_m=clear)
    return {me.id: new, **out}


def box(v: VehicleState) -> tuple[float, float, float, float]:
    """(s_lo, s_hi, d_lo, d_hi): the vehicle's footprint in the road frame."""
    return v.s - v.length / 2, v.s + v.length / 2, v.d - v.width / 2, v.d + v.width / 2


def visible(
    eye: tuple[float, float], v: VehicleState, others: list[VehicleState], sight_m: float
) -> bool:
    """Whether a sight line from `eye` reaches a corner of `v`'s box past every box of
    `others`, `v`'s nearest end within `sight_m` of the eye along the road."""
    s_lo, s_hi, d_lo, d_hi = box(v)
    if min(abs(s_lo - eye[0]), abs(s_hi - eye[0])) > sight_m and not s_lo <= eye[0] <= s_hi:
        return False
    boxes = [box(o) for o in others]
    corners = [(s, d) for s in (s_lo, s_hi) for d in (d_lo, d_hi)]
    return any(not any(crosses(eye, p, b) for b in boxes) for p in corners)


def crosses(a: tuple[float, float], b: tuple[float, float], rect: tuple) -> bool:
    """Whether the segment a → b passes through the box `rect` (s_lo, s_hi, d_lo, d_hi),
    its ends excluded (Liang–Barsky clipping)."""
    t0, t1 = 0.0, 1.0
    for p, lo, hi in ((0, rect[0], rect[1]), (1, rect[2], rect[3])):
        delta = b[p] - a[p]
        if delta == 0:
            if not lo < a[p] < hi:
                return False
            continue
        u_lo, u_hi = sorted(((lo - a[p]) / delta, (hi - a[p]) / delta))
        t0, t1 = max(t0, u_lo), min(t1, u_hi)
        if t0 >= t1:
            return False
    return t0 < 1.0 and t1 > 0.0


def clear_ahead_m(
    eye: tuple[float, float], lane_d: float, others: list[VehicleState], sight_m: float
) -> float:
    """How far ahead along the line d = `lane_d` the eye sees before a box of `others`
    hides it, at most `sight_m` [m].

    The sight line to the point x ahead meets d in the band [d_lo, d_hi] of a box at the
    fractions u of its length between (d_lo − d_eye)/Δ and (d_hi − d_eye)/Δ (Δ = lane_d −
    d_eye), and the box's ends at u = (s_lo − s_eye)/x and (s_hi − s_eye)/x: the box hides
    the points x from (s_lo − s_eye)/u_hi on to (s_hi − s_eye)/u_lo."""
    nearest = sight_m
    for o in others:
        s_lo, s_hi, d_lo, d_hi = box(o)
        s_lo = max(s_lo - eye[0], 0.0)
        s_hi -= eye[0]
        if s_hi <= 0:
            continue  # beside or behind the eye: it hides nothing ahead
        delta = lane_d - eye[1]
        if delta == 0:
            u_lo, u_hi = (0.0, 1.0) if d_lo < eye[1] < d_hi else (1.0, 0.0)
        else:
            u_lo, u_hi = sorted(((d_lo - eye[1]) / delta, (d_hi - eye[1]) / delta))
        u_lo, u_hi = max(u_lo, 0.0), min(u_hi, 1.0)
        if u_hi <= 0 or u_lo >= u_hi:
            continue
        start = s_lo / u_hi
        end = s_hi / u_lo if u_lo > 0 else math.inf
        if start <= end:
            nearest = min(nearest, start)
    return float(nearest)
