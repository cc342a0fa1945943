"""Faults in the middle of a stage: a worker killed, a stage interrupted; every finished
episode is kept and, once the stage has run again, appears exactly once."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

from ..conftest import ROOT, SCENARIOS
from .test_pipeline import pipeline  # noqa: F401  (the fixture)


def _workers(pid: int) -> list[int]:
    """The pool's worker processes under `pid` (not multiprocessing's resource tracker)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return [
        int(c) for c in children
        if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()
    ]  # fmt: skip


def _config_file(tmp_path, results) -> Path:
    text = (ROOT / "pipelines" / "smoke.toml").read_text().replace(
        "[run]\n", f"[run]\nresults_dir = '{results}'\nscenarios_dir = '{SCENARIOS}'\n", 1
    )
    path = tmp_path / "smoke.toml"
    path.write_text(text)
    return path


def test_a_worker_killed_mid_eval_has_its_episodes_rerun(pipeline, tmp_path):  # noqa: F811
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    out = results / pipeline.run.name / "eval"
    expected = pq.read_table(out / "episodes.parquet")
    for f in ("episodes.parquet", "summary.parquet"):
        (out / f).unlink()
    config = _config_file(tmp_path, results)
    cmd = [sys.executable, "-m", "aif_sumo.cli", "eval", "--config", str(config), "--workers", "2"]
    run = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and run.poll() is None:
        parts = list(out.glob(".parts-*/*.parquet"))
        workers = _workers(run.pid)
        if parts and workers:  # mid-eval: some episodes written, workers busy
            killed = workers[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.05)
    stdout, stderr = run.communicate(timeout=300)
    assert killed is not None, "the eval finished before a worker could be killed"
    assert run.returncode == 0, stderr
    assert "a worker process died; rerunning" in stderr
    after = pq.read_table(out / "episodes.parquet")
    assert after.equals(expected)  # every episode exactly once, the same rows
