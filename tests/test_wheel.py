"""The built wheel on its own: installed into a fresh virtual environment outside the
checkout, it writes a scenario on the bundled network and runs every stage on the bundled
scenarios from an empty folder, with a config that names no scenarios folder."""

import os
import subprocess
import sys
import venv

import pytest

from .conftest import ROOT

CONFIG = """\
[run]
name = "tiny"
seed = 3

[demos]
per_scenario = 3

[protocol]
scenarios = ["single_left", "single_right"]
start_positions = 4
attempts = 1

[baselines]
methods = ["qlearning"]

[eval]
methods = ["afp", "qlearning", "sumo"]
scenarios = ["single_left"]
episodes = 2
"""


def _run(*args, cwd) -> str:
    # without PYTHONPATH, which could hand the installed environment the checkout's package
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, env=env)
    assert done.returncode == 0, f"{' '.join(map(str, args))}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.mark.slow
def test_the_wheel_installs_and_runs_every_stage_outside_the_checkout(tmp_path):
    dist, env, work = tmp_path / "dist", tmp_path / "env", tmp_path / "work"
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, ROOT, cwd=tmp_path)
    (wheel,) = dist.glob("aif_sumo-*.whl")
    venv.create(env, with_pip=True)
    python, cli = env / "bin" / "python", env / "bin" / "aif-sumo"
    _run(python, "-m", "pip", "install", "-q", wheel, cwd=tmp_path)
    work.mkdir()
    where = _run(python, "-c", "import aif_sumo.scenario as s; print(s.bundled())", cwd=work)
    bundled = where.strip()
    assert bundled.startswith(str(env)), bundled  # the installed copy, not the checkout's

    net = f"{bundled}/networks/two_lane.net.xml"
    out = _run(
        cli,
        "scenario",
        "new",
        "--net",
        net,
        "--route",
        "road",
        "--side",
        "right",
        "--out",
        "mine",
        cwd=work,
    )
    assert (work / "mine" / "mine.sumocfg").is_file() and "written to" in out

    (work / "tiny.toml").write_text(CONFIG)
    for stage in ("demos", "offline", "online", "baselines", "eval", "report"):
        out = _run(cli, stage, "--config", "tiny.toml", "--workers", "1", cwd=work)
    assert "Table 1" in out and "| single_left |" in out
    report = (work / "results" / "tiny" / "report.md").read_text()
    assert "AFP (ours)" in report and "SUMO's driver" in report
    assert sorted(p.name for p in work.iterdir()) == ["mine", "results", "tiny.toml"]
