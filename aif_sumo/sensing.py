"""The learner car's sensors: what reaches its driver each step.

What the sensors deliver is a property of the world, set by the test condition: each
vehicle's position along and across the road with Gaussian noise of variance `R_m2` (Eq. 1's
v), and on a share `drop` of the steps nothing at all (the driver is called with None).
What a learner assumes of its sensor (the AFP model's R) is its own, fixed when it learned;
the two agree in training, where the world's sensor is `[sensor] R_m2` with no drops.

Where the world's sensor comes from, first found first: `[eval] sensor_R_m2` (and
`sensor_drop`) when testing, then the scenario's `aif.sensor.R_m2` (and `aif.sensor.drop`)
on its learner vehicle, then `[sensor] R_m2` with no drops. Speeds are delivered as SUMO
has them: Eq. 1 is a position sensor, and the AFP agent estimates velocities from
positions. On a two-way road the sensor sees as far as the scenario's `aif.sight_m` and not
through other vehicles (`sight`), whoever drives: only SUMO's own driver sees everything.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aif_sumo import sight
from aif_sumo.config import Config
from aif_sumo.scenario import Scenario
from aif_sumo.seeds import derive_rng
from aif_sumo.sim import VehicleState


@dataclass(frozen=True)
class Sensing:
    R_m2: tuple[float, float]  # noise variance along s and across d [m^2]
    drop: float = 0.0  # share of steps that deliver nothing
    sight_m: float | None = None  # how far it sees on a two-way road (None: a one-way road)

    @classmethod
    def of(cls, config: Config, scenario: Scenario, testing: bool) -> Sensing:
        eyes = sight_of(scenario)
        if testing and config.eval.sensor_R_m2:
            return cls(tuple(config.eval.sensor_R_m2), config.eval.sensor_drop, eyes)
        if scenario.sensor_R_m2 is not None:
            return cls(scenario.sensor_R_m2, scenario.sensor_drop, eyes)
        return cls(tuple(config.sensor.R_m2), sight_m=eyes)

    def sensor(self, rng: np.random.Generator) -> Sensor:
        return Sensor(self, rng)


def sight_of(scenario: Scenario) -> float | None:
    """How far the learner's eyes reach on `scenario`'s two-way road with oncoming traffic
    (None: a road without it, where they see every car)."""
    return (scenario.sight_m or float("inf")) if scenario.oncoming else None


def episode_sensor(
    config: Config, scenario: Scenario, testing: bool, run_seed: int, *episode: str | int
) -> Sensor:
    """The world's sensor of one episode, its generator from `run_seed` and the keys naming
    the episode (every learner of a run meets the same readings in the same episode)."""
    sensing = Sensing.of(config, scenario, testing)
    return sensing.sensor(derive_rng(run_seed, "sensor", scenario.name, *episode))


class Sensor:
    """One episode's sensor: `rng` draws its noise and its drops."""

    def __init__(self, sensing: Sensing, rng: np.random.Generator):
        self.std = np.sqrt(sensing.R_m2)
        self.drop = sensing.drop
        self.sight_m = sensing.sight_m
        self.rng = rng
        self._started = False  # the first step always delivers: a driver starts from a view

    def __call__(self, states: dict[str, VehicleState]) -> dict[str, VehicleState] | None:
        """The states as sensed: positions with noise, or None when this step's are lost."""
        if self._started and self.drop and self.rng.random() < self.drop:
            return None
        self._started = True
        if self.sight_m is not None:  # what the eyes reach, before the readings' noise
            states = sight.seen(states, self.sight_m)
        noise = self.std * self.rng.standard_normal((len(states), 2))
        return {
            vid: v.moved(ds, dd) for (vid, v), (ds, dd) in zip(states.items(), noise, strict=True)
        }
