"""A run that learns on from another's trained models ([run] continue_from): it starts from
their exact state, learns on, never writes into the run it continues, and says clearly what
it cannot continue from."""

import hashlib

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo import methods, training
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.agents.baselines.qlearning import QLearning
from aif_sumo.cli import main
from aif_sumo.config import load_config
from aif_sumo.errors import InputError
from aif_sumo.stages import baselines, demos, offline, online

from ..conftest import SCENARIOS
from .test_faults import _interrupt_after

SOURCE = """
[run]
name = "source"
seed = 7
training_seeds = 1
results_dir = "{results}"
scenarios_dir = "{scenarios}"

[demos]
per_scenario = 5

[protocol]
scenarios = ["single_left"]
start_positions = 6
attempts = 2

[online]
preference_weight = 20.0

[baselines]
methods = ["qlearning"]
"""

CONTINUED = """
[run]
name = "{name}"
seed = 7
results_dir = "{results}"
scenarios_dir = "{scenarios}"
continue_from = "{source}"
{extra}
[protocol]
scenarios = ["single_right"]
start_positions = 4
attempts = 2

[online]
rho = 0.6
"""


def _write(path, text, **values):
    path.write_text(text.format(scenarios=SCENARIOS, **values))
    return path


def _digests(folder):
    return {
        p: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    results = tmp_path_factory.mktemp("continue")
    path = _write(results / "source.toml", SOURCE, results=results)
    config = load_config(path)
    for stage in (demos, offline, online, baselines):
        stage.run(config)
    return results, config


def _continued(results, source_config, extra="", name="continued"):
    path = _write(
        results / f"{name}.toml",
        CONTINUED,
        results=results,
        name=name,
        source=source_config.path,
        extra=extra,
    )
    return load_config(path)


def test_the_training_tables_are_the_source_runs_but_for_the_keys_set_here(source):
    results, trained = source
    config = _continued(results, trained)
    assert config.online.preference_weight == 20.0  # the source's
    assert config.online.rho == 0.6  # this run's
    assert config.protocol.scenarios == ("single_right",)
    assert config.protocol.speed_step_mps == trained.protocol.speed_step_mps
    assert config.baselines.methods == ("qlearning",)


def test_afp_learns_on_from_the_trained_model_and_the_source_is_never_written(source):
    results, trained = source
    config = _continued(results, trained)
    before = _digests(trained.run_dir)
    start = AFPModel.load(methods.get("afp").model_path(trained, 1, 0))
    agent = methods.get("afp").agent.continued(
        methods.get("afp").model_path(trained, 1, 0), config, 1
    )
    # it starts from the trained model's exact state, as a learner
    assert not agent.frozen
    for name in ("mean", "cov", "counts", "q"):
        assert np.array_equal(getattr(agent.model, name), getattr(start, name)), name
    online.run(config)
    after = AFPModel.load(methods.get("afp").model_path(config, 1, 0))
    L = len(start.mean)
    # the configurations it had are kept as they were; what it met anew is added past them
    assert after.n_offline == start.n_offline and len(after.mean) >= L
    assert np.array_equal(after.mean[:L], start.mean) and np.array_equal(after.cov[:L], start.cov)
    # and it learned on: its rows or its counts moved
    assert not np.array_equal(after.counts[:L, :L], start.counts) or not np.array_equal(
        after.q[:L], start.q
    )
    assert _digests(trained.run_dir) == before


def test_a_tabular_learner_keeps_its_table_and_learns_on(source):
    results, trained = source
    config = _continued(results, trained)
    path = methods.get("qlearning").model_path(trained, 1, 0)
    start = QLearning.load(path)
    before = _digests(trained.run_dir)
    baselines.run(config)
    after = QLearning.load(methods.get("qlearning").model_path(config, 1, 0))
    assert set(start.Q) <= set(after.Q) and len(after.Q) > len(start.Q)
    assert _digests(trained.run_dir) == before


def test_what_cannot_be_continued_is_a_one_line_error(source, tmp_path):
    results, trained = source
    with pytest.raises(InputError, match="continue_from = 'nowhere.toml': no such config"):
        load_config(_write(tmp_path / "a.toml", '[run]\ncontinue_from = "nowhere.toml"\n'))
    both = f'[run]\ncontinue_from = "{trained.path}"\nmodels_of = "{trained.path}"\n'
    with pytest.raises(InputError, match="not both"):
        load_config(_write(tmp_path / "b.toml", both))
    irl = _continued(results, trained, extra='\n[baselines]\nmethods = ["irl"]\n')
    with pytest.raises(InputError, match="'irl', which cannot learn on"):
        baselines.run(irl)
    # a source run whose models were never trained: the model file and the stage to run
    untrained = _write(
        tmp_path / "untrained.toml", SOURCE.replace('"source"', '"untrained"'), results=tmp_path
    )
    config = _continued(tmp_path, load_config(untrained))
    with pytest.raises(InputError, match="afp_single.npz: model file not found"):
        online.run(config)


def test_a_continued_run_stopped_halfway_resumes_with_the_rows_of_an_unstopped_one(
    source, monkeypatch
):
    results, trained = source
    whole = _continued(results, trained, name="whole")
    online.run(whole)
    config = _continued(results, trained, name="resumed")
    with monkeypatch.context() as m:
        _interrupt_after(m, training, "run_episode", 3)
        assert main(["online", "--config", config.path, "--workers", "1"]) == 130
    assert main(["online", "--config", config.path, "--workers", "1"]) == 0
    for name in ("episodes.parquet", "steps.parquet"):
        resumed = pq.read_table(config.run_dir / "online" / name)
        assert resumed.equals(pq.read_table(whole.run_dir / "online" / name)), name


@pytest.mark.parametrize("method", ["dqn", "ppo"])
def test_dqn_and_ppo_learn_on_from_the_weights_they_learned(source, method):
    pytest.importorskip("stable_baselines3", reason="the optional extra aif_sumo[rl]")
    import dataclasses

    import torch

    results, _ = source
    text = SOURCE.replace('"source"', f'"source_{method}"')
    text = text.replace('["qlearning"]', f'["{method}"]')
    trained = load_config(_write(results / f"source_{method}.toml", text, results=results))
    with pytest.raises(InputError, match=f"does not train {method}"):
        baselines.run(
            _continued(
                results, source[1], name="nothing", extra=f'\n[baselines]\nmethods = ["{method}"]\n'
            )
        )
    baselines.run(trained)
    before = _digests(trained.run_dir)

    def weights(c):
        policy = methods.get(method).frozen(c, 1, 0).model.policy
        return [p.detach().clone() for p in policy.parameters()]

    def learned_on(episodes: int):
        config = _continued(results, trained, name=f"continued_{method}_{episodes}")
        config = dataclasses.replace(
            config, protocol=dataclasses.replace(config.protocol, start_positions=episodes // 2)
        )
        baselines.run(config)
        return weights(config)

    start = weights(trained)
    # too few steps for SB3 to update (DQN's learning_starts, PPO's rollout): the weights
    # are the trained ones exactly, where a fresh network would be drawn anew
    assert all(torch.equal(a, b) for a, b in zip(start, learned_on(8), strict=True))
    # enough for both: they learn on
    assert any(not torch.equal(a, b) for a, b in zip(start, learned_on(240), strict=True))
    assert _digests(trained.run_dir) == before
