"""DQN and PPO (the optional extra aif_sumo[rl]): a short training on the protocol, its
journal and model, a frozen test episode, the same rows from the same seed, and forked
workers that run torch after the parent has."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import zipfile

import pyarrow.parquet as pq
import pytest

from aif_sumo import methods
from aif_sumo.sim import Simulation
from aif_sumo.stages import baselines

from ...stages.test_offline import _config

pytest.importorskip("stable_baselines3", reason="the optional extra aif_sumo[rl] is not installed")


def _short(results, method):
    config = _config(results)
    return dataclasses.replace(
        config,
        run=dataclasses.replace(config.run, training_seeds=1),
        protocol=dataclasses.replace(
            config.protocol,
            scenarios=("single_left", "single_right"),
            start_positions=4,
            attempts=2,
        ),
        baselines=dataclasses.replace(config.baselines, methods=(method,)),
    )


@pytest.mark.parametrize("method", ["dqn", "ppo"])
def test_a_deep_rl_learner_trains_on_the_protocol_and_plays_frozen(tmp_path, method):
    rows = []
    for name in ("a", "b"):
        config = _short(tmp_path / name, method)
        baselines.run(config)
        table = pq.read_table(config.run_dir / "baselines" / method / "episodes.parquet")
        rows.append(table.to_pandas())
    df = rows[0]
    # the protocol's 8 episodes, its start positions alternating over the two scenarios
    assert list(df.episode) == list(range(8))
    assert (
        list(df.scenario)
        == ["single_left"] * 2 + ["single_right"] * 2 + ["single_left"] * 2 + ["single_right"] * 2
    )
    assert rows[0].equals(rows[1])  # one seed, the same rows (NaN where SB3 keeps no record)
    with zipfile.ZipFile(methods.get(method).model_path(config, 1, 0)) as saved:
        # the optimizer's state, which continue_from learns on with; not DQN's ε schedule
        assert "policy.optimizer.pth" in saved.namelist()
        assert "exploration_schedule" not in json.loads(saved.read("data"))
    agent = methods.get(method).frozen(config, 1, 0)
    scenario = baselines.find_scenario(config.run.scenarios_dir, "single_left")
    with Simulation(scenario) as sim:
        episode = methods.get(method).test_episode(config, sim, agent, 1)
    assert episode.outcome is not None and len(episode.steps) > 1


def test_forked_workers_run_torch_once_this_process_has(tmp_path):
    # eval loads the DQN and PPO models (torch's thread pool starts) before it forks its
    # workers; a forked worker's first parallel operation used to wait forever
    script = tmp_path / "fork_after_torch.py"
    script.write_text(
        "import torch\n"
        "from aif_sumo.executor import Executor\n"
        "def total(n):\n"
        "    return float(torch.ones(n, n).sum())\n"
        "if __name__ == '__main__':\n"
        "    total(1000)  # large enough to run on the thread pool\n"
        "    print(Executor(workers=2).map(total, [(1000,), (1000,)]))\n"
    )
    with subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, text=True, start_new_session=True
    ) as run:
        try:
            out, _ = run.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(run.pid, signal.SIGKILL)  # the hung workers too
            raise
    assert run.returncode == 0
    assert out.split() == ["[1000000.0,", "1000000.0]"]


@pytest.mark.parametrize("method", ["dqn", "ppo"])
def test_a_deep_rl_run_stops_at_ctrl_c_and_saves_nothing(tmp_path, method, monkeypatch):
    from aif_sumo import interrupts
    from aif_sumo.agents.baselines import deep_rl

    # Ctrl-C came: in a worker process the flag is all a signal does
    monkeypatch.setattr(interrupts, "_requested", True)
    path = tmp_path / f"{method}.zip"
    config = _short(tmp_path, method)
    with pytest.raises(KeyboardInterrupt):
        deep_rl.train(config, method, 1, 0, tmp_path, baselines.EPISODE_SCHEMA, "single", path)
    assert not path.exists()  # the run starts again from its first episode
