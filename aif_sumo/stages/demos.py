"""demos: expert demonstrations in SUMO → demos.parquet (per vehicle per step) and
outcomes.parquet (per demonstration)."""

from __future__ import annotations

import dataclasses
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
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

    def lines(self) -> list[str]:
        return [f"demos: the expert overtook in {self.overtake_share:.1%} of {self.demos} "
                f"demonstrations; written to {self.path}"]  # fmt: skip


def run(config: Config, executor: Executor = IN_PROCESS) -> DemosSummary:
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
            _demonstrate, [(config, s.name, str(parts), meta) for s in scenarios],
            done=lambda _: bar.update(n),
        )  # fmt: skip
    done = [_part(parts, s.name, demo) for s in scenarios for demo in range(n)]
    outcomes = pq.read_table(done, columns=["outcome"]).column(0).to_pylist()
    share, required = outcomes.count("overtake") / len(outcomes), config.demos.min_overtake_share
    if share < required:
        raise InputError(
            f"{config.path}: the expert overtook in {share:.1%} of {len(outcomes)} "
            f"demonstrations, fewer than [demos] min_overtake_share = {required:.0%}; check "
            "the scenarios' aif.start ranges"
        )
    store.gather([p.with_suffix(".steps.parquet") for p in done], out / "demos.parquet",
                 DEMO_SCHEMA, meta)  # fmt: skip
    store.gather(done, out / "outcomes.parquet", OUTCOME_SCHEMA, meta)
    shutil.rmtree(parts)
    return DemosSummary(len(outcomes), outcomes.count("overtake"), str(out))


def _part(parts: Path, scenario: str, demo: int) -> Path:
    """A finished demonstration's outcome row; its step rows are beside it (`.steps`)."""
    return parts / f"{scenario}-{demo:05d}.parquet"


def _demonstrate(config: Config, name: str, parts: str, meta: dict) -> None:
    """Write one scenario's demonstrations, but for those already on disk."""
    scenario = find_scenario(config.run.scenarios_dir, name)
    R_std = np.sqrt(np.asarray(config.sensor.R_m2))
    with Simulation(scenario, seed=config.run.seed) as sim:
        for demo, seed in enumerate(episode_seeds("train", config.demos.per_scenario)):
            part = _part(Path(parts), name, demo)
            if part.is_file():
                continue
            rng = episode_rng(config.run.seed, scenario.name, seed)
            episode = expert.demonstrate(sim, rng)
            key = {"scenario": scenario.name, "demo": demo, "seed": seed}
            rows = []
            for step, (time_s, states) in enumerate(episode.steps):
                for v in states.values():
                    z_s, z_d = np.array([v.s, v.d]) + R_std * rng.standard_normal(2)
                    role = "expert" if v.role == "learner" else v.role
                    rows.append({
                        **key, **dataclasses.asdict(v), "step": step, "time_s": time_s,
                        "vehicle": v.id, "role": role, "z_s": z_s, "z_d": z_d,
                    })  # fmt: skip
            outcome = {**key, "outcome": episode.outcome, "steps": len(episode.steps),
                       "duration_s": episode.duration_s}  # fmt: skip
            steps = pa.Table.from_pylist(rows, DEMO_SCHEMA)
            store.write_table(part.with_suffix(".steps.parquet"), steps, meta, durable=False)
            # the outcome last: it marks the demonstration as done
            store.write_table(part, pa.Table.from_pylist([outcome], OUTCOME_SCHEMA), meta,
                              durable=False)  # fmt: skip
            interrupts.check()
