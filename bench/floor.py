"""The SUMO floor of the protocol: what `make run` would cost if SUMO's own stepping and
resetting were all there was.

The protocol's SUMO steps and episode resets are read off the rows it wrote (every episode
row holds its step count; each episode starts with one loadState), stage by stage; the
floor is steps × the bare loop's step time plus resets × loadState's time, over the
workers. `make bench` measures both times in the same run and sets the last `make run`'s
wall times (`timings.json`) against it.
"""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq

RESULTS = Path("results")
# the Parquet files with one row per episode that each stage of `make run` played in SUMO
# (IRL's watching SUMO's driver, a few hundred episodes, is left out)
EPISODES = {
    ("paper", "demos"): ["demos/outcomes.parquet"],
    ("paper", "online"): ["online/episodes.parquet"],
    ("paper", "baselines"): ["baselines/*/episodes.parquet"],
    ("paper", "eval"): ["eval/episodes.parquet"],
    ("generalize", "eval"): ["eval/episodes.parquet"],
}


def protocol_work(results: Path = RESULTS) -> dict[str, dict[str, int]]:
    """Per run and stage: its SUMO steps and episodes (resets)."""
    work = {}
    for (run, stage), patterns in EPISODES.items():
        steps = episodes = 0
        for path in sorted(p for pattern in patterns for p in (results / run).glob(pattern)):
            column = pq.read_table(path, columns=["steps"]).column("steps")
            steps += int(pc.sum(column).as_py() or 0)
            episodes += len(column)
        work[f"{run}/{stage}"] = {"steps": steps, "episodes": episodes}
    return work


def wall_times(results: Path = RESULTS) -> dict[str, dict]:
    """Each stage's wall time and workers at the last `make run`, per run."""
    out = {}
    for run in sorted({run for run, _ in EPISODES}):
        path = results / run / "timings.json"
        if path.is_file():
            for stage, t in json.loads(path.read_text()).items():
                out[f"{run}/{stage}"] = t
    return out


def floor(bare_steps_per_s: float, load_state_ms: float, results: Path = RESULTS) -> dict:
    """The protocol's SUMO floor against its last wall time, stage by stage and in all."""
    work, walls = protocol_work(results), wall_times(results)
    stages = {}
    for name, w in work.items():
        workers = walls.get(name, {}).get("workers", 1)
        seconds = (w["steps"] / bare_steps_per_s + w["episodes"] * load_state_ms / 1e3) / workers
        stages[name] = {
            **w,
            "workers": workers,
            "floor_s": seconds,
            "wall_s": walls.get(name, {}).get("seconds"),
        }
    floor_s = sum(s["floor_s"] for s in stages.values())
    wall_s = sum(t["seconds"] for t in walls.values())
    return {
        "bare_steps_per_s": bare_steps_per_s,
        "load_state_ms": load_state_ms,
        "steps": sum(s["steps"] for s in stages.values()),
        "episodes": sum(s["episodes"] for s in stages.values()),
        "floor_s": floor_s,
        "wall_s": wall_s,
        "wall_over_floor": wall_s / floor_s,
        "stages": stages,
    }
