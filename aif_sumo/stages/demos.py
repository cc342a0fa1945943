"""demos: expert demonstrations in SUMO → demos.parquet (per vehicle per step) and
outcomes.parquet (per demonstration)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from aif_sumo import expert, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import Simulation

_F64, _I32 = pa.float64(), pa.int32()
DEMO_SCHEMA = pa.schema([
    ("scenario", pa.string()), ("demo", _I32), ("seed", pa.int64()), ("step", _I32),
    ("time_s", _F64), ("vehicle", pa.string()), ("role", pa.string()), ("x", _F64), ("y", _F64),
    ("s", _F64), ("d", _F64), ("speed_s", _F64), ("speed_d", _F64), ("lane", _I32),
    ("road_width_m", _F64), ("z_s", _F64), ("z_d", _F64),
])  # fmt: skip
OUTCOME_SCHEMA = pa.schema([
    ("scenario", pa.string()), ("demo", _I32), ("seed", pa.int64()), ("outcome", pa.string()),
    ("steps", _I32), ("duration_s", _F64),
])  # fmt: skip


@dataclass(frozen=True)
class DemosSummary:
    demos: int
    overtakes: int
    path: str

    @property
    def overtake_share(self) -> float:
        return self.overtakes / self.demos


def run(config: Config, executor: Executor = IN_PROCESS) -> DemosSummary:
    out = config.run_dir / "demos"
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.demos.scenarios]
    n = config.demos.per_scenario
    with tqdm(total=n * len(scenarios), desc="demos", unit="demo") as bar:
        results = executor.map(
            _demonstrate, [(config, s.name) for s in scenarios], done=lambda r: bar.update(n)
        )
    rows = [row for r, _ in results for row in r]
    outcomes = [o for _, os in results for o in os]
    meta = {"stage": "demos", "seed": config.run.seed, "config": config.path,
            "config_hash": config.section_hash("run", "sensor", "demos")}  # fmt: skip
    store.write_table(out / "demos.parquet", pa.Table.from_pylist(rows, DEMO_SCHEMA), meta)
    store.write_table(
        out / "outcomes.parquet", pa.Table.from_pylist(outcomes, OUTCOME_SCHEMA), meta
    )
    overtakes = sum(o["outcome"] == "overtake" for o in outcomes)
    return DemosSummary(len(outcomes), overtakes, str(out))


def _demonstrate(config: Config, name: str) -> tuple[list[dict], list[dict]]:
    """(step rows, outcome rows) of one scenario's demonstrations."""
    scenario = find_scenario(config.run.scenarios_dir, name)
    R_std = np.sqrt(np.asarray(config.sensor.R_m2))
    rows, outcomes = [], []
    with Simulation(scenario, seed=config.run.seed) as sim:
        for demo, seed in enumerate(episode_seeds("train", config.demos.per_scenario)):
            rng = episode_rng(config.run.seed, scenario.name, seed)
            episode = expert.demonstrate(sim, rng)
            key = {"scenario": scenario.name, "demo": demo, "seed": seed}
            for step, (time_s, states) in enumerate(episode.steps):
                for v in states.values():
                    z_s, z_d = np.array([v.s, v.d]) + R_std * rng.standard_normal(2)
                    role = "expert" if v.role == "learner" else v.role
                    rows.append({
                        **key, **dataclasses.asdict(v), "step": step, "time_s": time_s,
                        "vehicle": v.id, "role": role, "z_s": z_s, "z_d": z_d,
                    })  # fmt: skip
            outcomes.append({**key, "outcome": episode.outcome, "steps": len(episode.steps),
                             "duration_s": episode.duration_s})  # fmt: skip
    return rows, outcomes
