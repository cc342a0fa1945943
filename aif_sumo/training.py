"""The paper's training protocol, shared by every learner: `start_positions` start states,
cycling over the training scenarios (training seeds only), each tried `attempts` times;
a learner stopped halfway resumes from its checkpoint with the same rows."""

from __future__ import annotations

import pickle
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from aif_sumo import interrupts, seeds, store
from aif_sumo.agents.base import Agent, learning
from aif_sumo.config import Config
from aif_sumo.rollout import Episode, run_episode
from aif_sumo.scenario import Scenario, VehicleStart, find_scenario
from aif_sumo.seeds import derive_rng, episode_rng, episode_seeds
from aif_sumo.sensing import episode_sensor
from aif_sumo.sim import Simulation


def start_positions(
    config: Config, scenarios: list[Scenario], run_seed: int
) -> Iterator[tuple[int, Scenario, int, list[VehicleStart]]]:
    """(position, scenario, seed, start) for each start position, in training order, drawn
    with `run_seed` (a training run's, `seeds.training_seed`)."""
    n = config.protocol.start_positions
    train = episode_seeds("train", -(-n // len(scenarios)))
    for position in range(n):
        scenario = scenarios[position % len(scenarios)]
        seed = train[position // len(scenarios)]
        yield (
            position,
            scenario,
            seed,
            scenario.sample_start(episode_rng(run_seed, scenario.name, seed)),
        )


@dataclass(frozen=True)
class TrainingEpisode:
    episode: int  # numbered over the whole protocol: position × attempts + attempt
    position: int
    attempt: int
    scenario: Scenario
    seed: int
    training_seed: int  # which of the run's independent training runs (0, 1, …)

    def key(self, **after_scenario) -> dict:
        """The episode's identifying columns, with `after_scenario` (such as the agent's
        name) placed after the scenario."""
        return {
            "training_seed": self.training_seed,
            "scenario": self.scenario.name,
            **after_scenario,
            "episode": self.episode,
            "start_position": self.position,
            "attempt": self.attempt,
            "seed": self.seed,
        }


CHECKPOINT_EVERY = 100  # episodes: the most a killed learner has to run again


class Checkpoint:
    """A learner between episodes, pickled whole (its tables, experience and generators),
    with the protocol episode it goes on from: a work file in its stage's hidden parts
    folder, gone when the stage finishes. Never a result: learned models are JSON."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def load(self):
        """(agent, next episode), or None when there is no checkpoint."""
        try:
            return pickle.loads(self.path.read_bytes())
        except FileNotFoundError:
            return None

    def save(self, agent, next_episode: int) -> None:
        store.write_bytes(self.path, pickle.dumps((agent, next_episode)))


def train(
    config: Config,
    n_objects: int,
    stream: str,
    agent: Agent,
    prepare: Callable[[TrainingEpisode], None] | None = None,
    desc: str = "",
    bar_position: int = 0,
    checkpoint: Checkpoint | None = None,
    first: int = 0,
    training_seed: int = 0,
) -> Iterator[tuple[TrainingEpisode, Episode]]:
    """Train `agent` on its share of the protocol, the episodes of the
    training scenarios with `n_objects` objects, in protocol order; yields each episode once
    the agent has finished and learned from it (`agents.base`: the loop calls
    its `learn`). `stream` names the episodes' generators; `prepare` is called
    before each episode begins; `desc` and `bar_position` place its progress bar;
    `training_seed`: which of the run's independent training runs this is (its draws derive
    from `seeds.training_seed`).

    Resuming: episodes numbered below `first` are skipped (the checkpoint's agent has them).
    Once the caller has written each episode, `checkpoint` is saved every `CHECKPOINT_EVERY`
    episodes, and at once after Ctrl-C, which then stops the training (KeyboardInterrupt)."""
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.protocol.scenarios]
    c = config.protocol
    share = sum(len(s.objects) == n_objects for s in scenarios) / len(scenarios)
    run_seed = seeds.training_seed(config.run.seed, training_seed)
    drive = learning(agent)
    done, next_episode = 0, first  # episodes this run has trained; where a rerun goes on
    with (
        interrupts.deferred(),
        tqdm(
            total=round(c.start_positions * c.attempts * share),
            desc=desc or stream,
            unit="episode",
            position=bar_position,
        ) as bar,
    ):
        for position, scenario, seed, start in start_positions(config, scenarios, run_seed):
            if len(scenario.objects) != n_objects:
                continue
            if (position + 1) * c.attempts <= first:  # trained on before the checkpoint
                bar.update(c.attempts)
                continue
            if checkpoint and done and interrupts.requested():  # Ctrl-C while SUMO closed
                checkpoint.save(agent, next_episode)
            interrupts.check()
            with Simulation(scenario, seed=run_seed) as sim:
                for attempt in range(c.attempts):
                    ep = TrainingEpisode(
                        position * c.attempts + attempt,
                        position,
                        attempt,
                        scenario,
                        seed,
                        training_seed,
                    )
                    if ep.episode < first:
                        bar.update()
                        continue
                    if prepare is not None:
                        prepare(ep)
                    rng = derive_rng(run_seed, stream, scenario.name, seed, attempt)
                    agent.begin(scenario.learner.id, [o.id for o in scenario.objects], rng)
                    sensor = episode_sensor(config, scenario, False, run_seed, seed, attempt)
                    result = run_episode(sim, start, driver=drive, sensor=sensor)
                    agent.finish(result.outcome)
                    agent.learn(result.outcome)
                    yield ep, result
                    bar.update()
                    done, next_episode = done + 1, ep.episode + 1
                    if checkpoint and (interrupts.requested() or done % CHECKPOINT_EVERY == 0):
                        checkpoint.save(agent, next_episode)
                    interrupts.check()
        if checkpoint and done:  # trained to the end: a rerun only does what follows
            checkpoint.save(agent, c.start_positions * c.attempts)
