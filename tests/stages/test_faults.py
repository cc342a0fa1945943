"""Faults in the middle of a stage: a worker killed, a stage interrupted; every finished
episode is kept and, once the stage has run again, appears exactly once."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aif_sumo import expert, store, training
from aif_sumo.cli import main
from aif_sumo.stages import online
from bench import procs

from ..conftest import ROOT, smoke_config_file


def _workers(pid: int) -> list[int]:
    """The pool's worker processes under `pid`: forked (the parent's command line) or
    spawned (not multiprocessing's resource tracker)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    parent = Path(f"/proc/{pid}/cmdline").read_bytes()
    return [
        int(c)
        for c in children
        if (cmd := Path(f"/proc/{c}/cmdline").read_bytes()) == parent or b"spawn_main" in cmd
    ]


def test_a_stage_with_two_workers_leaves_no_process_behind(pipeline, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    (results / pipeline.run.name / "eval" / "episodes.parquet").unlink()
    config = smoke_config_file(tmp_path, results)
    cmd = [sys.executable, "-m", "aif_sumo.cli", "eval", "--config", str(config), "--workers", "2"]
    run = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    _, stderr = run.communicate(timeout=300)
    assert run.returncode == 0, stderr
    # the stage's own session: its workers, trackers and SUMOs would still be in it
    assert procs.session(run.pid) == []


def test_a_worker_killed_mid_eval_has_its_episodes_rerun(pipeline, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    out = results / pipeline.run.name / "eval"
    expected = pq.read_table(out / "episodes.parquet")
    for f in ("episodes.parquet", "summary.parquet"):
        (out / f).unlink()
    config = smoke_config_file(tmp_path, results)
    cmd = [sys.executable, "-m", "aif_sumo.cli", "eval", "--config", str(config), "--workers", "2"]
    run = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and run.poll() is None:
        parts = list(out.glob(".parts-*/*.arrows"))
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


def _interrupt_after(monkeypatch, module, name, n):
    """Ctrl-C (a real SIGINT to this process) during the `n`-th call of `module.name`."""
    real, calls = getattr(module, name), []

    def interrupting(*args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, interrupting)
    return calls


# (stage, its outputs, where its episodes run, how many are left after Ctrl-C in the 5th:
# each finishes it and resumes after it). The smoke run trains each learner twice
# (training_seeds = 2) on 24 episodes. Ctrl-C only raises a flag, read between episodes: a
# KeyboardInterrupt raised wherever the main thread happened to be (a finalizer, say) could
# be swallowed, and the stage would run to its end.
INTERRUPTED = [
    ("online", ["episodes.parquet", "steps.parquet"], (training, "run_episode"), 2 * 24 - 5),
    (
        "baselines",
        [
            "qlearning/episodes.parquet",
            "irl/episodes.parquet",
            "self_learning/episodes.parquet",
            "qlearning_masked/episodes.parquet",
        ],
        (training, "run_episode"),
        2 * 96 - 5,
    ),
    ("demos", ["demos.parquet", "outcomes.parquet"], (expert, "run_episode"), 10 - 5),
]


@pytest.mark.parametrize(
    "stage, outputs, patch, left", INTERRUPTED, ids=[r[0] for r in INTERRUPTED]
)
def test_an_interrupted_stage_run_again_finishes_with_every_episode_once(
    pipeline,
    tmp_path,
    monkeypatch,
    stage,
    outputs,
    patch,
    left,
):
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    out = results / pipeline.run.name / stage
    expected = {f: pq.read_table(out / f) for f in outputs}
    for f in outputs:
        (out / f).unlink()
    config = str(smoke_config_file(tmp_path, results))
    with monkeypatch.context() as m:
        calls = _interrupt_after(m, *patch, 5)
        assert main([stage, "--config", config, "--workers", "1"]) == 130
    assert len(calls) == 5  # it stopped after the episode under way
    assert not any((out / f).exists() for f in outputs)
    assert list(out.rglob(".parts-*/*.arrows"))  # the finished episodes are kept
    with monkeypatch.context() as m:
        calls = _interrupt_after(m, *patch, 0)  # counting only
        assert main([stage, "--config", config, "--workers", "1"]) == 0
    assert len(calls) == left  # only what was missing
    for f in outputs:  # every episode exactly once, the rows of an uninterrupted run
        assert pq.read_table(out / f).equals(expected[f]), f
    assert not list(out.rglob(".parts-*"))


def _journaled(out: Path) -> pa.Table:
    """The online episodes journaled so far (none before the work folder is made)."""
    return pa.concat_tables(
        [
            online.EPISODE_SCHEMA.empty_table(),
            *(
                store.read_journal(f, online.EPISODE_SCHEMA, "episodes-*")
                for f in out.glob(".parts-*")
            ),
        ]
    )


def _online_under_way(pipeline, tmp_path):
    """(its folder, its command, its process): `aif-sumo online` with 2 workers in a session
    of its own, from scratch on a copy of the smoke run, once 20 episodes are journaled."""
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    out = results / pipeline.run.name / "online"
    shutil.rmtree(out)
    config = smoke_config_file(tmp_path, results)
    config.write_text(config.read_text().replace("start_positions = 12", "start_positions = 100"))
    cmd = [
        sys.executable,
        "-m",
        "aif_sumo.cli",
        "online",
        "--config",
        str(config),
        "--workers",
        "2",
    ]
    run = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while _journaled(out).num_rows < 20 and time.monotonic() < deadline:
        time.sleep(0.05)
    return out, cmd, run


def _run_again_gives_every_episode_once(out, cmd) -> None:
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    episodes = pq.read_table(out / "episodes.parquet", columns=["training_seed", "episode"])
    runs = episodes.to_pandas().groupby("training_seed").episode
    assert runs.apply(sorted).tolist() == [list(range(200))] * 2  # every episode exactly once


def test_ctrl_c_to_a_stage_with_two_workers_keeps_its_episodes(pipeline, tmp_path):
    # a terminal's Ctrl-C: SIGINT to the whole process group, the pool's workers included
    out, cmd, run = _online_under_way(pipeline, tmp_path)
    os.killpg(run.pid, signal.SIGINT)
    _, stderr = run.communicate(timeout=120)
    assert run.returncode == 130, stderr
    kept = _journaled(out)
    # every agent that finished an episode left a checkpoint (on a loaded machine one worker
    # may not have finished any yet)
    trained = {f"{r['training_seed']}-{r['agent']}" for r in kept.to_pylist()}
    saved = {p.stem.removeprefix("agent-") for p in out.glob(".parts-*/agent-*.pickle")}
    assert 20 <= kept.num_rows < 400 and saved == trained
    _run_again_gives_every_episode_once(out, cmd)


@pytest.mark.parametrize(
    "stop",
    [
        signal.SIGTERM,
        pytest.param(signal.SIGHUP, marks=pytest.mark.slow),  # the same path
    ],
    ids=["SIGTERM", "SIGHUP"],
)
def test_sigterm_or_sighup_to_a_stage_with_two_workers_is_ctrl_c(pipeline, tmp_path, stop):
    # what `timeout`, a batch scheduler or a container's stop sends: to the parent alone
    out, cmd, run = _online_under_way(pipeline, tmp_path)
    run.send_signal(stop)
    _, stderr = run.communicate(timeout=120)
    assert run.returncode == 128 + stop, stderr
    assert stderr.strip().splitlines()[-1].startswith(f"aif-sumo: interrupted ({stop.name})")
    time.sleep(5)
    assert procs.session(run.pid) == []  # its workers ended with it
    assert _journaled(out).num_rows >= 20
    _run_again_gives_every_episode_once(out, cmd)
