"""The world's sensor (aif_sumo.sensing): what the learner car's sensors deliver is set by
the test condition, apart from the R each learner assumes; a run that plays another's
models (`[run] models_of`) shows it: more noise at eval, other rows, the same model files."""

import hashlib

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo.config import Config, load_config
from aif_sumo.scenario import find_scenario
from aif_sumo.sensing import Sensing
from aif_sumo.sim import Simulation
from aif_sumo.stages import demos, evaluate, offline, online, report

from .conftest import HELD_OUT, SCENARIOS, smoke_config_file


def test_the_world_sensor_is_the_eval_configs_then_the_scenarios_then_the_trained_one():
    config = Config()
    plain, noisy = find_scenario(SCENARIOS, "single_left"), find_scenario(HELD_OUT, "sensing_left")
    assert Sensing.of(config, plain, testing=True) == Sensing(config.sensor.R_m2, 0.0)
    assert Sensing.of(config, noisy, testing=False) == Sensing((0.09, 0.09), 0.1)
    eval_set = config.eval.__class__(sensor_R_m2=(0.25, 0.25), sensor_drop=0.2)
    set_at_eval = Config(eval=eval_set)
    assert Sensing.of(set_at_eval, noisy, testing=True) == Sensing((0.25, 0.25), 0.2)
    assert Sensing.of(set_at_eval, noisy, testing=False) == Sensing((0.09, 0.09), 0.1)


def test_the_sensor_adds_its_noise_and_loses_its_share_of_steps_but_never_the_first():
    scenario = find_scenario(SCENARIOS, "single_left")
    with Simulation(scenario) as sim:
        sim.reset(scenario.sample_start(np.random.default_rng(0)))
        states = sim.states()
    sensor = Sensing((0.09, 0.01), 0.5).sensor(np.random.default_rng(1))
    seen = [sensor(states) for _ in range(4000)]
    assert seen[0] is not None
    delivered = [s for s in seen if s is not None]
    assert 0.45 < 1 - len(delivered) / len(seen) < 0.55
    ego = scenario.learner.id
    ds = np.array([s[ego].s - states[ego].s for s in delivered])
    dd = np.array([s[ego].d - states[ego].d for s in delivered])
    assert ds.std() == pytest.approx(0.3, rel=0.1) and dd.std() == pytest.approx(0.1, rel=0.1)
    assert all(s[ego].speed_s == states[ego].speed_s for s in delivered)  # positions only
    again = Sensing((0.09, 0.01), 0.5).sensor(np.random.default_rng(1))
    assert [a is None for a in (again(states) for _ in range(50))] == [s is None for s in seen[:50]]


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*.npz")}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A smoke run's AFP models (demos, offline, online), and the config that made them."""
    folder = tmp_path_factory.mktemp("trained")
    path = smoke_config_file(folder, folder / "results")
    config = load_config(path)
    for stage in (demos, offline, online):
        stage.run(config)
    return path, config


def _playing(trained, folder, name, extra=""):
    """A config that plays the trained run's AFP models, as they are, on two families."""
    path = folder / f"{name}.toml"
    path.write_text(
        f"[run]\nname = '{name}'\nresults_dir = '{folder}'\nscenarios_dir = '{SCENARIOS}'\n"
        f"training_seeds = 1\nmodels_of = '{trained[0]}'\n[eval]\nmethods = ['afp']\n"
        f"scenarios = ['single_left', 'multi_left']\nepisodes = 6\n{extra}"
    )
    return load_config(path)


def test_raising_the_worlds_noise_at_eval_changes_the_rows_not_the_model(trained, tmp_path):
    models = trained[1].run_dir / "online"
    before = _digests(models)
    as_trained = _playing(trained, tmp_path, "as_trained")
    noisy = _playing(trained, tmp_path, "noisy", "sensor_R_m2 = [0.25, 0.25]\nsensor_drop = 0.2\n")
    assert as_trained.models_dir == noisy.models_dir == trained[1].run_dir
    assert noisy.online == trained[1].online  # the trained run's settings, not set here
    rows = {}
    for config in (as_trained, noisy):
        evaluate.run(config)
        rows[config.run.name] = pq.read_table(config.run_dir / "eval" / "episodes.parquet")
    assert _digests(models) == before  # the same model files, read and left alone
    assert not (as_trained.run_dir / "online").exists()  # nothing trained here
    a, b = (
        rows[n].select(["steps", "min_gap_m", "outcome"]).to_pylist()
        for n in ("as_trained", "noisy")
    )
    assert len(a) == len(b) == 12 and a != b
    report.run(noisy)  # the report of a run that played another's models: no training parts
    text = (noisy.run_dir / "report.md").read_text()
    assert "generalization" in text.splitlines()[0] and "Generalization — safe overtake" in text
    assert "## Learning over training" not in text and "| single_left |" in text
