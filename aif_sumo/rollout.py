"""One episode: a driver and the simulation in a loop until an outcome."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from aif_sumo.errors import SimulationError
from aif_sumo.scenario import Scenario, VehicleStart
from aif_sumo.sim import Collision, Simulation, VehicleState, safety

# How an episode ends. "near_miss": the learner broke one of SUMO's margins (minGapLat to a
# car alongside, minGap in line: `Episode.broken_margin` says which) and its pass would have
# crowded the other car, or back from the opposite lane it left an oncoming car less than
# `safety.CLEARANCE_S` ("clearance"). "error": SUMO failed inside it (the reason is in
# `Episode.error`); no learner learns from it.
OUTCOMES = ("overtake", "near_miss", "collision", "off_road", "timeout", "error")
# What each outcome a learner learns from is worth at the episode's end (the baselines' and
# the Gym environment's reward; the AFP agent's prior preference scores the same ones)
TERMINAL_REWARD = {
    "overtake": 1.0,
    "near_miss": -1.0,
    "collision": -1.0,
    "off_road": -1.0,
    "timeout": 0.0,
}

# A driver maps the road-frame states, as the learner car's sensors deliver them (None: this
# step's were lost, `sensing`), to the learner's target velocity (speed_s, speed_d).
Driver = Callable[[dict[str, VehicleState] | None], tuple[float, float]]
# what a sensor makes of the states (`sensing.Sensor`)
Sensing = Callable[[dict[str, VehicleState]], dict[str, VehicleState] | None]


@dataclass
class Episode:
    outcome: str
    duration_s: float
    collisions: list[Collision] = field(default_factory=list)
    # steps[k]: time since the start [s] and the road-frame state of every vehicle after step k
    steps: list[tuple[float, dict[str, VehicleState]]] = field(default_factory=list)
    error: str | None = None  # why SUMO failed, when the outcome is "error"
    # "minGapLat" | "minGap" | "clearance", when the outcome is "near_miss"
    broken_margin: str | None = None


def judge(
    scenario: Scenario,
    states: dict[str, VehicleState],
    collisions: list[Collision],
    off_road: bool,
    time_s: float,
    broken_margin: str | None = None,
) -> str | None:
    """The episode's outcome after this step, or None while it goes on.

    Overtake: the learner car's rear is `success_margin_m` ahead of every object's front
    (but traffic's, `Scenario.to_pass`), back in its own direction's lanes on a two-way
    road, on the road, without a collision (touching is one) and without ever breaking
    SUMO's margins (`broken_margin`: the one broken this step, which makes it a near miss).
    Running out of road counts as a timeout.
    """
    if collisions:
        return "collision"
    if off_road:
        return "off_road"
    if broken_margin is not None:
        return "near_miss"
    if any(v.id not in states for v in (scenario.learner, *scenario.to_pass)):
        return "timeout"
    me = states[scenario.learner.id]
    rear = me.s - me.length / 2
    if not safety.over_centre_line(me) and all(
        rear - (states[o.id].s + states[o.id].length / 2) >= scenario.success_margin_m
        for o in scenario.to_pass
    ):
        return "overtake"
    if time_s >= scenario.time_limit_s:
        return "timeout"
    return None


class Rollout:
    """One episode, stepped by its caller: `advance(velocity)` drives the learner one step
    (None: SUMO drives it) and `outcome` is set once the episode has ended. SUMO failing
    inside the episode ends it with the outcome "error" and `error`, the reason; the next
    `reset` starts afresh. (A start SUMO cannot insert is an error of the scenario: raised.)"""

    def __init__(self, sim: Simulation, starts: list[VehicleStart]):
        sim.reset(starts)
        self.sim, self.start_s = sim, sim.time_s
        self.steps: list[tuple[float, dict[str, VehicleState]]] = []
        self.collisions: list[Collision] = []
        self.outcome: str | None = None
        self.error: str | None = None
        self.broken_margin: str | None = None
        self._observe()

    @property
    def states(self) -> dict[str, VehicleState]:
        """Every role vehicle's state after the last step."""
        return self.steps[-1][1] if self.steps else {}

    def advance(self, velocity: tuple[float, float] | None = None) -> None:
        if self.outcome is not None:
            raise RuntimeError("the episode has ended")
        try:
            if velocity is not None:
                learner = self.sim.scenario.learner.id
                self.sim.drive_learner(*velocity, self.states[learner])
            self.sim.step()
        except SimulationError as e:
            self.outcome, self.error = "error", str(e)
            return
        self._observe()

    def _observe(self) -> None:
        sim = self.sim
        try:
            states = sim.states()
        except SimulationError as e:
            self.outcome, self.error = "error", str(e)
            return
        time_s = sim.time_s - self.start_s
        self.steps.append((time_s, states))
        self.collisions = sim.collisions(states)
        me = states.get(sim.scenario.learner.id)
        if me is not None:
            others = [v for vid, v in states.items() if vid != me.id]
            self.broken_margin = safety.broken_margin(me, others, sim.margins)
            if self.broken_margin is None and self._back_in_lane(me):
                oncoming = [v for v in others if v.role == "oncoming"]
                if safety.oncoming_time_gap_s(me, oncoming) < safety.CLEARANCE_S:
                    self.broken_margin = "clearance"
        self.outcome = judge(
            sim.scenario, states, self.collisions, sim.learner_off_road, time_s, self.broken_margin
        )

    def _back_in_lane(self, me: VehicleState) -> bool:
        """Whether the learner came back from the opposite lane in the last step."""
        if len(self.steps) < 2 or (before := self.steps[-2][1].get(me.id)) is None:
            return False
        return safety.over_centre_line(before) and not safety.over_centre_line(me)

    def episode(self) -> Episode:
        duration_s = self.steps[-1][0] if self.steps else 0.0
        collisions = [] if self.outcome == "error" else self.collisions
        broken = self.broken_margin if self.outcome == "near_miss" else None
        return Episode(self.outcome, duration_s, collisions, self.steps, self.error, broken)


def run_episode(
    sim: Simulation,
    starts: list[VehicleStart],
    driver: Driver | None = None,
    sensor: Sensing | None = None,
) -> Episode:
    """Run one episode from `starts`; `driver=None` leaves the learner car to SUMO (the
    expert). The driver sees what `sensor` delivers (None: the states as they are)."""
    rollout = Rollout(sim, starts)
    while rollout.outcome is None:
        if driver is None:
            rollout.advance(None)
        else:
            rollout.advance(driver(rollout.states if sensor is None else sensor(rollout.states)))
    return rollout.episode()
