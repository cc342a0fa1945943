"""adapt: trained learners keep learning on roads they never saw, and what it costs them.

The run continued from (`[run] continue_from`) trained every learner `training_seeds` times.
Each of those models adapts to each held-out family ([adapt] families) separately, a new
adaptation from the same model per family, for the budget of the last checkpoint in
episodes of the family's training seeds (its start positions tried [protocol] attempts
times each); beside it, a learner from scratch (AFP from its offline model, a tabular
learner from an empty table) learns the same episodes: the reference. At every checkpoint a
frozen copy, saved to a model file and loaded back as eval loads one, plays the family's
[adapt] split seeds. After the last, the adapted copy plays the rows of the run continued
from again ([eval] scenarios of its object count): what it forgot, against the models as
they were, played on the same seeds ("trained").

Rows go, as they are made, to journals in `adapt/.parts-<inputs>/` beside each learner's
checkpoint: a stopped stage resumes there. Then `adapt/episodes.parquet` (every test
episode), `adapt/training.parquet` (every adaptation episode) and the measures of
`aif_sumo.adaptation`: `curves.parquet`, `transfer.parquet`, `forgetting.parquet`,
`arrival.parquet`, with the figures `curves.png` and `epsilon.png`.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from aif_sumo import adaptation, interrupts, methods, store, training
from aif_sumo.agents.baselines import qlearning
from aif_sumo.agents.baselines.tabular import TabularAgent
from aif_sumo.config import Config
from aif_sumo.errors import InputError, WorkerError
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import derive_rng, episode_seeds
from aif_sumo.sim import Simulation
from aif_sumo.stages import STAGES

STAGE = STAGES["adapt"]
# start: "trained" (the models as they are), "adapted" (learning on from them) or "scratch";
# family: the one adapted on ("" before any adaptation); checkpoint: adaptation episodes
_NAME = [
    ("method", pa.string()),
    ("start", pa.string()),
    ("training_seed", pa.int64()),
    ("family", pa.string()),
]
TEST_KEY = ["method", "start", "training_seed", "family", "checkpoint", "scenario", "seed"]
TEST_SCHEMA = pa.schema(
    [
        *_NAME,
        ("checkpoint", pa.int64()),
        ("scenario", pa.string()),
        ("seed", pa.int64()),
        ("objects", pa.int64()),
        ("outcome", pa.string()),
        ("broken_margin", pa.string()),
        ("steps", pa.int64()),
        # AFP's mean ε over the episode's decisions (null: another method), float32: its 7
        # significant digits are more than the AUC and means over episodes need, at half the bytes
        ("epsilon", pa.float32()),
    ]
)
TRAINING_KEY = ["method", "start", "training_seed", "family", "episode"]
TRAINING_SCHEMA = pa.schema(
    [
        *_NAME,
        ("episode", pa.int64()),
        ("seed", pa.int64()),
        ("outcome", pa.string()),
        ("steps", pa.int64()),
        ("epsilon", pa.float32()),
    ]
)


@dataclass(frozen=True)
class AdaptSummary:
    transfer: pa.Table  # transfer.parquet
    path: str

    def lines(self) -> list[str]:
        return [
            *(
                f"adapt: {r['method']:>16} {r['family']:<22} {r['final_pct']:6.2f}% safe after "
                f"{r['budget']} episodes (from scratch {r['scratch_final_pct']:.2f}%), "
                f"forward transfer {_signed(r['forward_transfer'])}"
                for r in self.transfer.to_pylist()
            ),
            f"adapt: written to {self.path}",
        ]


def _signed(x: float | None) -> str:
    """A forward transfer, or why there is none (neither run's curve rose above its start)."""
    return "undefined" if x is None or x != x else f"{x:+.2f}"


def run(
    config: Config, executor: Executor = IN_PROCESS, stale: set[str] | None = None
) -> AdaptSummary:
    """Run every adaptation (the tasks are independent; when any is out of date they all
    run again, from the work folder of these inputs: what finished there is kept), then
    measure them."""
    out = config.run_dir / "adapt"
    if not config.adapt.families:
        raise InputError(
            f"{config.path}: [adapt] families is unset: expected the held-out "
            "families to adapt on (pipelines/adapt.toml)"
        )
    planned = STAGE.tasks(config)  # checks the config: families, methods, the source run
    # a missing or foreign source model fails here, before any work: each loaded once
    for model in sorted(
        {
            (t.params["method"], t.params["n_objects"], t.params["k"])
            for t in planned
            if t.params["start"] != "scratch"
        }
    ):
        _check_source(config, *model)
    fingerprint = STAGE.fingerprint(config)
    meta = STAGE.meta(config, fingerprint)
    parts = STAGE.work_folder(config, fingerprint)
    executor.map(_task, [(config, t.name, t.params, str(parts)) for t in planned])
    wanted = [key for t in planned for key in _wanted(config, t.params)]
    missing = len(set(wanted) - store.journaled(parts, TEST_KEY, "test-*"))
    if missing:  # every episode ends in a row, an error one too: a task lost some
        raise WorkerError(f"adapt: {missing} of {len(wanted)} test episodes were not written")
    store.gather(parts, "test-*", out / "episodes.parquet", TEST_SCHEMA, meta, TEST_KEY, wanted)
    store.gather(parts, "train-*", out / "training.parquet", TRAINING_SCHEMA, meta, TRAINING_KEY)
    shutil.rmtree(parts)
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    trained = pq.read_table(out / "training.parquet").to_pandas()
    rng = derive_rng(config.run.seed, "adapt", "bootstrap")
    tables = {
        "curves": adaptation.curves(episodes, rng),
        "transfer": adaptation.transfer(episodes, config.adapt.checkpoints, rng),
        "forgetting": adaptation.forgetting(episodes, rng),
        "arrival": adaptation.arrival(episodes, rng),
    }
    for name, df in tables.items():
        table = pa.Table.from_pandas(df, preserve_index=False)
        store.write_table(out / f"{name}.parquet", table, meta)
    from aif_sumo import figures  # matplotlib: slow to import, so only where it draws

    labels = {m: methods.get(m).label for m in config.adapt.methods}
    figures.adaptation_curves(tables["curves"], out / "curves.png", labels)
    figures.adaptation_epsilon(trained, out / "epsilon.png")
    return AdaptSummary(pa.Table.from_pandas(tables["transfer"], preserve_index=False), str(out))


def _wanted(config: Config, params: dict) -> list[tuple]:
    """The test episodes a task plays, as their keys: the family's seeds at every checkpoint
    of an adaptation, the rows' seeds before ("trained") and after it ("adapted")."""
    a, source = config.adapt, config.continued
    name = (params["method"], params["start"], params["k"], params["family"])
    keys = []
    if params["start"] != "trained":
        keys += [
            (*name, c, params["family"], s)
            for c in a.checkpoints
            for s in episode_seeds(a.split, a.episodes)
        ]
    if params["start"] != "scratch":
        at = 0 if params["start"] == "trained" else a.checkpoints[-1]
        keys += [
            (*name, at, row.name, s)
            for row in _rows(source, params["n_objects"])
            for s in episode_seeds(a.split, a.forgetting_episodes)
        ]
    return keys


def _rows(source: Config, n_objects: int):
    """The scenarios the run continued from tested its models with `n_objects` objects on."""
    found = [find_scenario(source.run.scenarios_dir, s) for s in source.eval.scenarios]
    return [s for s in found if len(s.objects) == n_objects]


def _source(config: Config, method: str, n_objects: int, k: int) -> Path:
    """The model file of the run continued from that the learner starts from."""
    return methods.get(method).model_path(config.continued, n_objects, k)


def _check_source(config: Config, method: str, n_objects: int, k: int) -> None:
    """Load the model file `_source` names: a missing or foreign one is an InputError
    naming it."""
    path = _source(config, method, n_objects, k)
    methods.get(method).agent.load(path, config.for_method(method), n_objects)


def _task(config: Config, name: str, params: dict, parts: str) -> None:
    """One task: the models as they are on the rows they were tested on ("trained"), or one
    adaptation ("adapted", "scratch") with its checkpoints; each goes on where it stopped."""
    method, k, start, n = params["method"], params["k"], params["start"], params["n_objects"]
    config = config.for_method(method)
    m, parts = methods.get(method), Path(parts)
    todo = set(_wanted(config, params)) - store.journaled(parts, TEST_KEY, f"test-{name}")
    with store.Journal(parts, f"test-{name}", TEST_SCHEMA) as journal:

        def play(model, checkpoint: int, scenarios) -> None:
            """A frozen copy of the model file `model()` gives on the seeds of `scenarios`
            still to play at `checkpoint`."""
            head = (method, start, k, params["family"], checkpoint)
            left = {
                sc.name: sorted(x[-1] for x in todo if x[:5] == head and x[5] == sc.name)
                for sc in scenarios
            }
            if not any(left.values()):
                return
            agent = m.agent.load(model(), config, n)  # as eval loads one: frozen
            for scenario in scenarios:
                if not left[scenario.name]:
                    continue
                with interrupts.deferred(), Simulation(scenario, seed=config.run.seed) as sim:
                    for seed in left[scenario.name]:
                        result = m.test_episode(config, sim, agent, seed)
                        journal.append(
                            [
                                {
                                    **dict(
                                        zip(TEST_KEY, (*head, scenario.name, seed), strict=True)
                                    ),
                                    "objects": n,
                                    "outcome": result.outcome,
                                    "broken_margin": result.broken_margin,
                                    "steps": len(result.steps),
                                    "epsilon": _epsilon(agent),
                                }
                            ]
                        )
                        interrupts.check()

        rows = _rows(config.continued, n)
        if start == "trained":
            play(lambda: _source(config, method, n, k), 0, rows)
            return
        learner = _adapt(config, name, params, parts, play)
        if start == "adapted":
            play(learner, config.adapt.checkpoints[-1], rows)


def _adapt(config: Config, name: str, params: dict, parts: Path, play):
    """Train the learner on its family to each checkpoint in turn, where a frozen copy of it
    plays (`play`); a checkpoint of the learner (`training.Checkpoint`) is saved at each and
    every `training.CHECKPOINT_EVERY` episodes, so a rerun goes on from the last. Returns
    what gives the last checkpoint's model file."""
    method, k, start, family = params["method"], params["k"], params["start"], params["family"]
    m, n = methods.get(method), params["n_objects"]
    a, p, b = config.adapt, config.protocol, config.baselines
    budget = a.checkpoints[-1]
    here = dataclasses.replace(
        config,
        protocol=dataclasses.replace(
            p, scenarios=(family,), start_positions=max(1, math.ceil(budget / p.attempts))
        ),
    )
    checkpoint = training.Checkpoint(parts / f"agent-{name}.pickle")
    agent, first = checkpoint.load() or (_learner(config, method, n, k, start), 0)

    def prepare(ep: training.TrainingEpisode) -> None:  # ε falls over the budget
        if isinstance(agent, TabularAgent):
            agent.epsilon = qlearning.epsilon(ep.episode, budget, b.explore_share, b.epsilon_min)

    def model(c: int):
        def saved() -> Path:  # what it has learned by now, as a model file
            path = parts / "models" / f"{name}-{c:06d}{Path(m.model_file).suffix}"
            agent.save(path)
            return path

        return saved

    with store.Journal(parts, f"train-{name}", TRAINING_SCHEMA) as journal:
        for c in a.checkpoints:
            if first < c:
                for ep, result in training.train(
                    here,
                    n,
                    f"adapt-{start}",
                    agent,
                    prepare,
                    f"adapt {name}",
                    checkpoint=checkpoint,
                    first=first,
                    training_seed=k,
                ):
                    journal.append(
                        [
                            {
                                "method": method,
                                "start": start,
                                "training_seed": k,
                                "family": family,
                                "episode": ep.episode,
                                "seed": ep.seed,
                                "outcome": result.outcome,
                                "steps": len(result.steps),
                                "epsilon": _epsilon(agent),
                            }
                        ]
                    )
                    if ep.episode + 1 >= c:
                        break
                first = c
                checkpoint.save(agent, c)
            if c == first:  # the learner is as it was at c (a rerun: at its last checkpoint)
                play(model(c), c, [find_scenario(config.run.scenarios_dir, family)])
    return model(budget)


def _learner(config: Config, method: str, n_objects: int, k: int, start: str):
    """A learner from the model training run `k` of the run continued from made ("adapted"),
    or a fresh one ("scratch")."""
    agent = methods.get(method).agent
    if start == "adapted":
        return agent.continued(_source(config, method, n_objects, k), config, n_objects)
    return agent.new(config, n_objects)


def _epsilon(agent) -> float | None:
    """AFP's mean ε over the decisions of its last episode (None for another agent, or an
    episode without an estimate)."""
    values = [r.epsilon for r in getattr(agent, "records", ()) if r.epsilon is not None]
    return float(np.mean(values)) if values else None
