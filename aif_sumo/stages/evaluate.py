"""eval: every method on every scenario's test seeds, learning frozen → eval/episodes.parquet
(one row per episode) and eval/summary.parquet (per method and scenario: the share of each
outcome with its 95% Wilson interval).

Every method meets the same test episodes: the start of test seed k in a scenario is drawn
from the run seed, the scenario and k alone. Each finished episode is written at once
(`eval/.parts-<inputs>/`); a stage that is stopped and run again only runs the episodes missing.
"""

from __future__ import annotations

import functools
import itertools
import shutil
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from aif_sumo import interrupts, methods, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.rollout import OUTCOMES, Episode
from aif_sumo.scenario import Scenario, find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Simulation, collision
from aif_sumo.stages import STAGES
from aif_sumo.stats import wilson

STAGE = STAGES["eval"]
SUMMARY_KEYS = ["method", "scenario", "outcome"]
EPISODE_SCHEMA = pa.schema([
    ("method", pa.string()), ("scenario", pa.string()), ("seed", pa.int64()),
    ("outcome", pa.string()), ("steps", pa.int64()), ("time_to_overtake_s", pa.float64()),
    ("min_gap_m", pa.float64()), ("actions", pa.int64()), ("collision_type", pa.string()),
    ("error", pa.string()),
])  # fmt: skip


@dataclass(frozen=True)
class EvalSummary:
    episodes: int
    summary: pa.Table
    path: str

    def lines(self) -> list[str]:
        return [
            f"eval: {r['method']:>13} {r['scenario']:<12} {r['overtake_pct']:6.2f}% overtakes "
            f"[{r['overtake_lo']:.1f}, {r['overtake_hi']:.1f}] of {r['episodes']}"
            for r in self.summary.to_pylist()
        ] + [f"eval: {self.episodes} episodes written to {self.path}"]


def run(config: Config, executor: Executor = IN_PROCESS) -> EvalSummary:
    out = config.run_dir / "eval"
    e = config.eval
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in e.scenarios]
    for name in e.methods:  # a missing or foreign model fails here, before any folder is made
        method = methods.get(name, f"{config.path}: [eval] methods")
        for n in sorted({len(s.objects) for s in scenarios}):
            method.frozen(config, n)
    fingerprint = STAGE.fingerprint(config)
    meta = STAGE.meta(config, fingerprint)
    parts = STAGE.work_folder(config, fingerprint)  # finished episodes of these inputs
    seeds = episode_seeds("test", e.episodes)
    wanted = [(m, s.name, k) for m in e.methods for s in scenarios for k in seeds]
    todo = [w for w in wanted if not _part(parts, *w).is_file()]
    chunks = []  # one task per CHUNK episodes of a method in a scenario
    for (method, name), group in itertools.groupby(todo, key=lambda w: w[:2]):
        left = [k for *_, k in group]
        for i in range(0, len(left), CHUNK):
            chunks.append((config, str(parts), method, name, left[i : i + CHUNK], meta))
    with tqdm(total=len(wanted), initial=len(wanted) - len(todo), desc="eval", unit="ep") as bar:
        executor.map(_run_chunk, chunks, done=bar.update)
    store.gather([_part(parts, *w) for w in wanted], out / "episodes.parquet", EPISODE_SCHEMA, meta)
    shutil.rmtree(parts)  # everything is in episodes.parquet now
    summary = summarise(pq.read_table(out / "episodes.parquet", columns=SUMMARY_KEYS))
    store.write_table(out / "summary.parquet", summary, meta)
    return EvalSummary(len(wanted), summary, str(out))


CHUNK = 25  # episodes per task: one SUMO start per chunk, enough chunks to keep workers busy


def _part(parts, method: str, scenario: str, seed: int) -> Path:
    return Path(parts) / f"{method}-{scenario}-{seed:07d}.parquet"


def _run_chunk(config: Config, parts: str, method: str, scenario_name: str, seeds, meta) -> int:
    """Run and write the test episodes `seeds` of one method in one scenario (in a worker),
    but for those already on disk (a chunk run again after its worker died); returns how
    many it ran."""
    scenario = find_scenario(config.run.scenarios_dir, scenario_name)
    seeds = [k for k in seeds if not _part(parts, method, scenario_name, k).is_file()]
    if not seeds:
        return 0
    agent = _frozen(config, method, len(scenario.objects), meta["inputs"])
    with Simulation(scenario, seed=config.run.seed) as sim:
        for seed in seeds:
            row = _episode(config, sim, method, agent, seed)
            table = pa.Table.from_pylist([row], EPISODE_SCHEMA)
            store.write_table(_part(parts, method, scenario_name, seed), table, meta, durable=False)
            interrupts.check()
    return len(seeds)


@functools.lru_cache(maxsize=8)
def _frozen(config: Config, method: str, n_objects: int, inputs: str):
    """The frozen agent, loaded once per worker for the same inputs (`inputs`: their hash)."""
    return methods.get(method).frozen(config, n_objects)


def _episode(config: Config, sim: Simulation, method: str, agent, seed: int) -> dict:
    scenario = sim.scenario
    result = methods.get(method).test_episode(config, sim, agent, seed)
    # the agent decides on every step but the last
    actions = None if agent is None else len(result.steps) - 1
    return {
        "method": method,
        "scenario": scenario.name,
        "seed": seed,
        "outcome": result.outcome,
        "steps": len(result.steps),
        "time_to_overtake_s": result.duration_s if result.outcome == "overtake" else None,
        "min_gap_m": min_gap(result, scenario),
        "actions": actions,
        "collision_type": result.collisions[0].kind if result.collisions else None,
        "error": result.error,
    }


def min_gap(result: Episode, scenario: Scenario) -> float:
    """The closest the learner's footprint came to any object's over the episode [m]."""
    me_id = scenario.learner.id
    gaps = [
        collision.clearance(
            me.s - o.s, me.d - o.d, (me.length + o.length) / 2, (me.width + o.width) / 2
        )
        for _, states in result.steps
        if (me := states.get(me_id)) is not None
        for vid, o in states.items()
        if vid != me_id
    ]
    return min(gaps) if gaps else float("nan")


def summarise(episodes: pa.Table) -> pa.Table:
    """Per method and scenario: episodes, and for each outcome its % and 95% Wilson interval."""
    rows = []
    df = episodes.select(SUMMARY_KEYS).to_pandas()
    for (method, scenario), group in df.groupby(["method", "scenario"], sort=False):
        n = len(group)
        row = {"method": method, "scenario": scenario, "episodes": n}
        for outcome in OUTCOMES:
            k = int((group.outcome == outcome).sum())
            lo, hi = wilson(k, n)
            row |= {f"{outcome}_pct": 100 * k / n, f"{outcome}_lo": 100 * lo,
                    f"{outcome}_hi": 100 * hi}  # fmt: skip
        rows.append(row)
    return pa.Table.from_pylist(rows)
