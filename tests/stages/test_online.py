import dataclasses

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from aif_sumo.agents.afp.agent import AFPAgent
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.errors import InputError
from aif_sumo.models.situation import offline_models
from aif_sumo.stages import demos, offline, online

from ..conftest import ROOT
from .test_offline import _config, _same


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
        loaded = AFPModel.load(str(out / "seed-0" / f"afp_{name}.npz"))  # a str path works too
        assert _same(dataclasses.asdict(loaded), dataclasses.asdict(model))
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


@pytest.mark.slow
def test_a_committed_training_run_trained_again_repeats_its_outcomes_steps_and_actions(
    tmp_path,
):
    """What must match across machines: the committed paper run's training run 0 of the
    one-object agent, trained again here from its offline models, plays the same episodes
    (outcome, steps and actions; free energy may differ in its last bits on another CPU)."""
    import shutil

    from aif_sumo import store
    from aif_sumo.config import load_config

    paper = ROOT / "results" / "paper"
    config = load_config(ROOT / "pipelines" / "paper.toml")
    config = dataclasses.replace(
        config, run=dataclasses.replace(config.run, results_dir=str(tmp_path))
    )
    shutil.copytree(paper / "offline", config.run_dir / "offline")
    parts = tmp_path / "parts"
    parts.mkdir()
    online._train(config, 1, 0, str(parts))
    columns = ["episode", "scenario", "seed", "outcome", "steps", "actions"]
    again = store.read_journal(parts, online.EPISODE_SCHEMA, "episodes-*").to_pandas()[columns]
    committed = pq.read_table(paper / "online" / "episodes.parquet").to_pandas()
    committed = committed[(committed.training_seed == 0) & (committed.agent == "single")]
    pd.testing.assert_frame_equal(
        again.reset_index(drop=True), committed[columns].reset_index(drop=True)
    )


def test_afp_learns_the_pass_the_expert_never_showed_within_a_small_budget(tmp_path):
    """Learning works, in the default suite: trained 400 episodes on single_right (the expert
    only ever passed on the left), the frozen agent passes at least 80% of 20 validation
    seeds safely, and 20 points more than before any online learning (0.95 against 0.65
    when written: its preference over observations alone keeps it safe in part)."""
    from aif_sumo import methods
    from aif_sumo.scenario import find_scenario
    from aif_sumo.seeds import episode_seeds
    from aif_sumo.sim import Simulation

    config = _config(tmp_path)
    config = dataclasses.replace(
        config,
        run=dataclasses.replace(config.run, training_seeds=1),
        protocol=dataclasses.replace(
            config.protocol, scenarios=("single_right",), start_positions=100, attempts=4
        ),
    )
    demos.run(config)
    offline.run(config)
    afp = methods.get("afp")
    scenario = find_scenario(config.run.scenarios_dir, "single_right")

    def safe_share(agent) -> float:
        with Simulation(scenario, seed=config.run.seed) as sim:
            outcomes = [
                afp.test_episode(config, sim, agent, seed).outcome
                for seed in episode_seeds("validation", 20)
            ]
        return outcomes.count("overtake") / len(outcomes)

    untrained = offline_models(config.run_dir)[1]
    params = AFPParams.from_config(config, 1).frozen(config)
    before = safe_share(
        AFPAgent(AFPModel.from_situation(untrained, params.imitation_prior), params, frozen=True)
    )
    online.run(config)
    after = safe_share(afp.frozen(config, 1, 0))
    assert after >= 0.8 and after >= before + 0.2, (before, after)
