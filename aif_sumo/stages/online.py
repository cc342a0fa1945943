"""online: the Active First-Person agent learns in SUMO, then learns new configurations.

One agent per object count (Table 1's difficulty I and II), each starting from the offline
model of its object count. Training visits `start_positions` start states, cycling over the
training scenarios (training seeds only), and tries each `attempts` times. Every episode's
rows go to its agent's journals as it ends (`online/.parts-<inputs>/`, with the agents'
checkpoints: a stopped stage resumes there), and are gathered into `episodes.parquet` (each
episode's summary, which the report reads) and `steps.parquet` (every step: a log for the
reader, in no manifest) when the stage finishes. Then incremental learning turns the novel
situations into new configurations, and each training run's learned models are saved as
`online/seed-<k>/afp_single.npz` / `afp_multi.npz` (`AFPModel.load`), with the figures.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from aif_sumo import methods, store, training
from aif_sumo.agents.afp.agent import AFPAgent
from aif_sumo.agents.afp.incremental import incremental_learning
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.config import Config
from aif_sumo.errors import InputError
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.models.situation import offline_models
from aif_sumo.plan import training_run
from aif_sumo.scenario import find_scenario
from aif_sumo.stages import STAGES

STAGE = STAGES["online"]
AFP = methods.get("afp")
STATE_FIELDS = ("s", "d", "speed_s", "speed_d")
# what names an episode: the protocol numbers the episodes of all a training run's agents
KEY = ["training_seed", "episode"]
_KEY_COLUMNS = [
    ("training_seed", pa.int64()),
    ("scenario", pa.string()),
    ("agent", pa.string()),
    ("episode", pa.int64()),
    ("start_position", pa.int64()),
    ("attempt", pa.int64()),
    ("seed", pa.int64()),
]
# the schema has obj1 columns whether an episode has one object or two (null then)
STEPS_SCHEMA = pa.schema(
    [
        *_KEY_COLUMNS,
        ("step", pa.int64()),
        ("time_s", pa.float64()),
        ("configuration", pa.int64()),
        ("action", pa.string()),
        ("mode", pa.string()),
        ("alpha", pa.float64()),
        ("epsilon", pa.float64()),
        ("free_energy", pa.float64()),
        ("reward", pa.float64()),
        *(
            (f"{who}_{f}", pa.float64())
            for who in ("learner", "obj0", "obj1")
            for f in STATE_FIELDS
        ),
    ]
)
EPISODE_SCHEMA = pa.schema(
    [
        *_KEY_COLUMNS,
        ("outcome", pa.string()),
        ("steps", pa.int64()),
        ("actions", pa.int64()),
        ("exploration_share", pa.float64()),
        ("mean_free_energy", pa.float64()),
        ("duration_s", pa.float64()),
        # the decisions (the steps with an ε), how many explored and their mean ε: what the
        # report reads of the per-step log, which stays out of results/ (50 MB a run)
        ("decisions", pa.int64()),
        ("explored", pa.int64()),
        ("mean_epsilon", pa.float64()),
    ]
)


@dataclass(frozen=True)
class OnlineSummary:
    episodes: int
    overtake_share: float
    models: dict[str, AFPModel]
    path: str

    def lines(self) -> list[str]:
        return [
            f"online: {self.episodes} training episodes, {self.overtake_share:.1%} overtakes",
            *(
                f"online: {name}: {len(model.mean)} configurations after incremental learning "
                f"({model.n_offline} from the demonstrations)"
                for name, model in self.models.items()
            ),
            f"online: written to {self.path}",
        ]


def run(
    config: Config, executor: Executor = IN_PROCESS, stale: set[str] | None = None
) -> OnlineSummary:
    """Train the agents (one per object count and training seed, each in a task of its own:
    they share nothing) named in `stale` (None: all), gather their rows with those of the
    others and draw the figures (of training run 0)."""
    out = config.run_dir / "online"
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.protocol.scenarios]
    if config.run.continue_from:  # each learner starts from the model that run trained
        for n_objects in {len(s.objects) for s in scenarios}:
            AFPModel.load(AFP.model_path(config.continued, n_objects, 0))
    else:
        models = offline_models(config.run_dir)
        for s in scenarios:
            if len(s.objects) not in models:
                raise InputError(
                    f"{s.sumocfg}: {len(s.objects)} objects, but no offline model was "
                    f"learned for that many (have: {sorted(models)})"
                )
    fingerprint = STAGE.fingerprint(config)
    parts, meta = STAGE.work_folder(config, fingerprint), STAGE.meta(config, fingerprint)
    plan = STAGE.tasks(config)
    todo = [t for t in plan if stale is None or t.name in stale]
    tasks = [
        (config, t.params["n_objects"], t.params["k"], str(parts), i) for i, t in enumerate(todo)
    ]
    executor.map(_train, tasks)
    # the rows of the runs up to date are kept
    keep = {training_run(t) for t in plan} - {training_run(t) for t in todo}
    for kind, schema in (("steps", STEPS_SCHEMA), ("episodes", EPISODE_SCHEMA)):
        path = out / f"{kind}.parquet"
        kept = (
            None
            if stale is None
            else store.read_kept(
                path,
                lambda t: [
                    r in keep
                    for r in zip(
                        t["training_seed"].to_pylist(), t["agent"].to_pylist(), strict=True
                    )
                ],
            )
        )
        store.gather(parts, f"{kind}-*", path, schema, meta, KEY, kept=kept)
    shutil.rmtree(parts)
    episodes = pq.read_table(out / "episodes.parquet")
    from aif_sumo import figures  # matplotlib: slow to import, so only where it draws

    df = episodes.to_pandas()
    first = df[df.training_seed == 0]  # the paper's figures show one training run
    figures.fig3_training(first, out / "fig3.png")
    figures.fig5_learning(first, out / "fig5.png")
    models = {
        methods.difficulty(t.params["n_objects"]): AFPModel.load(out.parent / t.outputs[0])
        for t in plan
        if t.params["k"] == 0
    }
    return OnlineSummary(len(df), float((df.outcome == "overtake").mean()), models, str(out))


def _train(config: Config, n_objects: int, k: int, parts: str, bar_position: int = 0) -> AFPModel:
    """Training run `k`: train the agent for `n_objects` objects on its share of the protocol
    (episode numbers stay those of the whole protocol), journaling each episode's rows as it
    ends, then learn its new configurations; the learned model is written under
    online/seed-<k>/, and run 0's Fig. 4 under online/."""
    out = config.run_dir / "online"
    name = methods.difficulty(n_objects)
    checkpoint = training.Checkpoint(Path(parts) / f"agent-{k}-{name}.pickle")
    agent, first = checkpoint.load() or (None, 0)
    if agent is None:
        agent = _start(config, n_objects, k)
    with (
        store.Journal(parts, f"steps-{k:03d}-{name}", STEPS_SCHEMA) as steps,
        store.Journal(parts, f"episodes-{k:03d}-{name}", EPISODE_SCHEMA) as episodes,
    ):
        for ep, result in training.train(
            config,
            n_objects,
            "online",
            agent,
            desc=f"online {k} {name}",
            bar_position=bar_position,
            checkpoint=checkpoint,
            first=first,
            training_seed=k,
        ):
            rows, summary = _rows(ep.key(agent=name), result, agent, ep.scenario)
            steps.append(rows)
            episodes.append([summary])
    model = incremental_learning(agent)
    model.save(AFP.model_path(config, n_objects, k))
    if k:
        return model
    from aif_sumo import figures

    before, after = agent.configs.TM, model.TM
    figures.fig4_transitions(
        before, f"a) TM of the situation model ({name})", out / f"fig4a_{name}.png"
    )
    figures.fig4_transitions(
        after, f"b) TM after incremental learning ({name})", out / f"fig4b_{name}.png"
    )
    return model


