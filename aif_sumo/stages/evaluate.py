"""eval: every method on every scenario's test seeds, learning frozen → eval/episodes.parquet
(one row per episode) and eval/summary.parquet (per method and scenario: the share of each
outcome with its 95% Wilson interval).

Every method meets the same test episodes: the start of test seed k in a scenario is drawn
from the run seed, the scenario and k alone. Each finished episode is written at once
(`eval/.parts/`); a stage that is stopped and run again only runs the episodes missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from aif_sumo import store
from aif_sumo.agents import sumo_driver
from aif_sumo.agents.afp import AFPAgent, AFPModel
from aif_sumo.config import Config
from aif_sumo.rollout import Episode, run_episode
from aif_sumo.scenario import Scenario, find_scenario
from aif_sumo.seeds import derive_rng, episode_rng, episode_seeds
from aif_sumo.sim import Simulation, collision
from aif_sumo.stages import baselines, online
from aif_sumo.stats import wilson

OUTCOMES = ("overtake", "collision", "off_road", "timeout")
EPISODE_SCHEMA = pa.schema([
    ("method", pa.string()), ("scenario", pa.string()), ("seed", pa.int64()),
    ("outcome", pa.string()), ("steps", pa.int64()), ("time_to_overtake_s", pa.float64()),
    ("min_gap_m", pa.float64()), ("actions", pa.int64()), ("collision_type", pa.string()),
])  # fmt: skip


@dataclass(frozen=True)
class EvalSummary:
    episodes: int
    summary: pa.Table
    path: str


def run(config: Config) -> EvalSummary:
    out = config.run_dir / "eval"
    e = config.eval
    scenarios = [find_scenario(config.run.scenarios_dir, s) for s in e.scenarios]
    drivers = {m: _drivers(config, m, scenarios) for m in e.methods}  # fails early if missing
    parts = out / ".parts"
    parts.mkdir(parents=True, exist_ok=True)
    meta = {"stage": "eval", "seed": config.run.seed, "config": config.path,
            "config_hash": config.section_hash("run", "eval")}  # fmt: skip
    seeds = episode_seeds("test", e.episodes)
    with tqdm(total=len(e.methods) * len(scenarios) * len(seeds), desc="eval", unit="ep") as bar:
        for method in e.methods:
            for scenario in scenarios:
                todo = [s for s in seeds if not _part(parts, method, scenario, s).is_file()]
                bar.update(len(seeds) - len(todo))
                if not todo:
                    continue
                agent = drivers[method].get(len(scenario.objects))
                with Simulation(scenario, seed=config.run.seed) as sim:
                    for seed in todo:
                        row = _episode(config, sim, method, agent, seed)
                        table = pa.Table.from_pylist([row], EPISODE_SCHEMA)
                        store.write_table(_part(parts, method, scenario, seed), table, meta)
                        bar.update()
    wanted = [_part(parts, m, s, k) for m in e.methods for s in scenarios for k in seeds]
    episodes = pq.read_table(wanted, schema=EPISODE_SCHEMA)
    summary = summarise(episodes)
    store.write_table(out / "episodes.parquet", episodes, meta)
    store.write_table(out / "summary.parquet", summary, meta)
    return EvalSummary(episodes.num_rows, summary, str(out))


def _part(parts, method: str, scenario: Scenario, seed: int):
    return parts / f"{method}-{scenario.name}-{seed:07d}.parquet"


def _drivers(config: Config, method: str, scenarios: list[Scenario]) -> dict:
    """The frozen agent of `method` per object count (none for SUMO's driver)."""
    if method == "sumo":
        return {}
    counts = {len(s.objects) for s in scenarios}
    if method == "afp":
        params = online.agent_params(config)
        path = config.run_dir / "online"
        return {
            n: AFPAgent(AFPModel.load(path / f"afp_{online.DIFFICULTY[n]}.json"), params, True)
            for n in counts
        }
    return {n: baselines.load_agent(config, method, n) for n in counts}


def _episode(config: Config, sim: Simulation, method: str, agent, seed: int) -> dict:
    scenario = sim.scenario
    rng = episode_rng(config.run.seed, scenario.name, seed)
    if agent is None:
        result, actions = sumo_driver.drive(sim, rng), None
    else:
        start = scenario.sample_start(rng)
        agent_rng = derive_rng(config.run.seed, "eval", method, scenario.name, seed)
        agent.begin(scenario.learner.id, [o.id for o in scenario.objects], agent_rng)
        result = run_episode(sim, start, driver=agent.act)
        actions = len(result.steps) - 1  # the agent decides on every step but the last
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
    df = episodes.select(["method", "scenario", "outcome"]).to_pandas()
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
