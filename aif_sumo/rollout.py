"""One episode: a driver and the simulation in a loop until an outcome."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from aif_sumo.errors import SimulationError
from aif_sumo.scenario import Scenario, VehicleStart
from aif_sumo.sim import Collision, Simulation, VehicleState

# "error": SUMO failed inside the episode (the reason is in `Episode.error`); not learned from
OUTCOMES = ("overtake", "collision", "off_road", "timeout", "error")

# A driver maps the road-frame states to the learner's target velocity (speed_s, speed_d).
Driver = Callable[[dict[str, VehicleState]], tuple[float, float]]


@dataclass
class Episode:
    outcome: str
    duration_s: float
    collisions: list[Collision] = field(default_factory=list)
    # steps[k]: time since the start [s] and the road-frame state of every vehicle after step k
    steps: list[tuple[float, dict[str, VehicleState]]] = field(default_factory=list)
    error: str | None = None  # why SUMO failed, when the outcome is "error"


def judge(
    scenario: Scenario,
    states: dict[str, VehicleState],
    collisions: list[Collision],
    off_road: bool,
    time_s: float,
) -> str | None:
    """The episode's outcome after this step, or None while it goes on.

    Overtake: the learner car's rear is `success_margin_m` ahead of every object's front,
    on the road and without a collision. Running out of road counts as a timeout.
    """
    if collisions:
        return "collision"
    if off_road:
        return "off_road"
    if any(v.id not in states for v in scenario.vehicles):
        return "timeout"
    me = states[scenario.learner.id]
    rear = me.s - me.length / 2
    if all(
        rear - (states[o.id].s + states[o.id].length / 2) >= scenario.success_margin_m
        for o in scenario.objects
    ):
        return "overtake"
    if time_s >= scenario.time_limit_s:
        return "timeout"
    return None


def run_episode(
    sim: Simulation, starts: list[VehicleStart], driver: Driver | None = None
) -> Episode:
    """Run one episode from `starts`; `driver=None` leaves the learner car to SUMO (the expert).
    SUMO failing inside the episode ends it with the outcome "error" and the reason; the next
    `reset` starts afresh. (A start SUMO cannot insert is an error of the scenario: raised.)"""
    sim.reset(starts)
    scenario = sim.scenario
    start_s = sim.time_s
    steps = []
    try:
        while True:
            states = sim.states()
            time_s = sim.time_s - start_s
            steps.append((time_s, states))
            collisions = sim.collisions(states)
            outcome = judge(scenario, states, collisions, sim.learner_off_road, time_s)
            if outcome is not None:
                return Episode(outcome, time_s, collisions, steps)
            if driver is not None:
                sim.drive_learner(*driver(states), states[scenario.learner.id])
            sim.step()
    except SimulationError as e:
        return Episode("error", steps[-1][0] if steps else 0.0, [], steps, error=str(e))