def _start(config: Config, n_objects: int, k: int) -> AFPAgent:
    """The learner of training run `k`: from the offline model, or (`[run] continue_from`)
    from the model that run's training run `k` learned, its configurations, counts and
    rows as they were (read, never written)."""
    if config.run.continue_from:
        return AFPAgent.continued(AFP.model_path(config.continued, n_objects, k), config, n_objects)
    return AFPAgent.new(config, n_objects)


def _rows(key: dict, result, agent: AFPAgent, scenario) -> tuple[list[dict], dict]:
    """This episode's step rows and its summary row."""
    names = {
        scenario.learner.id: "learner",
        **{o.id: f"obj{i}" for i, o in enumerate(scenario.objects)},
    }
    rows = []
    for k, (time_s, states) in enumerate(result.steps):
        # the last step ends the episode: the agent does not act on it
        rec = vars(agent.records[k]) if k < len(agent.records) else {}  # its fields, in order
        row = {**key, "step": k, "time_s": time_s, **rec}
        for vid, v in states.items():
            if vid not in names:  # oncoming traffic: the eval stage measures it
                continue
            for f in STATE_FIELDS:
                row[f"{names[vid]}_{f}"] = getattr(v, f)
        rows.append(row)
    F = [r.free_energy for r in agent.records if r.free_energy is not None]
    if agent.terminal_free_energy is not None:
        F.append(agent.terminal_free_energy)
    explored = [r.mode == "explore" for r in agent.records]
    epsilon = [r.epsilon for r in agent.records if r.epsilon is not None]
    summary = {
        **key,
        "outcome": result.outcome,
        "steps": len(result.steps),
        "actions": sum(r.mode != "start" for r in agent.records),
        "exploration_share": float(np.mean(explored)) if explored else 0.0,
        "mean_free_energy": float(np.mean(F)) if F else None,
        "duration_s": result.duration_s,
        "decisions": len(epsilon),
        "explored": sum(explored),
        "mean_epsilon": float(np.mean(epsilon)) if epsilon else None,
    }
    return rows, summary
