import dataclasses

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo import methods
from aif_sumo.agents.baselines.irl import MaxEntIRL
from aif_sumo.agents.baselines.tabular import EpisodeLog, TabularParams, discretise
from aif_sumo.config import Config
from aif_sumo.sim import VehicleState
from aif_sumo.stages import baselines

from ...stages.test_offline import _config


def _vehicle(s, d, speed_s=10.0):
    return VehicleState("v", "learner", s, d, s, d, speed_s, 0.0, 0, 4.5, 1.8, 6.4, 3.2)


def test_discretised_state_tells_ahead_from_beside():
    me = _vehicle(100.0, 1.6)
    ahead = discretise(me, [_vehicle(120.0, 1.6)])
    beside_left = discretise(me, [_vehicle(101.0, 4.8)])
    assert ahead != beside_left
    assert ahead[2:] == beside_left[2:]  # the learner's own bins are the same


def _chain_irl():
    """A toy MDP on one object's Δs bins: N moves one bin on towards an overtake, S stays
    (a timeout in the end), E hits the object; the expert always drives N."""
    irl = MaxEntIRL(1, TabularParams.from_config(Config()))
    chain = [(b, 3, 2, 6, 2) for b in range(8, 0, -1)]
    irl.add_demonstration(EpisodeLog(chain, [0] * len(chain), [False] * len(chain)), "overtake")
    for here, there in zip(chain, chain[1:] + [None], strict=True):
        irl._outcome = "overtake"
        irl._learn(here, 0, 0.0, there)
        irl._learn(here, 4, 0.0, here)
        irl._outcome = "collision"
        irl._learn(here, 2, 0.0, None)
    return irl, chain


def test_maxent_irl_recovers_the_experts_choice():
    irl, chain = _chain_irl()
    irl.fit()
    assert all(int(np.argmax(irl.Q[s])) == 0 for s in chain)
    phi = irl.features(["overtake", "collision"])
    assert phi[0] @ irl.theta > phi[1] @ irl.theta  # the expert's outcome is worth more


def test_a_saved_baseline_loads_frozen_with_the_same_table(tmp_path):
    irl, chain = _chain_irl()
    irl.fit()
    irl.save(tmp_path / "irl.npz")
    loaded = MaxEntIRL.load(tmp_path / "irl.npz")
    assert loaded.frozen and set(loaded.Q) == set(irl.Q) and loaded.params == irl.params
    assert all(type(x) is int for s in loaded.Q for x in s)  # the keys discretise makes
    assert all(
        loaded.Q[s].dtype == np.float64 and np.array_equal(loaded.Q[s], irl.Q[s]) for s in irl.Q
    )
    empty = MaxEntIRL(1, irl.params)  # a table that learned nothing
    empty.save(tmp_path / "empty.npz")
    assert MaxEntIRL.load(tmp_path / "empty.npz").Q == {}


# Q-learning in the default suite (learning works), the others slow. PPO learns to pass
# single_left from some seeds only, and slowly (measured before the learner kept its vType's
# accel, when the test's runs were 300 episodes): of 5 training runs of 300 episodes with
# [baselines.ppo]'s gamma 0.999 (at the smoke default 0.95, none), one got from 3% to 27%, the
# others left the road or waited out the timeout; at 500 episodes 1 of 3, at up to 2.5 minutes
# a run. The paper run shows it learning: 4 of 5 runs got from 0-7% to 28-65% over their 840
# single_left episodes (results/paper/baselines/ppo). DQN, under the vType's accel, likewise:
# 1.7% -> 19.6% over the test's 480 episodes (2 runs), and over 960 one run 2% -> 15%, the
# other 2% -> 1%; the paper run's 5 runs got from 0% to 51-90% over their 840 single_left
# episodes (results/paper/baselines/dqn).
LEARNING_MARKS = {
    "qlearning": (),
    "dqn": (
        pytest.mark.slow,
        pytest.mark.skip(
            reason="DQN passes single_left from some seeds only within a test's budget "
            "(see LEARNING_MARKS)"
        ),
    ),
    "ppo": (
        pytest.mark.slow,
        pytest.mark.skip(
            reason="PPO passes single_left from some seeds only, and later than a "
            "test's 300 episodes (see LEARNING_MARKS)"
        ),
    ),
}


