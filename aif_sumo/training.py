"""The paper's training protocol, shared by every learner: `start_positions` start states,
cycling over the training scenarios (training seeds only), each tried `attempts` times."""

from __future__ import annotations

from collections.abc import Iterator

from aif_sumo.config import Config
from aif_sumo.scenario import Scenario, VehicleStart
from aif_sumo.seeds import episode_rng, episode_seeds


def start_positions(
    config: Config, scenarios: list[Scenario]
) -> Iterator[tuple[int, Scenario, int, list[VehicleStart]]]:
    """(position, scenario, seed, start) for each start position, in training order."""
    n = config.online.start_positions
    seeds = episode_seeds("train", -(-n // len(scenarios)))
    for position in range(n):
        scenario = scenarios[position % len(scenarios)]
        seed = seeds[position // len(scenarios)]
        yield (
            position,
            scenario,
            seed,
            scenario.sample_start(episode_rng(config.run.seed, scenario.name, seed)),
        )
