import numpy as np
import pyarrow.parquet as pq
import pytest
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler

from aif_sumo import methods, observation
from aif_sumo.agents import compass
from aif_sumo.agents.baselines.behaviour_cloning import (
    BehaviourCloning,
    examples,
    fitting_set,
    mlp_settings,
)
from aif_sumo.config import BaselinesConfig, Config
from aif_sumo.scenario import find_scenario
from aif_sumo.sim import Simulation
from aif_sumo.stages import demos

from ...stages.test_demos import _config


@pytest.fixture(scope="module")
def demonstrations(tmp_path_factory):
    config = _config(tmp_path_factory.mktemp("bc"), per_scenario=4)
    demos.run(config)
    return pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()


def _clone(demonstrations, n_objects=1, seed=0):
    return BehaviourCloning.from_demos(
        demonstrations, n_objects, 1.0, 1.0, seed, **mlp_settings(BaselinesConfig())
    )


def test_the_experts_steps_are_read_as_its_compass_actions(demonstrations):
    one = demonstrations[(demonstrations.scenario == "single_left") & (demonstrations.demo == 0)]
    X, y, n = examples(one)
    expert = one[one.role == "expert"].sort_values("step")
    assert n == 1 and X.shape == (len(expert) - 1, observation.size(1))
    assert set(y) <= set(range(len(compass.COMPASS)))
    # it overtakes on the left: some step moves towards larger d (W, SW or NW)
    assert {compass.COMPASS.index(k) for k in ("W", "SW", "NW")} & set(y)


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_the_clone_chooses_as_scikit_learns_classifier_does(demonstrations):
    X, y = fitting_set(demonstrations, 2)
    scaler = StandardScaler().fit(X)
    settings = {"hidden_layer_sizes": (8, 8), "alpha": 1e-3, "max_iter": 300}
    mlp = MLPClassifier(**settings, random_state=3).fit(scaler.transform(X), y)
    bc = BehaviourCloning.from_demos(demonstrations, 2, 1.0, 1.0, 3, **settings)
    assert np.array_equal(bc.choose(X), mlp.predict(scaler.transform(X)))
    assert (bc.choose(X) == y).mean() > 0.5  # it learned something of the expert


def test_a_training_run_is_its_seed(demonstrations):
    a, b, c = (_clone(demonstrations, seed=s) for s in (0, 0, 1))
    assert all(np.array_equal(u, v) for u, v in zip(a.weights, b.weights, strict=True))
    assert not np.array_equal(a.weights[0], c.weights[0])


def test_a_saved_clone_loads_with_the_same_choices_and_drives(demonstrations, tmp_path):
    bc = _clone(demonstrations, n_objects=2)
    bc.save(tmp_path / "bc.npz")
    loaded = BehaviourCloning.load(tmp_path / "bc.npz")
    pairs = [
        (loaded.mean, bc.mean),
        (loaded.scale, bc.scale),
        (loaded.classes, bc.classes),
        *zip(loaded.weights + loaded.biases, bc.weights + bc.biases, strict=True),
    ]
    for a, b in pairs:
        assert a.dtype == b.dtype and np.array_equal(a, b)  # exactly, float64 kept
    assert (loaded.n_objects, loaded.speed_step_mps, loaded.lateral_mps) == (
        bc.n_objects,
        bc.speed_step_mps,
        bc.lateral_mps,
    )
    X, _ = fitting_set(demonstrations, 2)
    assert np.array_equal(loaded.choose(X), bc.choose(X))
    with Simulation(find_scenario("", "multi_left")) as sim:
        episode = methods.get("bc").test_episode(Config(), sim, loaded, 1)
    assert episode.outcome is not None and len(episode.steps) > 1


def test_there_must_be_demonstrations_to_clone(demonstrations):
    with pytest.raises(ValueError, match="no demonstration with 3 objects"):
        _clone(demonstrations, n_objects=3)