# start positions (x 8 attempts) per training run: under the vType's accel the margin-masked
# Q-learning, at the default learning rate 0.1, fell from 15-20% to 5% over 480 and over 960
# episodes; at the paper run's 0.3 (every learner's here) it rises over 960
LEARNING_STARTS = {"qlearning_masked": 120}


@pytest.mark.parametrize(
    "method",
    [
        pytest.param(m, marks=LEARNING_MARKS.get(m, pytest.mark.slow))
        for m in methods.trained_by("baselines")
        if methods.get(m).in_sumo
    ],
)
def test_every_baseline_learns_on_a_small_scenario(tmp_path, method):
    config = _config(tmp_path)
    config = dataclasses.replace(
        config,
        protocol=dataclasses.replace(
            config.protocol,
            scenarios=("single_left",),
            start_positions=LEARNING_STARTS.get(method, 60),
            attempts=8,
        ),
        baselines=dataclasses.replace(
            config.baselines,
            methods=(method,),
            irl_demos=5,
            irl_refit_every=50,
            alpha=0.3,  # the paper run's
        ),  # a fit within the 480 episodes (under the vType's accel, 300 were too few)
    )
    baselines.run(config)
    df = pq.read_table(config.run_dir / "baselines" / method / "episodes.parquet").to_pandas()
    first, last = [], []
    for _, run in df.groupby("training_seed"):  # each training run on its own
        quarter = len(run) // 4
        first.append((run.outcome.iloc[:quarter] == "overtake").mean())  # ε near 1: random
        last.append((run.outcome.iloc[-quarter:] == "overtake").mean())
    # ε near 1 at first: the last quarter, near greedy, at least 20 points up on it, or half
    # the way up to 100% where that is less (the margin-masked Q-learning starts at 83%)
    start = np.mean(first)
    assert np.mean(last) >= start + min(0.2, (1 - start) / 2), (first, last)


def test_irl_trained_twice_with_one_seed_gives_the_same_rows_and_model(tmp_path):
    """Bit for bit on one machine: the fits (Adam, the compiled soft value iteration, sparse
    products) have no source of difference but the data."""
    out = []
    for name in ("a", "b"):
        config = _config(tmp_path / name)
        config = dataclasses.replace(
            config,
            protocol=dataclasses.replace(
                config.protocol, scenarios=("single_left",), start_positions=6, attempts=5
            ),
            baselines=dataclasses.replace(
                config.baselines, methods=("irl",), irl_demos=3, irl_refit_every=10
            ),
        )
        baselines.run(config)
        rows = pq.read_table(config.run_dir / "baselines" / "irl" / "episodes.parquet")
        model = methods.get("irl").model_path(config, 1, 0).read_bytes()
        out.append((rows.replace_schema_metadata(None), model))
    (rows_a, model_a), (rows_b, model_b) = out
    assert rows_a.equals(rows_b) and model_a == model_b
    assert len(rows_a) == 2 * 6 * 5  # two training runs, each fitted every 10 episodes


def test_a_baseline_trains_with_its_own_settings(tmp_path):
    config = _config(tmp_path)
    config = dataclasses.replace(
        config,
        protocol=dataclasses.replace(
            config.protocol, scenarios=("single_left",), start_positions=2, attempts=1
        ),
        baselines=dataclasses.replace(
            config.baselines,
            methods=("qlearning", "self_learning"),
            alpha=0.3,
            per_method=(("self_learning", (("alpha", 0.7),)),),
        ),
    )
    baselines.run(config)
    saved = {
        m: methods.get(m).agent.load(methods.get(m).model_path(config, 1, 0)).params.alpha
        for m in ("qlearning", "self_learning")
    }
    assert saved == {"qlearning": 0.3, "self_learning": 0.7}
