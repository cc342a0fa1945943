"""eval: every method, each of its training runs, on every scenario's test seeds, learning
frozen → eval/episodes.parquet (one row per episode, with its safety and comfort metrics),
eval/seeds.parquet (per method, training run and scenario: the share of each outcome),
eval/summary.parquet (per method and scenario: the mean over its runs with a 95% bootstrap
interval over them, or the Wilson interval for a method not trained) and
eval/differences.parquet (AFP against each trained method, with the interval of the
difference).

Every method meets the same test episodes: the start of test seed k in a scenario is drawn
from the run seed, the scenario and k alone. Each finished episode is written at once, to its
chunk's journal in `eval/.parts-<inputs>/`; a stage that is stopped and run again only runs
the episodes missing.
"""

from __future__ import annotations

import functools
import itertools
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from aif_sumo import interrupts, methods, metrics, store
from aif_sumo.config import Config
from aif_sumo.errors import WorkerError
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.rollout import OUTCOMES, Episode
from aif_sumo.scenario import Scenario, find_scenario, opposite_edges, read_net
from aif_sumo.seeds import derive_rng
from aif_sumo.sim import Simulation, collision
from aif_sumo.stages import STAGES
from aif_sumo.stats import bootstrap_difference, bootstrap_mean, wilson

STAGE = STAGES["eval"]
SUMMARY_KEYS = ["method", "training_seed", "scenario", "outcome"]
KEY = ["method", "training_seed", "scenario", "seed"]  # the columns that name an episode
# the measures as float32: its 7 significant digits are more than the report prints and the
# statistics over episodes need, at half float64's bytes in the committed file
_F32 = pa.float32()
EPISODE_SCHEMA = pa.schema(
    [
        # training_seed: which training run of the method played (null: a method not trained)
        ("method", pa.string()),
        ("training_seed", pa.int64()),
        ("scenario", pa.string()),
        ("seed", pa.int64()),
        ("outcome", pa.string()),
        ("broken_margin", pa.string()),
        ("steps", pa.int64()),
        ("time_to_overtake_s", _F32),
        ("min_gap_m", _F32),
        ("actions", pa.int64()),
        ("collision_type", pa.string()),
        ("error", pa.string()),
        # safety and comfort (aif_sumo.metrics; null: no value, e.g. never alongside an object)
        ("min_lateral_clearance_m", _F32),
        ("min_gap_in_line_m", _F32),
        ("min_ttc_s", _F32),
        ("max_abs_lateral_accel_mps2", _F32),
        ("max_abs_jerk_mps3", _F32),
        ("lane_changes", pa.int64()),
        ("ends_in_lane", pa.bool_()),
        # on a two-way road (null on a one-way one)
        ("time_in_opposite_s", _F32),
        ("aborts", pa.int64()),
        ("min_oncoming_gap_s", _F32),
        ("ttc_conflicts", pa.int64()),
    ]
)


@dataclass(frozen=True)
class EvalSummary:
    episodes: int
    summary: pa.Table  # summary.parquet: per method and scenario, over its training seeds
    path: str

    def lines(self) -> list[str]:
        return [
            f"eval: {r['method']:>13} {r['scenario']:<12} {r['overtake_pct']:6.2f}% overtakes "
            f"[{r['overtake_lo']:.1f}, {r['overtake_hi']:.1f}] of {r['episodes']}"
            for r in self.summary.to_pylist()
        ] + [f"eval: {self.episodes} episodes written to {self.path}"]


