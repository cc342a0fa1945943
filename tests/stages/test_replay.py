"""Replays: a test episode played again is the episode eval recorded; the GIF writer under
sumo-gui on a virtual display; the report's stills."""

import os
import shutil
import subprocess
import time

import pyarrow.parquet as pq
import pytest

from aif_sumo import replay
from aif_sumo.cli import main
from aif_sumo.stages import report


def test_a_replay_is_the_episode_eval_recorded(pipeline):
    rows = pq.read_table(pipeline.run_dir / "eval" / "episodes.parquet").to_pandas()
    for method in pipeline.eval.methods:
        for _, row in rows[rows.method == method].head(2).iterrows():
            episode = replay.replay(pipeline, method, row.scenario, int(row.seed))
            assert (episode.outcome, len(episode.steps)) == (row.outcome, row.steps), method


def test_the_report_shows_a_replay_of_every_method(pipeline):
    md = (pipeline.run_dir / "report.md").read_text()
    stills = sorted((pipeline.run_dir / "replays").glob("*.png"))
    assert "## Replays" in md and len(stills) >= len(pipeline.eval.methods)
    for still in stills:
        assert f"](replays/{still.name})" in md and still.stat().st_size > 5_000


def test_a_report_made_again_keeps_only_its_own_stills(pipeline):
    stills = pipeline.run_dir / "replays"
    stale = stills / "afp-single_left-999999.png"
    shutil.copy(next(stills.glob("*.png")), stale)
    report.run(pipeline)
    assert not stale.exists() and any(stills.glob("*.png"))


def test_a_run_without_eval_is_refused(tmp_path, capsys):
    args = ["replay", "--run", str(tmp_path), "--method", "afp", "--scenario", "single_left"]
    assert main([*args, "--seed", "1"]) == 2
    assert "eval/episodes.parquet: no evaluated run" in capsys.readouterr().err


def _xvfb() -> str:
    """Xvfb's path, installed with apt if it is missing; skips the test if it cannot be."""
    if not shutil.which("Xvfb") and shutil.which("apt-get"):
        subprocess.run(
            ["apt-get", "install", "-y", "-q", "xvfb"],
            capture_output=True,
            timeout=180,
            check=False,
        )
    path = shutil.which("Xvfb")
    if path is None:
        pytest.skip("no Xvfb, and apt-get could not install it: no display for sumo-gui")
    return path


@pytest.fixture
def display(monkeypatch):
    xvfb, number = _xvfb(), 90 + os.getpid() % 9
    server = subprocess.Popen(
        [xvfb, f":{number}", "-screen", "0", "1024x768x24"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    time.sleep(1)
    if server.poll() is not None:
        pytest.skip(f"Xvfb could not start display :{number}")
    monkeypatch.setenv("DISPLAY", f":{number}")
    yield
    server.terminate()
    server.wait()


def test_the_gif_has_a_frame_per_step(pipeline, tmp_path, display):
    from PIL import Image, ImageSequence

    gif = tmp_path / "replay.gif"
    episode = replay.replay(pipeline, "sumo", "single_left", 1, gif=gif)
    assert episode.outcome == "overtake"
    with Image.open(gif) as image:
        # one screenshot per simulation step, in real time; Pillow merges a screenshot equal
        # to the one before into it (a busy machine's sumo-gui may not have redrawn yet),
        # its duration summed, so the frames' durations are what tell the steps
        durations = [frame.info["duration"] for frame in ImageSequence.Iterator(image)]
        assert sum(durations) == 200 * (len(episode.steps) - 1) and len(durations) > 5
        assert image.size[0] > 400
