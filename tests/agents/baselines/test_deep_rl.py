"""DQN and PPO (the optional extra aif_sumo[rl]): a short training on the protocol, its
journal and model, a frozen test episode, and the same rows from the same seed."""

import dataclasses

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
        online=dataclasses.replace(config.online, scenarios=("single_left", "single_right"),
                                   start_positions=4, attempts=2),
        baselines=dataclasses.replace(config.baselines, methods=(method,)),
    )  # fmt: skip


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
    assert list(df.scenario) == ["single_left"] * 2 + ["single_right"] * 2 + \
        ["single_left"] * 2 + ["single_right"] * 2  # fmt: skip
    assert rows[0].equals(rows[1])  # one seed, the same rows (NaN where SB3 keeps no record)
    agent = methods.get(method).frozen(config, 1, 0)
    scenario = baselines.find_scenario(config.run.scenarios_dir, "single_left")
    with Simulation(scenario) as sim:
        episode = methods.get(method).test_episode(config, sim, agent, 1)
    assert episode.outcome is not None and len(episode.steps) > 1