def run(
    config: Config, executor: Executor = IN_PROCESS, stale: set[str] | None = None
) -> EvalSummary:
    """Play every method's frozen agent, of each of its training runs, on every scenario's
    test seeds (a task per method, run and scenario), then summarise over the runs. With
    `stale` (the tasks out of date), the episodes written before by a task whose key is
    unchanged are kept and only the missing ones run; None: every episode runs."""
    out = config.run_dir / "eval"
    fingerprint = STAGE.fingerprint(config)
    planned = STAGE.tasks(config)
    for t in planned:  # a missing or foreign model fails here, before any folder is made
        m, k, n = t.params["method"], t.params["k"], t.params["n_objects"]
        _frozen(config, m, k, n, fingerprint)  # loaded once: forked workers have it
    meta = STAGE.meta(config, fingerprint)
    parts = STAGE.work_folder(config, fingerprint)  # finished episodes of these inputs
    wanted = [(*_chunk(t), seed) for t in planned for seed in t.params["seeds"]]
    good = set() if stale is None else STAGE.unchanged(config)
    fresh = {_chunk(t) for t in planned if t.name in good}
    kept = (
        None
        if stale is None
        else store.read_kept(
            out / "episodes.parquet",
            lambda t: [w[:3] in fresh for w in zip(*(t[c].to_pylist() for c in KEY), strict=True)],
        )
    )
    done = store.journaled(parts, KEY) | _keys(kept)
    todo = [w for w in wanted if w not in done]
    chunks = []  # one task per CHUNK episodes of a method's run in a scenario
    for (method, k, name), group in itertools.groupby(todo, key=lambda w: w[:3]):
        left = [seed for *_, seed in group]
        for i in range(0, len(left), CHUNK):
            chunks.append((config, str(parts), method, k, name, left[i : i + CHUNK], meta))
    with tqdm(total=len(wanted), initial=len(wanted) - len(todo), desc="eval", unit="ep") as bar:
        executor.map(_run_chunk, chunks, done=bar.update)
    missing = len(set(wanted) - store.journaled(parts, KEY) - _keys(kept))
    if missing:  # every episode ends in a row, an error one too: a task lost some
        raise WorkerError(f"eval: {missing} of {len(wanted)} test episodes were not written")
    store.gather(parts, "*", out / "episodes.parquet", EPISODE_SCHEMA, meta, KEY, wanted, kept=kept)
    shutil.rmtree(parts)  # everything is in episodes.parquet now
    episodes = pq.read_table(out / "episodes.parquet", columns=SUMMARY_KEYS)
    per_seed = by_training_seed(episodes)
    rng = derive_rng(config.run.seed, "eval", "bootstrap")
    summary = summarise(per_seed, rng)
    store.write_table(out / "seeds.parquet", per_seed, meta)
    store.write_table(out / "summary.parquet", summary, meta)
    store.write_table(out / "differences.parquet", differences(per_seed, "afp", rng), meta)
    return EvalSummary(len(wanted), summary, str(out))


def _chunk(task) -> tuple:
    """(method, training run, scenario): what names a task's episodes, but for their seed."""
    return task.params["method"], task.params["k"], task.params["scenario"]


def _keys(table: pa.Table | None) -> set[tuple]:
    if table is None:
        return set()
    return set(zip(*(table[c].to_pylist() for c in KEY), strict=True))


CHUNK = 25  # episodes per task: one SUMO start per chunk, enough chunks to keep workers busy


def _run_chunk(
    config: Config, parts: str, method: str, k: int | None, scenario_name: str, seeds, meta
) -> int:
    """Run the test episodes `seeds` of training run `k` of one method in one scenario (in a
    worker) and journal each, but for those already journaled (a chunk run again after its
    worker died); returns how many it ran."""
    scenario = find_scenario(config.run.scenarios_dir, scenario_name)
    run = "-" if k is None else f"{k:03d}"
    task = f"{method}-{run}-{scenario_name}-{seeds[0]:07d}"  # named by its first episode
    done = store.journaled(parts, KEY, task)
    seeds = [s for s in seeds if (method, k, scenario_name, s) not in done]
    if not seeds:
        return 0
    agent = _frozen(config, method, k, len(scenario.objects), meta["inputs"])
    with (
        interrupts.deferred(),  # Ctrl-C ends the episode under way first
        Simulation(scenario, seed=config.run.seed) as sim,
        store.Journal(parts, task, EPISODE_SCHEMA) as journal,
    ):
        for seed in seeds:
            journal.append([_episode(config, sim, method, k, agent, seed)])
            interrupts.check()
    return len(seeds)


@functools.cache
def _frozen(config: Config, method: str, k: int | None, n_objects: int, inputs: str):
    """The frozen agent, loaded once per process for the same inputs (`inputs`: their hash)."""
    return methods.get(method).frozen(config, n_objects, k)


