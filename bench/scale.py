"""Eval at scale: episodes/s with 1 and with N workers, and peak memory against the number of
episodes. Each run is a fresh `aif-sumo eval` process on a copy of the learned models, so its
peak RSS is its own."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _eval(run_dir: Path, methods: list[str], episodes: int, workers: int) -> tuple[float, float]:
    """(seconds, peak RSS of the stage's processes [MiB]) of one eval run."""
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        for stage in ("online", "baselines"):
            if (run_dir / stage).is_dir():
                shutil.copytree(run_dir / stage, results / run_dir.name / stage)
        config = Path(tmp) / "bench.toml"
        methods_toml = ", ".join(f'"{m}"' for m in methods)
        config.write_text(
            f'[run]\nname = "{run_dir.name}"\nresults_dir = "{results}"\n'
            f'[eval]\nmethods = [{methods_toml}]\nscenarios = ["single_left"]\n'
            f"episodes = {episodes}\n"
        )
        cli = [sys.executable, "-m", "aif_sumo.cli", "eval", "--config", str(config),
               "--workers", str(workers)]  # fmt: skip
        start = time.perf_counter()
        # a fresh parent per run, so the largest RSS among its children is this run's alone
        out = subprocess.run(
            [sys.executable, "-c", _MEASURE, *cli], check=True, capture_output=True, cwd=ROOT,
            text=True,
        )  # fmt: skip
        seconds = time.perf_counter() - start
    return seconds, float(out.stdout.split()[-1]) / 1024


_MEASURE = """
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def workers(run_dir: Path, small: int = 100, large: int = 700) -> dict[str, float]:
    """(d) eval episodes/s of the AFP agent with 1 and with N workers: the slope between a
    run of `small` and one of `large` episodes, so that starting the processes (importing
    numpy, scipy, pyarrow, libsumo, numba per worker) is counted once, apart."""
    n = os.cpu_count() or 1
    out = {"workers": n}
    for label, count in (("one_worker", 1), ("n_workers", n)):
        t_small, _ = _eval(run_dir, ["afp"], small, count)
        t_large, _ = _eval(run_dir, ["afp"], large, count)
        rate = (large - small) / (t_large - t_small)
        out[f"{label}_episodes_per_s"] = rate
        out[f"{label}_startup_s"] = t_small - small / rate
    out["speedup"] = out["n_workers_episodes_per_s"] / out["one_worker_episodes_per_s"]
    return out


def memory(run_dir: Path, small: int = 1_000, large: int = 10_000) -> dict[str, float]:
    """(f) peak memory of eval at `small` and `large` episodes (SUMO's driver: the fastest
    method, so the large run stays short)."""
    n = os.cpu_count() or 1
    _, small_mib = _eval(run_dir, ["sumo"], small, n)
    _, large_mib = _eval(run_dir, ["sumo"], large, n)
    return {f"peak_mib_{small}": small_mib, f"peak_mib_{large}": large_mib,
            "ratio": large_mib / small_mib}  # fmt: skip
