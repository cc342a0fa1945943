"""A hand-written overtaking rule: the floor every learned method is measured against.

It needs no training and no randomness. It smooths the positions its sensors deliver
(`reading_share`). Each step it takes the nearest object not yet passed,
picks the side with more room beside it and moves across to pass it there, keeping its own
margins, which are wider than SUMO's defaults (minGapLat 0.6 m, minGap 2.5 m): a lateral
clearance target to every object beside it, and a gap target behind an object it is not yet
laterally clear of. Only once laterally clear does it speed up to pass.

On a two-way road the side is the opposite lane, and the rule passes only on a gap it sees
(`two_way`): it pulls out to look past what it follows, passes when the oncoming gap it sees
covers its pass and the 1 s clearance, and aborts, back behind, when the gap closes first.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aif_sumo.agents.base import Agent
from aif_sumo.config import Config
from aif_sumo.sim import VehicleState
from aif_sumo.sim.safety import CLEARANCE_S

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
# On a two-way road. What it assumes of an oncoming car it cannot see, just beyond what it
# sees: the road's limit (the bundled roads' 20 m/s), the fastest a lawful car comes.
ASSUMED_ONCOMING_MPS = 20.0
SPARE_S = 0.5  # the time it keeps in hand beyond the clearance, for what its estimate misses
PEEK_M = 0.6  # how far its eye moves out past the edge of what it follows, to look
LOOK_S = 4.0  # it does not look while an oncoming car it sees is this close in time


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
        look_gap_m: float = 15.0,
        top_speed_mps: float = 15.0,
        accel_mps2: float = 2.0,
        decel_mps2: float = 4.0,
        reading_share: float = READING_SHARE,
    ):
        self.dt_s = dt_s
        self.reading_share = reading_share
        self.clearance_target_m = clearance_target_m
        self.gap_target_m = gap_target_m
        self.look_gap_m = look_gap_m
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
        self.passing = False  # on a two-way road: out in the opposite lane to pass

    def observe(self, states: dict[str, VehicleState] | None) -> None:
        """`states` None: the sensors delivered nothing; the estimates are predicted alone."""
        self.seen = self._smoothed(states)

    def decide(self) -> tuple[float, float]:
        states = self.seen
        me = states[self.learner]
        objects = [states[o] for o in self.objects if o in states]
        if me.centre_line_m < me.road_width_m:
            return self.two_way(me, objects, [v for v in states.values() if v.role == "oncoming"])
        if self.start_d_m is None:
            self.start_d_m = me.d
        target_d = me.d
        traffic = self.traffic_ids(me, objects)
        ahead = [o for o in objects if lead_m(me, o) < self.gap_target_m and o.id not in traffic]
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

    def two_way(
        self, me: VehicleState, objects: list[VehicleState], oncoming: list[VehicleState]
    ) -> tuple[float, float]:
        """One step on a two-way road: follow, look, pass or abort.

        - Follow in the middle of its own lane, `gap_target_m` behind the slow car.
        - Look: while the gap it sees does not cover a pass, its eye moves out `PEEK_M` past
          the left edge of what it follows, its footprint at most `PEEK_M` over the centre
          line, and it drops back to `look_gap_m` to see past; it stays in its lane while an
          oncoming car it sees would reach it within `LOOK_S`.
        - Pass: once the gap it sees covers the time to get `gap_target_m` ahead of every car
          to pass (speeding up to full speed), back into its lane, and `CLEARANCE_S` plus
          `SPARE_S` after: out into the opposite lane at full speed, and back when past.
        - Abort: a gap that no longer covers what is left of the pass sends it back behind,
          while it is still behind the first car; once beside it the pass is committed. (Out
          beside a car without a pass under way, it holds across and falls back behind.)

        The gap it sees is to the nearest oncoming car it sees, or, if none, to a car
        assumed just beyond `clear_ahead_m` at `ASSUMED_ONCOMING_MPS`."""
        own_d = me.centre_line_m - me.lane_width_m / 2
        opposite_d = me.centre_line_m + me.lane_width_m / 2
        traffic = self.traffic_ids(me, objects)
        ahead = [o for o in objects if lead_m(me, o) < self.gap_target_m and o.id not in traffic]
        if not ahead:  # past everything: back in its lane, at full speed
            self.passing = False
            return self._along(me, [], True), self._across(me, own_d)
        first, last = min(ahead, key=lambda o: o.s), max(ahead, key=lambda o: o.s)
        covered = self._covered(me, last, oncoming)
        if covered or (self.passing and gap_m(me, first) < 0):  # pass, or committed beside
            self.passing = True
            return self._along(me, [], True), self._across(me, opposite_d)
        self.passing = False  # follow and look, or abort: back behind, then in
        near = any(self._closing_s(me, o) < LOOK_S for o in oncoming)
        peek_d = min(first.d + first.width / 2 + PEEK_M, me.centre_line_m + PEEK_M - me.width / 2)
        behind = gap_m(me, first) > 0
        target_d = (own_d if near else max(own_d, peek_d)) if behind else me.d  # alongside: hold
        gap = self.look_gap_m if target_d > own_d or me.d > own_d + SLACK_M else self.gap_target_m
        return self._along(me, [first], False, gap), self._across(me, target_d)

    def traffic_ids(self, me: VehicleState, objects: list[VehicleState]) -> set[str]:
        """The cars to let by, not pass: behind and `FASTER_MPS` faster at the start."""
        if self.traffic is None:  # decided once, at the start
            self.traffic = {
                o.id for o in objects if o.speed_s > me.speed_s + FASTER_MPS and gap_m(o, me) > 0
            }
        return self.traffic

    def _closing_s(self, me: VehicleState, o: VehicleState) -> float:
        """The time until oncoming car `o` reaches me at their speeds now [s]."""
        gap = (o.s - o.length / 2) - (me.s + me.length / 2)
        return gap / max(me.speed_s - o.speed_s, 1e-6) if gap > 0 else np.inf

    def _covered(self, me: VehicleState, last: VehicleState, oncoming: list) -> bool:
        """Whether the oncoming gap it sees covers the pass to `gap_target_m` ahead of `last`
        from here, the way back into its lane and the clearance after."""
        need_m = (last.s + last.length / 2 + self.gap_target_m) - (me.s - me.length / 2)
        pass_s = self._time_to_gain(
            max(need_m, 0.0), me.speed_s - last.speed_s, self.top_speed_mps - last.speed_s
        )
        far_d = max(me.d, me.centre_line_m + me.lane_width_m / 2)  # back from the far lane
        back_s = (far_d + me.width / 2 - me.centre_line_m) / max(self.lateral_mps, 1e-6)
        total_s = pass_s + max(back_s, 0.0)
        travelled_m = self._travelled_m(me.speed_s, total_s)
        budget_s = CLEARANCE_S + SPARE_S
        for o in oncoming:
            if o.s <= me.s:
                continue
            gap = (o.s - o.length / 2) - (me.s + me.length / 2)
            if gap - travelled_m + o.speed_s * total_s < budget_s * (
                self.top_speed_mps - o.speed_s
            ):
                return False
        # a car it cannot see, just beyond what it sees
        v = ASSUMED_ONCOMING_MPS
        return me.clear_ahead_m - travelled_m - v * total_s >= budget_s * (self.top_speed_mps + v)

    def _time_to_gain(self, distance_m: float, rel_now: float, rel_top: float) -> float:
        """The time to gain `distance_m` on a car, from a relative speed `rel_now` rising at
        `accel_mps2` to `rel_top` [s] (inf if it never gains)."""
        if rel_top <= 0:
            return np.inf
        rel_now = min(rel_now, rel_top)
        t_acc = (rel_top - rel_now) / self.accel_mps2
        d_acc = rel_now * t_acc + self.accel_mps2 * t_acc**2 / 2
        if distance_m >= d_acc:
            return t_acc + (distance_m - d_acc) / rel_top
        a = self.accel_mps2 / 2  # a t² + rel_now t − distance = 0
        return (-rel_now + np.sqrt(rel_now**2 + 4 * a * distance_m)) / (2 * a)

    def _travelled_m(self, speed_mps: float, time_s: float) -> float:
        """How far it goes in `time_s` from `speed_mps`, speeding up to `top_speed_mps`."""
        t_acc = min(max(self.top_speed_mps - speed_mps, 0.0) / self.accel_mps2, time_s)
        return (
            speed_mps * t_acc
            + self.accel_mps2 * t_acc**2 / 2
            + self.top_speed_mps * (time_s - t_acc)
        )

    def _along(
        self, me: VehicleState, behind: list[VehicleState], passing: bool, gap_m_: float = 0.0
    ) -> float:
        """Full speed while passing; else `gap_m_` behind the cars it follows, as if in line
        with them (an abort falls back behind the car it had pulled out beside)."""
        want = self.top_speed_mps
        if not passing:
            for o in behind:
                spare_m = gap_m(me, o) - gap_m_
                closing_mps = np.sqrt(self.decel_mps2 * spare_m) if spare_m > 0 else spare_m
                want = min(want, o.speed_s + closing_mps)
        low = me.speed_s - self.decel_mps2 * self.dt_s
        high = me.speed_s + self.accel_mps2 * self.dt_s
        return float(max(np.clip(want, low, high), 0.0))

    def _across(self, me: VehicleState, target_d: float) -> float:
        step_m = self.lateral_mps * self.dt_s
        return float(np.clip(target_d - me.d, -step_m, step_m)) / self.dt_s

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
