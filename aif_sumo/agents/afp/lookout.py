"""The agent's eyes on the opposite lane of a two-way road: what it believes of the oncoming
cars it cannot see (`occupancy`), how far it believes its eyes reach, and what holding a
velocity would let it see (`Lookout.views`) and learn (`Lookout.information`, the epistemic
value of expected free energy).

Each delivered step `look` moves the belief on: the unseen cars come nearer at the closing
speed (at the fast end of the demonstrations' traffic: nothing seen empty stays so longer
than it may), and what the eye sees of the lane, up to the nearest oncoming car it sees
(which hides what is behind it), is empty. Where no vehicle explains how short the view is,
the road does (a bend): that is how far its eyes reach, and the views it predicts stop there.
"""

from __future__ import annotations

import numpy as np

from aif_sumo import observation, sight
from aif_sumo.agents.afp.occupancy import Occupancy
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.models.situation import OncomingPrior
from aif_sumo.sim import VehicleState

# with no object hiding the opposite lane, a view of it this much shorter than the agent
# believes its eyes reach is the road's (a bend): they reach that far
UNEXPLAINED_M = 10.0
UNSEEN_SDS = 2.0  # a car it cannot see comes this many standard deviations faster than most


class Lookout:
    """One episode's belief over the opposite lane; nothing until the first `look`."""

    def __init__(self, params: AFPParams, prior: OncomingPrior | None, dt_s: float):
        self.params, self.prior, self.dt_s = params, prior, dt_s
        self.occupancy: Occupancy | None = None
        # log P(no unseen car's front in the cells before each one): `preference.oncoming_risk`
        self.unseen_log = np.zeros(1)
        self.sight_m = observation.SIGHT_CAP_M  # how far it believes its eyes reach
        self.view_m = self.seen_front_m = np.inf  # this step's view, the car it sees
        self._me: VehicleState | None = None  # the learner, stops and objects it looked from
        self._stops = np.zeros(2)
        self._ahead: list[VehicleState] = []
        self._views: dict = {}  # `views`, this step's
        # remember_seen: the oncoming cars seen and not yet past, hidden ones where they
        # would be at the velocity they were last seen at
        self.remembered: list[VehicleState] = []

    @property
    def looking(self) -> bool:
        """Whether it has looked at an opposite lane this episode."""
        return self.occupancy is not None

    @property
    def unseen_mps(self) -> float:
        """The speed along the road [m/s] it assumes of a car it cannot see: the fast end of
        the demonstrations' oncoming traffic (their mean less two standard deviations), or,
        without any, −phantom_speed_mps."""
        if self.prior is None:
            return -self.params.phantom_speed_mps
        return self.prior.speed_mps - UNSEEN_SDS * self.prior.speed_sd_mps

    def look(
        self,
        me: VehicleState,
        states: dict[str, VehicleState],
        ahead: list[VehicleState],
        stops: np.ndarray,
        since_s: float,
    ) -> None:
        """The belief a delivered step on, `since_s` after the last one: `ahead` are the
        objects that may hide the lane, `stops` how far across the learner can move."""
        p = self.params
        self._me, self._stops, self._ahead = me, stops, ahead
        if self.occupancy is None:
            density = (
                p.unseen_density_per_km / 1000 if self.prior is None else self.prior.density_per_m
            )
            self.occupancy = Occupancy.fresh(observation.SIGHT_CAP_M, p.occupancy_cell_m, density)
        else:
            self.occupancy.predict((me.speed_s - self.unseen_mps) * since_s)
        eye = (me.s + me.length / 2, me.d)
        lane_d = me.centre_line_m + me.lane_width_m / 2
        clear_m = observation.sight_m(me)  # what it sees, within the cap (unlimited reads so)
        explained = sight.clear_ahead_m(eye, lane_d, ahead, self.sight_m)
        if clear_m > self.sight_m:  # it sees further than it thought it could
            self.sight_m = clear_m
        elif explained >= self.sight_m and clear_m < explained - UNEXPLAINED_M:
            self.sight_m = clear_m  # nothing hides the lane: the road does (a bend)
        seen = [v for v in states.values() if v.role == "oncoming"]
        fronts = [v.s - v.length / 2 - eye[0] for v in seen if v.s - v.length / 2 > eye[0]]
        self.seen_front_m = min(fronts, default=np.inf)  # it hides what is behind it
        self.view_m = min(clear_m, self.seen_front_m)
        self.occupancy.update(self.view_m)
        if p.remember_seen:
            self.remembered = seen + self._still_hidden(me, seen, since_s)
            # a car it believes is there hides what is behind it, seen or not
            for v in self.remembered:
                if v.s - v.length / 2 > eye[0]:
                    self.seen_front_m = min(self.seen_front_m, v.s - v.length / 2 - eye[0])
        self._views = {}
        self.unseen_log = np.concatenate([[0.0], np.cumsum(np.log1p(-self.occupancy.p))])

    def _still_hidden(
        self, me: VehicleState, seen: list[VehicleState], since_s: float
    ) -> list[VehicleState]:
        """The cars remembered and not delivered now, `since_s` on at the velocity they were
        seen at: those not yet past the learner and not where its eye sees the lane clear
        (a car there would be delivered: it has turned off or slowed, and is forgotten)."""
        eye_s = me.s + me.length / 2
        delivered = {v.id for v in seen}
        kept = []
        for v in self.remembered:
            if v.id in delivered:
                continue
            v = v.moved(v.speed_s * since_s, v.speed_d * since_s)
            front = v.s - v.length / 2 - eye_s
            if v.s + v.length / 2 > me.s - me.length / 2 and not 0 < front < self.view_m:
                kept.append(v)
        return kept

    def views(self, velocity: tuple[float, float], steps: int) -> np.ndarray:
        """(steps,): how far along the opposite lane the eye will have seen, holding
        `velocity`, by each of the next steps: past the objects where they would be
        (`sight.clear_ahead_m`), in the cells' frame of now (the cars there come nearer as
        it looks)."""
        me, dt = self._me, self.dt_s
        key = (round(velocity[0], 1), round(velocity[1], 2), steps)
        if key in self._views:
            return self._views[key]
        closing = velocity[0] - self.unseen_mps
        lane_d = me.centre_line_m + me.lane_width_m / 2
        step = abs(velocity[1]) * dt
        right, left = max(self._stops[0], step), max(self._stops[1], step)
        reach, out = self.view_m, np.empty(steps)
        for k in range(1, steps + 1):
            t = k * dt
            across = min(max(velocity[1] * t, -right), left)
            eye = (me.s + me.length / 2 + velocity[0] * t, me.d + across)
            ahead = [o.moved(o.speed_s * t, o.speed_d * t) for o in self._ahead]
            sees = sight.clear_ahead_m(eye, lane_d, ahead, self.sight_m) + closing * t
            reach = max(reach, min(sees, self.seen_front_m))  # not past the car it sees
            out[k - 1] = reach
        self._views[key] = out
        return out

    def seen_before(self, velocity: tuple[float, float], steps: int) -> np.ndarray:
        """(steps,): how far along the lane the eye will have seen by the step before each
        of the next ones (`views`): a car first seen at a step is too late to turn back from
        then. Zeros before it has looked."""
        if self.occupancy is None:
            return np.zeros(steps)
        return np.concatenate([[self.view_m], self.views(velocity, steps)[:-1]])

    def information(self, velocity: tuple[float, float]) -> float:
        """The information [nats] holding `velocity` is expected to give over the unseen
        stretch of the opposite lane within epistemic_horizon_s (`views`)."""
        steps = max(1, round(self.params.epistemic_horizon_s / self.dt_s))
        return self.occupancy.gain(self.view_m, self.views(velocity, steps)[-1])
