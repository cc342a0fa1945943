"""The paper's training protocol, shared by every learner: `start_positions` start states,
cycling over the training scenarios (training seeds only), each tried `attempts` times."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from tqdm import tqdm

from aif_sumo.config import Config
from aif_sumo.rollout import Episode, run_episode
from aif_sumo.scenario import Scenario, VehicleStart, find_scenario
from aif_sumo.seeds import derive_rng, episode_rng, episode_seeds
from aif_sumo.sim import Simulation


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


@dataclass(frozen=True)
class TrainingEpisode:
    episode: int  # numbered over the whole protocol: position × attempts + attempt
    position: int
    attempt: int
    scenario: Scenario
    seed: int

    def key(self, **after_scenario) -> dict:
        """The episode's identifying columns, with `after_scenario` (such as the agent's
        name) placed after the scenario."""
        return {
            "scenario": self.scenario.name,
            **after_scenario,
            "episode": self.episode,
            "start_position": self.position,
            "attempt": self.attempt,
            "seed": self.seed,
        }


def train(
    config: Config,
    n_objects: int,
    stream: str,
    agent,
    prepare: Callable[[TrainingEpisode], None] | None = None,
    desc: str = "",
    bar_position: int = 0,
) -> Iterator[tuple[TrainingEpisode, Episode]]:
    """Run `agent` (begin, act, finish) on its share of the protocol, the episodes of the
    training scenarios with `n_objects` objects, in protocol order; yields each episode once
    the agent has finished it. `stream` names the episodes' generators; `prepare` is called
    before each episode begins; `desc` and `bar_position` place its progress bar."""
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.online.scenarios]
    c = config.online
    share = sum(len(s.objects) == n_objects for s in scenarios) / len(scenarios)
    with tqdm(total=round(c.start_positions * c.attempts * share), desc=desc or stream,
              unit="episode", position=bar_position) as bar:  # fmt: skip
        for position, scenario, seed, start in start_positions(config, scenarios):
            if len(scenario.objects) != n_objects:
                continue
            with Simulation(scenario, seed=config.run.seed) as sim:
                for attempt in range(c.attempts):
                    ep = TrainingEpisode(position * c.attempts + attempt, position, attempt,
                                         scenario, seed)  # fmt: skip
                    if prepare is not None:
                        prepare(ep)
                    rng = derive_rng(config.run.seed, stream, scenario.name, seed, attempt)
                    agent.begin(scenario.learner.id, [o.id for o in scenario.objects], rng)
                    result = run_episode(sim, start, driver=agent.act)
                    agent.finish(result.outcome)
                    yield ep, result
                    bar.update()
