"""baselines: Q-learning, MaxEnt IRL and self-learning trained in SUMO with the AFP agent's
budget, actions and training scenarios, and behaviour cloning fitted on its demonstrations.

Each method trains one agent per object count and training run. Those trained in SUMO go
over the same start positions × attempts as the online stage (`training.start_positions`)
and write `baselines/<method>/episodes.parquet` (one row per training episode, written as it
ends and gathered at the end); every method writes
`baselines/seed-<k>/<method>_<single|multi>.npz` (`.zip` for DQN and PPO). A method
trained here is one registered in `aif_sumo.methods` with `trained_by="baselines"`. IRL
first watches SUMO's driver on every training scenario (`[baselines] irl_demos` each); BC
reads the demos stage's demonstrations.
"""

from __future__ import annotations

import itertools
import shutil
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from aif_sumo import expert, methods, seeds, sensing, sight, store, training
from aif_sumo.agents import compass
from aif_sumo.agents.baselines import qlearning
from aif_sumo.agents.baselines.tabular import EpisodeLog, TabularAgent, state_of
from aif_sumo.config import Config
from aif_sumo.errors import InputError
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.plan import combined_key, training_run
from aif_sumo.rollout import Episode
from aif_sumo.scenario import Scenario, find_scenario
from aif_sumo.seeds import derive_rng, episode_rng, episode_seeds
from aif_sumo.sim import Simulation
from aif_sumo.stages import STAGES

STAGE = STAGES["baselines"]
# the training log's measures as float32: 7 significant digits, half float64's bytes
EPISODE_SCHEMA = pa.schema(
    [
        ("method", pa.string()),
        ("training_seed", pa.int64()),
        ("scenario", pa.string()),
        ("agent", pa.string()),
        ("episode", pa.int64()),
        ("start_position", pa.int64()),
        ("attempt", pa.int64()),
        ("seed", pa.int64()),
        ("outcome", pa.string()),
        ("steps", pa.int64()),
        ("actions", pa.int64()),
        ("exploration_share", pa.float32()),
        ("epsilon", pa.float32()),
        ("duration_s", pa.float32()),
    ]
)
# what names an episode: the protocol numbers the episodes of all a training run's agents
KEY = ["training_seed", "episode"]


@dataclass(frozen=True)
class BaselinesSummary:
    overtake_share: dict[str, float]  # per method, over its training episodes
    path: str

    def lines(self) -> list[str]:
        return [
            *(
                f"baselines: {method}: {share:.1%} overtakes over its training episodes"
                for method, share in self.overtake_share.items()
            ),
            f"baselines: written to {self.path}",
        ]


def run(
    config: Config, executor: Executor = IN_PROCESS, stale: set[str] | None = None
) -> BaselinesSummary:
    """Train every method's agent per object count and training run named in `stale`
    (None: all), each a task of its own (they share nothing), then gather each method's
    training log with the rows of its runs that were up to date."""
    out = config.run_dir / "baselines"
    mine = methods.trained_by("baselines")
    for method in config.baselines.methods:
        if method not in mine:
            raise InputError(
                f"{config.path}: [baselines] methods = {method!r}: expected one "
                f"of {', '.join(mine)}"
            )
        if config.run.continue_from and not methods.get(method).agent.learns_on:
            able = [m for m in mine if methods.get(m).agent.learns_on]
            raise InputError(
                f"{config.path}: [baselines] methods = {method!r}, which cannot "
                f"learn on from a trained model ([run] continue_from): expected "
                f"some of {', '.join(able)}"
            )
    fingerprint = STAGE.fingerprint(config)
    in_sumo = [m for m in config.baselines.methods if methods.get(m).in_sumo]
    planned = STAGE.tasks(config)
    todo = [t for t in planned if stale is None or t.name in stale]
    runs = {m: {training_run(t): t for t in planned if t.params["method"] == m} for m in in_sumo}
    ran = {m: {training_run(t) for t in todo if t.params["method"] == m} for m in in_sumo}
    parts = {m: STAGE.work_folder(config, fingerprint, m) for m in in_sumo if ran[m]}
    tasks = [
        (
            config,
            t.params["method"],
            t.params["n_objects"],
            t.params["k"],
            str(parts.get(t.params["method"], "")),
            i,
        )
        for i, t in enumerate(todo)
    ]
    executor.map(_task, tasks)
    shares = {}
    for method in in_sumo:
        path = out / method / "episodes.parquet"
        keep = set(runs[method]) - ran[method]
        kept = (
            None
            if stale is None
            else store.read_kept(
                path,
                lambda t, keep=keep: [
                    r in keep
                    for r in zip(
                        t["training_seed"].to_pylist(), t["agent"].to_pylist(), strict=True
                    )
                ],
            )
        )
        if method in parts or kept is not None and kept.num_rows < pq.read_metadata(path).num_rows:
            # its own runs' key in its file: another method's runs leave it as it is
            meta = STAGE.meta(config, combined_key(runs[method].values()), method=method)
            # nothing journaled when only runs went: the kept rows alone
            folder = parts.get(method, out / method)
            store.gather(folder, "*", path, EPISODE_SCHEMA, meta, KEY, kept=kept)
            if method in parts:
                shutil.rmtree(parts[method])
        outcomes = pq.read_table(path, columns=["outcome"]).column(0).to_pylist()
        shares[method] = outcomes.count("overtake") / len(outcomes)
    return BaselinesSummary(shares, str(out))


