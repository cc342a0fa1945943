"""A hand-written overtaking rule: the floor every learned method is measured against.

It needs no training and no randomness. It smooths the positions its sensors deliver
(`reading_share`). Each step it takes the nearest object not yet passed,
picks the side with more room beside it and moves across to pass it there, keeping its own
margins, which are wider than SUMO's defaults (minGapLat 0.6 m, minGap 2.5 m): a lateral
clearance target to every object beside it, and a gap target behind an object it is not yet
laterally clear of. Only once laterally clear does it speed up to pass.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aif_sumo.agents.base import Agent
from aif_sumo.config import Config
from aif_sumo.sim import VehicleState

LEFT, RIGHT = 1, -1  # a side of an object: towards larger d (left) or smaller d (right)
COMMITTED_M = 0.5  # moved this far across the road: the learner has started moving out
# a lateral clearance this close to its target has reached it (the learner follows an object
# drifting across the road a step late, and d carries rounding noise)
SLACK_M = 0.1
TIE_M = 0.01  # rooms beside an object this close are a tie (rounding noise in d)
FASTER_MPS = 1.0  # a car this much faster than the learner is traffic to let by, not to pass
LOOKAHEAD_S = 2.0  # how far ahead the rule sees a car moving across into its way, or closing
# the share of each position reading the rule's estimate takes in; the rest is its prediction
# from the last estimate and the reported speeds (an α filter: sensor noise of 0.3 m becomes
# about 0.1 m)
READING_SHARE = 0.2


def room_m(o: VehicleState, side: int) -> float:
    """The free road beside object `o` on `side` [m]."""
    return o.road_width_m - (o.d + o.width / 2) if side == LEFT else o.d - o.width / 2


def lateral_clearance_m(a: VehicleState, b: VehicleState) -> float:
    """The gap across the road between a and b, negative while they overlap across it [m]."""
    return abs(a.d - b.d) - (a.width + b.width) / 2


def gap_m(me: VehicleState, o: VehicleState) -> float:
    """From me's front bumper to o's rear bumper [m]; negative once alongside or past."""
    return (o.s - o.length / 2) - (me.s + me.length / 2)


def lead_m(me: VehicleState, o: VehicleState) -> float:
    """From o's front bumper to me's rear bumper [m]: how far me is past o."""
    return (me.s - me.length / 2) - (o.s + o.length / 2)


def coming_clearance_m(me: VehicleState, o: VehicleState) -> float:
    """The lateral clearance LOOKAHEAD_S from now, if o keeps moving across towards me."""
    towards = o.speed_d if o.d < me.d else -o.speed_d
    return lateral_clearance_m(me, o) - max(towards, 0.0) * LOOKAHEAD_S


class OvertakingRule(Agent):
    """Overtake by a fixed rule: out to the roomier side, keep a gap until clear, then pass.

    - Object: the nearest one not yet passed by `gap_target_m` (rear to front), but not
      traffic: a car behind it at the start and `FASTER_MPS` faster is let by, not passed.
      None: speed up.
    - Side: the one with more room beside it, if it fits the learner's width plus
      `clearance_target_m`. Objects may drift within their lane (the `*_both` families), so
      the side is chosen again each step until the learner has moved `COMMITTED_M` across
      the road; from then on it is kept unless it no longer fits.
    - Across: towards d = object d ± (object width/2 + learner width/2 + clearance target),
      outermost over the objects not yet passed (so that with two objects it is beside the
      second as soon as it is past the first), the learner's footprint within [0, road
      width], at most `lateral_mps`; never closer
      than the clearance target to any object within `gap_target_m` along the road.
    - Yield: it does not move out while a faster car behind, in the way of the move, would
      come within `gap_target_m` of it within `LOOKAHEAD_S`.
    - Along: behind every object ahead it is not yet laterally clear of (lateral clearance
      below the target, or soon to be: an object moving across into its way), no faster
      than keeps a gap of `gap_target_m` (braking at most `decel_mps2`); otherwise up to
      `top_speed_mps`, accelerating at most `accel_mps2`.

    The targets are the rule's own design margins, above SUMO's defaults: lateral clearance
    1.0 m (minGapLat 0.6 m) and gap 6 m (minGap 2.5 m). `lateral_mps` is the
    learners' compass actions' lateral speed ([protocol] lateral_mps). `dt_s` is the step
    the velocity is held for (0.2 s in the bundled scenarios; the frozen agent is built
    without the scenario): the acceleration limits are speed changes of `accel_mps2 * dt_s`
    per step, and the lateral move is sized not to overshoot its target within a step.
    """

    def __init__(
        self,
        lateral_mps: float,
        dt_s: float = 0.2,
        clearance_target_m: float = 1.0,
        gap_target_m: float = 6.0,
        top_speed_mps: float = 15.0,
        accel_mps2: float = 2.0,
        decel_mps2: float = 4.0,
        reading_share: float = READING_SHARE,
    ):
        self.dt_s = dt_s
        self.reading_share = reading_share
        self.clearance_target_m = clearance_target_m
        self.gap_target_m = gap_target_m
        self.top_speed_mps = top_speed_mps
        self.lateral_mps = lateral_mps
        self.accel_mps2 = accel_mps2
        self.decel_mps2 = decel_mps2

    @classmethod
    def load(cls, path, config: Config, n_objects: int | None = None) -> OvertakingRule:
        """The rule, with the learners' lateral speed (it has no model file: `path` None)."""
        return cls(config.protocol.lateral_mps)

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        super().begin(learner, objects, rng)
        self.side = 0  # LEFT, RIGHT, or 0: none chosen (or none fits)
        self.start_d_m: float | None = None
        self.traffic: set[str] | None = None  # cars behind and faster at the start: let by
        self.estimate: dict[str, tuple[float, float]] = {}  # (s, d) per vehicle, smoothed
        self.last: dict[str, VehicleState] = {}  # the readings last delivered

    def observe(self, states: dict[str, VehicleState] | None) -> None:
        """`states` None: the sensors delivered nothing; the estimates are predicted alone."""
        self.seen = self._smoothed(states)

    def decide(self) -> tuple[float, float]:
        states = self.seen
        me = states[self.learner]
        objects = [states[o] for o in self.objects if o in states]
        if self.start_d_m is None:
            self.start_d_m = me.d
        target_d = me.d
        if self.traffic is None:  # decided once, at the start
            self.traffic = {
                o.id for o in objects if o.speed_s > me.speed_s + FASTER_MPS and gap_m(o, me) > 0
            }
        ahead = [
            o for o in objects if lead_m(me, o) < self.gap_target_m and o.id not in self.traffic
        ]
        if ahead:
            nearest = min(ahead, key=lambda o: o.s)
            self.side = self._choose_side(me, nearest)
            if self.side:  # beside every object not yet passed, on the nearest one's side
                besides = [self._beside_d(me, o, self.side) for o in ahead]
                target_d = max(besides) if self.side == LEFT else min(besides)
        if any(self._in_the_way(me, o, target_d) for o in objects):
            target_d = me.d
        return self._speed_s(me, objects), self._speed_d(me, objects, target_d)

    def _smoothed(self, states: dict[str, VehicleState] | None) -> dict[str, VehicleState]:
        """Each vehicle's position predicted from its last estimate and reported speeds,
        then moved `reading_share` of the way to its reading (None: no readings, the
        prediction alone, from the speeds last reported)."""
        readings = self.last if states is None else states
        out = {}
        for vid, v in readings.items():
            s, d = v.s, v.d
            if vid in self.estimate:
                last_s, last_d = self.estimate[vid]
                s, d = last_s + v.speed_s * self.dt_s, last_d + v.speed_d * self.dt_s
                if states is not None:
                    s += self.reading_share * (v.s - s)
                    d += self.reading_share * (v.d - d)
            self.estimate[vid] = (s, d)
            out[vid] = dataclasses.replace(v, s=s, d=d)
        self.last = readings
        return out

    def _in_the_way(self, me: VehicleState, o: VehicleState, target_d: float) -> bool:
        """Whether `o` is a faster car behind that a move to `target_d` would cut in on."""
        band_m = (me.width + o.width) / 2 + self.clearance_target_m
        between = min(me.d, target_d) - band_m < o.d < max(me.d, target_d) + band_m
        behind_m = gap_m(o, me)  # o's front to me's rear, positive while o is behind
        closing_m = (o.speed_s - me.speed_s) * LOOKAHEAD_S
        return (
            abs(target_d - me.d) > SLACK_M
            and between
            and o.speed_s > me.speed_s
            and -band_m < behind_m < closing_m + self.gap_target_m
        )

    def finish(self, outcome: str) -> None:
        pass

    def _beside_d(self, me: VehicleState, o: VehicleState, side: int) -> float:
        """Where the learner passes `o` on `side`: the clearance target away from it."""
        return o.d + side * ((o.width + me.width) / 2 + self.clearance_target_m)

    def _choose_side(self, me: VehicleState, o: VehicleState) -> int:
        need_m = me.width + self.clearance_target_m
        committed = abs(me.d - self.start_d_m) >= COMMITTED_M
        if committed and self.side and room_m(o, self.side) >= need_m:
            return self.side
        best = RIGHT if room_m(o, RIGHT) > room_m(o, LEFT) + TIE_M else LEFT  # a tie: left
        return best if room_m(o, best) >= need_m else 0

    def _speed_d(self, me: VehicleState, objects: list[VehicleState], target_d: float) -> float:
        step_m = self.lateral_mps * self.dt_s
        next_d = np.clip(target_d, me.width / 2, me.road_width_m - me.width / 2)
        next_d = np.clip(next_d, me.d - step_m, me.d + step_m)
        for o in objects:  # beside an object nearby: never closer to it than the target
            near = abs(me.s - o.s) < (me.length + o.length) / 2 + self.gap_target_m
            if near and lateral_clearance_m(me, o) >= 0:
                band_m = (me.width + o.width) / 2 + self.clearance_target_m
                if me.d > o.d:
                    next_d = max(next_d, min(me.d, o.d + band_m))
                else:
                    next_d = min(next_d, max(me.d, o.d - band_m))
        return float(next_d - me.d) / self.dt_s

    def _speed_s(self, me: VehicleState, objects: list[VehicleState]) -> float:
        want = self.top_speed_mps
        for o in objects:
            gap = gap_m(me, o)
            clear = coming_clearance_m(me, o) >= self.clearance_target_m - SLACK_M
            if gap >= 0 and not clear:
                # close in no faster than braking at half the limit stops at the gap target;
                # short of it, open up by 1 m/s per metre
                spare_m = gap - self.gap_target_m
                closing_mps = np.sqrt(self.decel_mps2 * spare_m) if spare_m > 0 else spare_m
                want = min(want, o.speed_s + closing_mps)
        low = me.speed_s - self.decel_mps2 * self.dt_s
        high = me.speed_s + self.accel_mps2 * self.dt_s
        return float(max(np.clip(want, low, high), 0.0))