def _episode(config: Config, sim: Simulation, method: str, k: int | None, agent, seed: int) -> dict:
    scenario = sim.scenario
    result = methods.get(method).test_episode(config, sim, agent, seed)
    # the agent decides on every step but the last
    actions = None if agent is None else len(result.steps) - 1
    lanes = _lanes(scenario.net_file, scenario.route_edges[scenario.learner.route][:1])
    return {
        "method": method,
        "training_seed": k,
        "scenario": scenario.name,
        "seed": seed,
        "outcome": result.outcome,
        "broken_margin": result.broken_margin,
        "steps": len(result.steps),
        "time_to_overtake_s": result.duration_s if result.outcome == "overtake" else None,
        "min_gap_m": min_gap(result, scenario),
        "actions": actions,
        "collision_type": result.collisions[0].kind if result.collisions else None,
        "error": result.error,
        **metrics.episode_metrics(
            result, scenario.learner.id, lanes, tuple(o.id for o in scenario.to_pass)
        ),
    }


@functools.lru_cache(maxsize=16)
def _lanes(net_file: Path, edge: tuple[str]) -> int:
    """The number of lanes across the road at `edge` (one edge), the opposite direction's
    included (read once per scenario)."""
    net = read_net(net_file)
    back = opposite_edges(net, edge) or ()
    return sum(net.getEdge(e).getLaneNumber() for e in (*edge, *back))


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


def by_training_seed(episodes: pa.Table) -> pa.Table:
    """Per method, training run and scenario: episodes, and each outcome's %."""
    rows = []
    df = episodes.select(SUMMARY_KEYS).to_pandas()
    keys = ["method", "training_seed", "scenario"]
    for (method, k, scenario), group in df.groupby(keys, sort=False, dropna=False):
        row = {
            "method": method,
            "training_seed": None if pd.isna(k) else int(k),
            "scenario": scenario,
            "episodes": len(group),
        }
        for outcome in OUTCOMES:
            row[f"{outcome}_pct"] = 100 * float((group.outcome == outcome).mean())
        rows.append(row)
    return pa.Table.from_pylist(rows)


def summarise(per_seed: pa.Table, rng: np.random.Generator) -> pa.Table:
    """Per method and scenario, over its training runs: each outcome's mean % with its 95%
    interval, a bootstrap over the runs when there are several (`interval` "seeds"), the
    Wilson interval over its test episodes when there is one ("episodes")."""
    rows = []
    df = per_seed.to_pandas()
    for (method, scenario), group in df.groupby(["method", "scenario"], sort=False):
        n = int(group.episodes.sum())
        over_seeds = len(group) > 1
        row = {
            "method": method,
            "scenario": scenario,
            "training_seeds": len(group),
            "episodes": n,
            "interval": "seeds" if over_seeds else "episodes",
        }
        for outcome in OUTCOMES:
            pct = group[f"{outcome}_pct"].to_numpy()
            if over_seeds:
                lo, hi = bootstrap_mean(pct, rng)
            else:
                lo, hi = (100 * b for b in wilson(round(pct[0] * n / 100), n))
            row |= {f"{outcome}_pct": float(pct.mean()), f"{outcome}_lo": lo, f"{outcome}_hi": hi}
        rows.append(row)
    return pa.Table.from_pylist(rows)


def differences(per_seed: pa.Table, ours: str, rng: np.random.Generator) -> pa.Table:
    """Per scenario, `ours` against every other method with several training runs: the
    difference of their mean overtake % with its 95% bootstrap interval over both methods'
    runs; significant when the interval excludes 0."""
    df = per_seed.to_pandas()
    mine = df[df.method == ours]
    rows = []
    for (method, scenario), group in df[df.method != ours].groupby(
        ["method", "scenario"], sort=False
    ):
        a = mine[mine.scenario == scenario].overtake_pct.to_numpy()
        b = group.overtake_pct.to_numpy()
        if min(len(a), len(b)) < 2:
            continue
        lo, hi = bootstrap_difference(a, b, rng)
        rows.append(
            {
                "method": ours,
                "against": method,
                "scenario": scenario,
                "difference_pct": float(a.mean() - b.mean()),
                "lo": lo,
                "hi": hi,
                "significant": bool(lo > 0 or hi < 0),
            }
        )
    schema = pa.schema(
        [
            ("method", pa.string()),
            ("against", pa.string()),
            ("scenario", pa.string()),
            ("difference_pct", pa.float64()),
            ("lo", pa.float64()),
            ("hi", pa.float64()),
            ("significant", pa.bool_()),
        ]
    )
    return pa.Table.from_pylist(rows, schema)
