"""baselines: Q-learning, MaxEnt IRL and self-learning trained in SUMO with the AFP agent's
budget, actions and training scenarios.

Each method trains one agent per object count, over the same start positions × attempts as
the online stage (`training.start_positions`), and writes `baselines/<method>/episodes.parquet`
(one row per training episode, written as it ends and gathered at the end) and
`baselines/<method>_<single|multi>.json`. IRL first watches SUMO's driver on every training
scenario (`[baselines] irl_demos` each).
"""

from __future__ import annotations

import itertools
import shutil
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from aif_sumo import manifest, store, training
from aif_sumo.agents import compass, qlearning, sumo_driver
from aif_sumo.agents.irl import MaxEntIRL
from aif_sumo.agents.qlearning import QLearning
from aif_sumo.agents.self_learning import SelfLearning
from aif_sumo.agents.tabular import EpisodeLog, TabularAgent, TabularParams, discretise
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.rollout import Episode
from aif_sumo.scenario import Scenario, find_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import Simulation

METHODS: dict[str, type[TabularAgent]] = {
    "qlearning": QLearning,
    "irl": MaxEntIRL,
    "self_learning": SelfLearning,
}
DIFFICULTY = {1: "single", 2: "multi"}


@dataclass(frozen=True)
class BaselinesSummary:
    overtake_share: dict[str, float]  # per method, over its training episodes
    path: str


def params(config: Config) -> TabularParams:
    b, o = config.baselines, config.online
    return TabularParams(b.alpha, b.gamma, b.step_cost, o.speed_step_mps, o.lateral_mps)


def model_path(config: Config, method: str, n_objects: int):
    return config.run_dir / "baselines" / f"{method}_{DIFFICULTY[n_objects]}.json"


def load_agent(config: Config, method: str, n_objects: int) -> TabularAgent:
    return METHODS[method].load(model_path(config, method, n_objects), stage="baselines")


def run(config: Config, executor: Executor = IN_PROCESS) -> BaselinesSummary:
    """Train every method's agent per object count, each a task of its own (they share
    nothing), then gather each method's training log."""
    out = config.run_dir / "baselines"
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.online.scenarios]
    counts = sorted({len(s.objects) for s in scenarios})
    methods = config.baselines.methods
    for method in methods:
        _parts(config, method)
    tasks = [(config, m, n, i) for i, (m, n) in enumerate((m, n) for m in methods for n in counts)]
    executor.map(_train, tasks)
    shares = {}
    for method in methods:
        parts = _parts(config, method)
        episodes = pq.read_table(sorted(parts.glob("episode-*.parquet")))
        store.write_table(out / method / "episodes.parquet", episodes, _meta(config, method))
        shutil.rmtree(parts)
        outcomes = episodes.column("outcome").to_pylist()
        shares[method] = outcomes.count("overtake") / len(outcomes)
    return BaselinesSummary(shares, str(out))


def _parts(config: Config, method: str) -> Path:
    """`method`'s work folder for this config: finished episodes and checkpoints."""
    fingerprint = manifest.fingerprint(config, "baselines")
    return store.work_folder(config.run_dir / "baselines" / method, fingerprint)


def _meta(config: Config, method: str) -> dict:
    return {
        "stage": "baselines",
        "method": method,
        "seed": config.run.seed,
        "config": config.path,
        "config_hash": config.section_hash("run", "online", "baselines"),
    }


def _train(config: Config, method: str, n_objects: int, bar_position: int = 0) -> None:
    """Train `method`'s agent for `n_objects` objects on its share of the protocol (episode
    numbers and ε stay those of the whole protocol) and save it."""
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.online.scenarios]
    mine = [s for s in scenarios if len(s.objects) == n_objects]
    parts = _parts(config, method)
    c, b, meta = config.online, config.baselines, _meta(config, method)
    total = c.start_positions * c.attempts
    name = DIFFICULTY[n_objects]
    checkpoint = training.Checkpoint(parts / f"agent-{name}.pickle")
    agent, first = checkpoint.load() or (None, 0)
    if agent is None:
        agent = METHODS[method](n_objects, params(config))
        if method == "irl":
            _demonstrate(config, mine, agent)

    def prepare(ep: training.TrainingEpisode) -> None:  # ε by the protocol's episode number
        agent.epsilon = qlearning.epsilon(ep.episode, total, b.explore_share, b.epsilon_min)

    for ep, result in training.train(
        config, n_objects, method, agent, prepare, f"{method} {name}", bar_position,
        checkpoint, first,
    ):  # fmt: skip
        row = {
            "method": method,
            **ep.key(agent=name),
            "outcome": result.outcome,
            "steps": len(result.steps),
            "actions": len(agent.log.actions),
            "exploration_share": _mean(agent.log.explored),
            "epsilon": agent.epsilon,
            "duration_s": result.duration_s,
        }
        table = pa.Table.from_pylist([row])
        store.write_table(parts / f"episode-{ep.episode:07d}.parquet", table, meta, durable=False)
    if method == "irl":
        agent.fit()  # the policy for the reward learned from every transition met
    agent.save(model_path(config, method, n_objects))


def _demonstrate(config: Config, scenarios: list[Scenario], agent: MaxEntIRL) -> None:
    """SUMO's driver on every one of `scenarios`, read as compass actions, for IRL."""
    n = config.baselines.irl_demos
    with tqdm(total=n * len(scenarios), desc="irl demos", unit="demo", leave=False) as bar:
        for scenario in scenarios:
            with Simulation(scenario, seed=config.run.seed) as sim:
                for seed in episode_seeds("train", n):
                    episode = sumo_driver.drive(
                        sim, episode_rng(config.run.seed, scenario.name, seed)
                    )
                    log = as_compass(episode, scenario)
                    if log.states:
                        agent.add_demonstration(log, episode.outcome)
                    bar.update()


def as_compass(episode: Episode, scenario: Scenario) -> EpisodeLog:
    """A driven episode as discretised states and the compass direction nearest to what the
    driver did over each step."""
    log = EpisodeLog()
    learner, objects = scenario.learner.id, [o.id for o in scenario.objects]
    for (t0, now), (t1, nxt) in itertools.pairwise(episode.steps):
        if learner not in nxt or learner not in now:
            break
        dt = t1 - t0
        me, me_next = now[learner], nxt[learner]
        accel = (me_next.speed_s - me.speed_s) / dt
        lateral = (me_next.d - me.d) / dt
        log.states.append(discretise(me, [now[o] for o in objects]))
        log.actions.append(compass.nearest(accel, lateral, 0.3, 0.2))
        log.explored.append(False)
    return log


def _mean(flags: list[bool]) -> float:
    return sum(flags) / len(flags) if flags else 0.0
