"""The control's margin mask: it never takes an action the check predicts would break a
margin or leave the road, and it masks nothing in open road."""

import dataclasses

import numpy as np

from aif_sumo import store
from aif_sumo.agents import compass
from aif_sumo.agents.baselines.margin_mask import MarginMaskedQLearning
from aif_sumo.config import Config
from aif_sumo.sim import VehicleState


def _car(vid, s, d, speed_s=10.0):
    return VehicleState(
        vid,
        "learner" if vid == "ego" else "object",
        s,
        d,
        s,
        d,
        speed_s,
        0.0,
        0,
        4.5,
        1.8,
        6.4,
        3.2,
    )


def _allowed(states):
    agent = MarginMaskedQLearning.new(Config(), 1)
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    agent.observe(states)
    return {compass.COMPASS[a] for a in agent.allowed()}


def test_open_road_masks_nothing():
    assert _allowed({"ego": _car("ego", 0.0, 3.2), "obj0": _car("obj0", 100.0, 1.6)}) == set(
        compass.COMPASS
    )


def test_the_edge_and_a_car_alongside_are_masked():
    # 1.0 m from the right edge: every move to the right puts the body over it within a step
    near_edge = _allowed({"ego": _car("ego", 0.0, 1.0), "obj0": _car("obj0", 100.0, 4.8)})
    assert near_edge and not near_edge & {"NE", "E", "SE"}
    # a car alongside on the left, 0.8 m of lateral gap: moving left breaks minGapLat
    beside = _allowed({"ego": _car("ego", 0.0, 1.6), "obj0": _car("obj0", 0.0, 4.2)})
    assert not beside & {"NW", "W", "SW"} and "N" in beside


def test_a_model_file_made_before_the_mask_loads_without_it(tmp_path):
    from aif_sumo.agents.baselines.qlearning import QLearning
    from aif_sumo.agents.baselines.tabular import SCHEMA_VERSION, TabularParams

    agent = QLearning(1, TabularParams.from_config(Config()))
    path = tmp_path / "q.npz"
    agent.save(path)
    data = store.read_model(path, "qlearning", SCHEMA_VERSION, "baselines")
    del data["params"]["margin_horizon_s"]
    store.write_model(path, "qlearning", SCHEMA_VERSION, data)
    assert QLearning.load(path).params.margin_horizon_s == 0.0
    assert dataclasses.fields(TabularParams)[-1].name == "margin_horizon_s"
