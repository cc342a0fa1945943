import dataclasses

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo.agents.afp.agent import AFPModel
from aif_sumo.errors import InputError
from aif_sumo.stages import demos, offline, online

from .test_offline import _config


def _smoke(results, **protocol_overrides):
    config = _config(results)
    config = dataclasses.replace(
        config, protocol=dataclasses.replace(config.protocol, **protocol_overrides)
    )
    demos.run(config)
    offline.run(config)
    return config, online.run(config)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    return _smoke(tmp_path_factory.mktemp("online"))


def test_outputs_figures_and_learned_models(smoke):
    config, summary = smoke
    out = config.run_dir / "online"
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    steps = pq.read_table(out / "steps.parquet").to_pandas()
    c = config.protocol
    runs = config.run.training_seeds
    assert len(episodes) == summary.episodes == c.start_positions * c.attempts * runs
    assert sorted(episodes.training_seed.unique()) == list(range(runs))
    assert set(episodes.scenario) == set(c.scenarios)
    # every step of every episode, the last one (no action) included
    per_episode = steps.groupby(["training_seed", "episode"]).size()
    assert per_episode.tolist() == episodes.sort_values(["training_seed", "episode"]).steps.tolist()
    assert set(steps["mode"].dropna()) <= {"start", "explore", "exploit"}
    assert {"learner_s", "obj0_d", "obj1_speed_s", "alpha", "epsilon", "free_energy"} <= set(
        steps.columns
    )
    assert steps.free_energy.dropna().between(0, 1).all()
    for name in ("fig3.png", "fig5.png", "fig4a_single.png", "fig4b_single.png", "fig4b_multi.png"):
        assert (out / name).stat().st_size > 5_000, name
    assert not (out / ".parts").exists()
    for name, model in summary.models.items():  # training run 0's
        loaded = AFPModel.load(str(out / "seed-0" / f"afp_{name}.json"))  # a str path works too
        assert np.array_equal(loaded.q, model.q)
        assert np.array_equal(loaded.counts, model.counts)
        # incremental learning added configurations; every TM row is a distribution
        assert len(loaded.mean) > loaded.n_offline
        TM = loaded.TM
        assert TM.shape == (len(loaded.mean),) * 2
        assert TM.sum(axis=1) == pytest.approx(np.ones(len(TM)))
        assert loaded.q.sum(axis=1) == pytest.approx(np.ones(len(loaded.q)))


def test_same_seed_gives_identical_steps_rows(smoke, tmp_path):
    config, _ = smoke
    again, _ = _smoke(tmp_path)
    for name in ("steps.parquet", "episodes.parquet"):
        a = pq.read_table(config.run_dir / "online" / name)
        b = pq.read_table(again.run_dir / "online" / name)
        assert a.equals(b), name


def test_missing_offline_model_names_the_stage(tmp_path):
    with pytest.raises(InputError, match="run `aif-sumo offline` first"):
        online.run(_config(tmp_path))


@pytest.mark.slow
def test_success_rate_rises_over_the_smoke_run(tmp_path):
    config, _ = _smoke(tmp_path, start_positions=48, attempts=4)
    episodes = pq.read_table(config.run_dir / "online" / "episodes.parquet").to_pandas()
    first, last = [], []
    for _, run in episodes.groupby("training_seed"):  # each training run on its own
        quarter = len(run) // 4
        first.append((run.outcome.iloc[:quarter] == "overtake").mean())
        last.append((run.outcome.iloc[-quarter:] == "overtake").mean())
    assert np.mean(last) > np.mean(first)
