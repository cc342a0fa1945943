"""Stages at scale, as a user waits for them: whole `aif-sumo` processes, start-up included.

- eval with 1 and with N workers, and training (`aif-sumo online`, one task per training run
  and object count) with 1 and with N, run in turn (1, N, 1, N, …: `paired`);
- eval on a two-node Ray cluster against N local workers;
- eval's peak memory at 1,000 and at 10,000 episodes;
- whether a stage leaves any process behind when it exits.

Each run is a fresh process on a copy of the learned models it reads, in a new session, so
its peak RSS and what it leaves behind are its own."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.paired import Spread, paired

ROOT = Path(__file__).resolve().parent.parent


def _stage(
    stage: str, config_toml: str, copy: dict[Path, str], workers: int, *options: str
) -> dict[str, float]:
    """Run `aif-sumo <stage> [options]` once on a temporary results folder holding `copy`
    (source -> name under the run folder): its wall seconds, the CPU seconds of its
    processes, the peak RSS [MiB] of the largest of them, and how many processes of its
    session outlived it."""
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        for source, name in copy.items():
            shutil.copytree(source, results / "bench" / name)
        config = Path(tmp) / "bench.toml"
        config.write_text(f'[run]\nname = "bench"\nresults_dir = "{results}"\n' + config_toml)
        cli = [
            sys.executable,
            "-m",
            "aif_sumo.cli",
            stage,
            "--config",
            str(config),
            "--workers",
            str(workers),
            *options,
        ]
        # a fresh parent per run, so that the usage of its children is this run's alone
        out = subprocess.run(
            [sys.executable, "-c", _MEASURE, *cli],
            check=True,
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
    seconds, cpu_s, peak_kib, left = out.stdout.split()
    return {
        "seconds": float(seconds),
        "cpu_s": float(cpu_s),
        "peak_mib": float(peak_kib) / 1024,
        "left_behind": int(left),
    }


_MEASURE = """
import resource, subprocess, sys, time
from bench import procs
start = time.perf_counter()
run = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                       start_new_session=True)
_, err = run.communicate()
seconds = time.perf_counter() - start
if run.returncode:
    sys.exit(err.decode()[-2000:])
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss, len(procs.session(run.pid)))
"""


def _models(run_dir: Path) -> dict[Path, str]:
    return {run_dir / s: s for s in ("online", "baselines") if (run_dir / s).is_dir()}


def _eval_toml(per_family: int) -> str:
    """eval of training run 0's AFP agent on `per_family` test paths of each of the six
    families: what eval does for each run of each learner."""
    return f'training_seeds = 1\n[eval]\nmethods = ["afp"]\nepisodes = {per_family}\n'


def eval_workers(run_dir: Path, per_family: int = 500, pairs: int = 4) -> dict:
    """That eval, whole processes with 1 and with N workers in turn: episodes/s, its ratio,
    CPU time; and the start-up every eval process pays (one test path per family, 1
    worker: Python, the imports, loading the models, gathering)."""
    n = os.cpu_count() or 1
    toml, models = _eval_toml(per_family), _models(run_dir)
    out = _workers("eval", toml, models, 6 * per_family, n, pairs)
    start_up = [_stage("eval", _eval_toml(1), models, 1)["seconds"] for _ in range(3)]
    return {**out, "start_up_s": Spread.of(start_up).as_dict()}


def cluster(run_dir: Path, per_family: int = 500, pairs: int = 2) -> dict:
    """The same eval on a two-node Ray cluster on this machine (one CPU a node,
    `bench.cluster`) and on a local pool of 2 workers, in turn: episodes/s of each."""
    from bench.cluster import LocalCluster

    toml, models, episodes = _eval_toml(per_family), _models(run_dir), 6 * per_family
    with LocalCluster() as c:

        def rate(*options: str):
            return lambda: episodes / _stage("eval", toml, models, 2, *options)["seconds"]

        p = paired(rate(), rate("--executor", "ray", "--address", c.address), pairs)
    return {
        "episodes": episodes,
        "nodes": 2,
        "cpus_per_node": 1,
        "pairs": pairs,
        "local_2_workers": p.a.as_dict(),
        "cluster": p.b.as_dict(),
        "cluster_over_local": p.ratio.as_dict(),
    }


def training_workers(episodes_per_task: int = 300, pairs: int = 3) -> dict:
    """`aif-sumo online` from scratch (demos and offline copied in, made once, untimed) with 2
    training runs: 4 tasks (2 runs x 2 object counts) of `episodes_per_task` episodes each,
    whole processes with 1 and with N workers in turn."""
    n = os.cpu_count() or 1
    toml = (
        f"training_seeds = 2\n[demos]\nper_scenario = 10\n[protocol]\n"
        f"start_positions = {episodes_per_task // 5}\nattempts = 10\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        config = Path(tmp) / "bench.toml"
        config.write_text(f'[run]\nname = "bench"\nresults_dir = "{results}"\n' + toml)
        for stage in ("demos", "offline"):
            subprocess.run(
                [sys.executable, "-m", "aif_sumo.cli", stage, "--config", str(config)],
                cwd=ROOT,
                check=True,
                stdout=subprocess.DEVNULL,
            )
        copy = {results / "bench" / s: s for s in ("demos", "offline")}
        # each run's start positions cycle over the 6 scenarios, half of them with 2 objects
        return _workers("online", toml, copy, 4 * episodes_per_task, n, pairs)


def _workers(stage: str, toml: str, copy: dict, episodes: int, n: int, pairs: int) -> dict:
    runs: dict[int, list[dict]] = {1: [], n: []}

    def rate(workers: int):
        def run() -> float:
            runs[workers].append(_stage(stage, toml, copy, workers))
            return episodes / runs[workers][-1]["seconds"]

        return run

    p = paired(rate(1), rate(n), pairs)
    cpu = [b["cpu_s"] / a["cpu_s"] for a, b in zip(runs[1], runs[n], strict=True)]
    return {
        "stage": stage,
        "workers": n,
        "episodes": episodes,
        **p.as_dict(),
        "cpu_n_over_1": {"median": sorted(cpu)[len(cpu) // 2], "min": min(cpu), "max": max(cpu)},
        "left_behind": max(r["left_behind"] for r in runs[1] + runs[n]),
    }


def memory(run_dir: Path, small: int = 1_000, large: int = 10_000) -> dict[str, float]:
    """Peak memory of eval at `small` and `large` episodes (SUMO's driver: the fastest
    method, so the large run stays short)."""
    n = os.cpu_count() or 1

    def peak(episodes: int) -> float:
        toml = f'[eval]\nmethods = ["sumo"]\nscenarios = ["single_left"]\nepisodes = {episodes}\n'
        return _stage("eval", toml, {}, n)["peak_mib"]

    small_mib, large_mib = peak(small), peak(large)
    return {
        f"peak_mib_{small}": small_mib,
        f"peak_mib_{large}": large_mib,
        "ratio": large_mib / small_mib,
    }
