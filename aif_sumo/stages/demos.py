"""demos: expert demonstrations in SUMO → demos.parquet (per vehicle per step) and
outcomes.parquet (per demonstration)."""

from __future__ import annotations

import dataclasses
import shutil
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from aif_sumo import expert, interrupts, store
from aif_sumo.config import Config
from aif_sumo.errors import InputError
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import Simulation
from aif_sumo.stages import STAGES

STAGE = STAGES["demos"]

_F64, _I32 = pa.float64(), pa.int32()
DEMO_SCHEMA = pa.schema(
    [
        ("scenario", pa.string()),
        ("demo", _I32),
        ("seed", pa.int64()),
        ("step", _I32),
        ("time_s", _F64),
        ("vehicle", pa.string()),
        ("role", pa.string()),
        ("x", _F64),
        ("y", _F64),
        ("s", _F64),
        ("d", _F64),
        ("speed_s", _F64),
        ("speed_d", _F64),
        ("lane", _I32),
        ("length", _F64),
        ("width", _F64),
        ("road_width_m", _F64),
        ("lane_width_m", _F64),
        ("centre_line_m", _F64),
        ("z_s", _F64),
        ("z_d", _F64),
    ]
)
OUTCOME_SCHEMA = pa.schema(
    [
        ("scenario", pa.string()),
        ("demo", _I32),
        ("seed", pa.int64()),
        ("outcome", pa.string()),
        ("steps", _I32),
        ("duration_s", _F64),
    ]
)
KEY = ["scenario", "demo"]  # the columns that name a demonstration


@dataclass(frozen=True)
class DemosSummary:
    demos: int
    overtakes: int
    path: str

    @property
    def overtake_share(self) -> float:
        return self.overtakes / self.demos

    def lines(self) -> list[str]:
        return [
            f"demos: the expert overtook in {self.overtake_share:.1%} of {self.demos} "
            f"demonstrations; written to {self.path}"
        ]


def run(config: Config, executor: Executor = IN_PROCESS, stale=None) -> DemosSummary:
    """Demonstrate every scenario (a task each), then gather the demonstrations; an expert
    that overtook in fewer than `[demos] min_overtake_share` of them is refused, and nothing
    is written (its finished demonstrations stay in the work folder)."""
    out = config.run_dir / "demos"
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.demos.scenarios]
    n = config.demos.per_scenario
    fingerprint = STAGE.fingerprint(config)
    meta = STAGE.meta(config, fingerprint)
    parts = STAGE.work_folder(config, fingerprint)
    with tqdm(total=n * len(scenarios), desc="demos", unit="demo") as bar:
        executor.map(
            _demonstrate,
            [(config, s.name, str(parts)) for s in scenarios],
            done=lambda _: bar.update(n),
        )
    order = [(s.name, demo) for s in scenarios for demo in range(n)]
    journaled = store.read_journal(parts, OUTCOME_SCHEMA, "outcomes-*").to_pylist()
    outcome = {(r["scenario"], r["demo"]): r["outcome"] for r in journaled}
    outcomes = [outcome[k] for k in order]
    share, required = outcomes.count("overtake") / len(outcomes), config.demos.min_overtake_share
    if share < required:
        raise InputError(
            f"{config.path}: the expert overtook in {share:.1%} of {len(outcomes)} "
            f"demonstrations, fewer than [demos] min_overtake_share = {required:.0%}; check "
            "the scenarios' aif.start ranges"
        )
    store.gather(parts, "steps-*", out / "demos.parquet", DEMO_SCHEMA, meta, KEY, order)
    store.gather(parts, "outcomes-*", out / "outcomes.parquet", OUTCOME_SCHEMA, meta, KEY, order)
    shutil.rmtree(parts)
    return DemosSummary(len(outcomes), outcomes.count("overtake"), str(out))


def _demonstrate(config: Config, name: str, parts: str) -> None:
    """Journal one scenario's demonstrations, but for those already journaled: the step rows
    first, then the outcome row, which marks a demonstration as done."""
    scenario = find_scenario(config.run.scenarios_dir, name)
    R_std = np.sqrt(np.asarray(config.sensor.R_m2))
    done = store.journaled(parts, KEY, f"outcomes-{name}")
    with (
        interrupts.deferred(),  # Ctrl-C ends the demonstration under way first
        Simulation(scenario, seed=config.run.seed) as sim,
        store.Journal(parts, f"steps-{name}", DEMO_SCHEMA) as steps,
        store.Journal(parts, f"outcomes-{name}", OUTCOME_SCHEMA) as outcomes,
    ):
        for demo, seed in enumerate(episode_seeds("train", config.demos.per_scenario)):
            if (name, demo) in done:
                continue
            rng = episode_rng(config.run.seed, scenario.name, seed)
            episode = expert.demonstrate(sim, rng)
            key = {"scenario": scenario.name, "demo": demo, "seed": seed}
            rows = []
            for step, (time_s, states) in enumerate(episode.steps):
                for v in states.values():
                    z_s, z_d = np.array([v.s, v.d]) + R_std * rng.standard_normal(2)
                    role = "expert" if v.role == "learner" else v.role
                    rows.append(
                        {
                            **key,
                            **dataclasses.asdict(v),
                            "step": step,
                            "time_s": time_s,
                            "vehicle": v.id,
                            "role": role,
                            "z_s": z_s,
                            "z_d": z_d,
                        }
                    )
            steps.append(rows)
            outcomes.append(
                [
                    {
                        **key,
                        "outcome": episode.outcome,
                        "steps": len(episode.steps),
                        "duration_s": episode.duration_s,
                    }
                ]
            )
            interrupts.check()
