"""demos: expert demonstrations in SUMO → demos.parquet (per vehicle per step) and
outcomes.parquet (per demonstration)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from aif_sumo import expert, store
from aif_sumo.config import Config
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import Simulation

DEMO_SCHEMA = pa.schema(
    [
        ("scenario", pa.string()),
        ("demo", pa.int32()),
        ("seed", pa.int64()),
        ("step", pa.int32()),
        ("time_s", pa.float64()),
        ("vehicle", pa.string()),
        ("role", pa.string()),
        ("x", pa.float64()),
        ("y", pa.float64()),
        ("s", pa.float64()),
        ("d", pa.float64()),
        ("speed_s", pa.float64()),
        ("speed_d", pa.float64()),
        ("lane", pa.int32()),
        ("z_s", pa.float64()),
        ("z_d", pa.float64()),
    ]
)
OUTCOME_SCHEMA = pa.schema(
    [
        ("scenario", pa.string()),
        ("demo", pa.int32()),
        ("seed", pa.int64()),
        ("outcome", pa.string()),
        ("steps", pa.int32()),
        ("duration_s", pa.float64()),
    ]
)


@dataclass(frozen=True)
class DemosSummary:
    demos: int
    overtakes: int
    path: str

    @property
    def overtake_share(self) -> float:
        return self.overtakes / self.demos


def run(config: Config) -> DemosSummary:
    out = config.run_dir / "demos"
    R_std = np.sqrt(np.asarray(config.sensor.R_m2))
    rows = {name: [] for name in DEMO_SCHEMA.names}
    outcomes = {name: [] for name in OUTCOME_SCHEMA.names}
    n = config.demos.per_scenario
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.demos.scenarios]
    with tqdm(total=n * len(scenarios), desc="demos", unit="demo") as bar:
        for scenario in scenarios:
            with Simulation(scenario, seed=config.run.seed) as sim:
                for demo, seed in enumerate(episode_seeds("train", n)):
                    rng = episode_rng(config.run.seed, scenario.name, seed)
                    episode = expert.demonstrate(sim, rng)
                    for step, (time_s, states) in enumerate(episode.steps):
                        for v in states.values():
                            z_s, z_d = np.array([v.s, v.d]) + R_std * rng.standard_normal(2)
                            row = dict(
                                scenario=scenario.name,
                                demo=demo,
                                seed=seed,
                                step=step,
                                time_s=time_s,
                                vehicle=v.id,
                                role="expert" if v.role == "learner" else v.role,
                                x=v.x,
                                y=v.y,
                                s=v.s,
                                d=v.d,
                                speed_s=v.speed_s,
                                speed_d=v.speed_d,
                                lane=v.lane,
                                z_s=z_s,
                                z_d=z_d,
                            )
                            for k, value in row.items():
                                rows[k].append(value)
                    for k, value in dict(
                        scenario=scenario.name,
                        demo=demo,
                        seed=seed,
                        outcome=episode.outcome,
                        steps=len(episode.steps),
                        duration_s=episode.duration_s,
                    ).items():
                        outcomes[k].append(value)
                    bar.update()
    meta = {
        "stage": "demos",
        "seed": config.run.seed,
        "config": config.path,
        "config_hash": config.section_hash("run", "sensor", "demos"),
    }
    store.write_table(out / "demos.parquet", pa.table(rows, schema=DEMO_SCHEMA), meta)
    store.write_table(out / "outcomes.parquet", pa.table(outcomes, schema=OUTCOME_SCHEMA), meta)
    overtakes = sum(o == "overtake" for o in outcomes["outcome"])
    return DemosSummary(len(outcomes["outcome"]), overtakes, str(out))