def _task(
    config: Config, method: str, n_objects: int, k: int, parts: str, bar_position: int = 0
) -> None:
    config = config.for_method(method)  # its own [baselines.<method>] settings
    m = methods.get(method)
    if m.trainer is not None:
        m.trainer(
            config,
            method,
            n_objects,
            k,
            Path(parts),
            EPISODE_SCHEMA,
            methods.difficulty(n_objects),
            m.model_path(config, n_objects, k),
        )
    elif m.in_sumo:
        _train(config, method, n_objects, k, parts, bar_position)
    else:
        _fit_on_demos(config, method, n_objects, k)


def _fit_on_demos(config: Config, method: str, n_objects: int, k: int) -> None:
    """Training run `k` of a method fitted on the demos stage's demonstrations (behaviour
    cloning), with a seed of its own from the run's training seed; saves the agent."""
    demos = pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()
    rng = derive_rng(seeds.training_seed(config.run.seed, k), method, n_objects)
    agent = methods.get(method).agent.new(config, n_objects, demos, int(rng.integers(2**31)))
    agent.save(methods.get(method).model_path(config, n_objects, k))


def _train(
    config: Config, method: str, n_objects: int, k: int, parts: str, bar_position: int = 0
) -> None:
    """Training run `k` of `method`'s agent for `n_objects` objects, on its share of the
    protocol (episode numbers and ε stay those of the whole protocol), each episode's row
    journaled as it ends; saves the agent."""
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.protocol.scenarios]
    mine = [s for s in scenarios if len(s.objects) == n_objects]
    parts = Path(parts)
    c, b = config.protocol, config.baselines
    total = c.start_positions * c.attempts
    name = methods.difficulty(n_objects)
    checkpoint = training.Checkpoint(parts / f"agent-{k}-{name}.pickle")
    agent, first = checkpoint.load() or (None, 0)
    if agent is None and config.run.continue_from:  # its table as that run left it
        source = methods.get(method).model_path(config.continued, n_objects, k)
        agent = methods.get(method).agent.continued(source, config, n_objects)
    elif agent is None:
        agent = methods.get(method).agent.new(config, n_objects)
        if agent.demonstrated:
            _demonstrate(config, mine, agent, seeds.training_seed(config.run.seed, k))

    def prepare(ep: training.TrainingEpisode) -> None:  # ε by the protocol's episode number
        agent.epsilon = qlearning.epsilon(ep.episode, total, b.explore_share, b.epsilon_min)

    with store.Journal(parts, f"{k:03d}-{name}", EPISODE_SCHEMA) as journal:
        for ep, result in training.train(
            config,
            n_objects,
            method,
            agent,
            prepare,
            f"{method} {k} {name}",
            bar_position,
            checkpoint,
            first,
            training_seed=k,
        ):
            journal.append(
                [
                    {
                        "method": method,
                        **ep.key(agent=name),
                        "outcome": result.outcome,
                        "steps": len(result.steps),
                        "actions": len(agent.log.actions),
                        "exploration_share": _mean(agent.log.explored),
                        "epsilon": agent.epsilon,
                        "duration_s": result.duration_s,
                    }
                ]
            )
    agent.end_training()
    agent.save(methods.get(method).model_path(config, n_objects, k))


def _demonstrate(
    config: Config, scenarios: list[Scenario], agent: TabularAgent, run_seed: int
) -> None:
    """SUMO's driver on every one of `scenarios`, read as compass actions (for IRL), from
    starts drawn with the training run's seed."""
    n = config.baselines.irl_demos
    with tqdm(total=n * len(scenarios), desc="irl demos", unit="demo", leave=False) as bar:
        for scenario in scenarios:
            with Simulation(scenario, seed=run_seed) as sim:
                for seed in episode_seeds("train", n):
                    episode = expert.demonstrate(sim, episode_rng(run_seed, scenario.name, seed))
                    log = as_compass(episode, scenario)
                    if log.states:
                        agent.add_demonstration(log, episode.outcome)
                    bar.update()


def as_compass(episode: Episode, scenario: Scenario) -> EpisodeLog:
    """A driven episode as discretised states, as the learner's eyes would have seen them
    (`sensing.sight_of`: SUMO's driver sees everything), and the compass direction nearest
    to what the driver did over each step."""
    log = EpisodeLog()
    learner, objects = scenario.learner.id, [o.id for o in scenario.objects]
    eyes = sensing.sight_of(scenario)
    for (t0, now), (t1, nxt) in itertools.pairwise(episode.steps):
        if learner not in nxt or learner not in now:
            break
        me, me_next = now[learner], nxt[learner]
        seen = now if eyes is None else sight.seen(now, eyes)
        log.states.append(state_of(seen, learner, objects))
        log.actions.append(compass.of_step(me.speed_s, me.d, me_next.speed_s, me_next.d, t1 - t0))
        log.explored.append(False)
    return log


def _mean(flags: list[bool]) -> float:
    return sum(flags) / len(flags) if flags else 0.0
