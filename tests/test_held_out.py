"""The held-out suite (sumo_scenarios/held_out): roads no learner trains, tunes or is
demonstrated on. Each family is solvable: the rule and SUMO's driver pass a sample of its
test seeds safely, so a failure there is the learner's. (Its XML and its networks are
checked with the bundled ones, in test_scenario.)"""

import numpy as np
import pytest

from aif_sumo import methods
from aif_sumo.config import Config
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Simulation

from .conftest import HELD_OUT

FAMILIES = sorted(p.parent.name for p in HELD_OUT.glob("*/*.sumocfg"))


def test_the_suite_is_not_what_anyone_trains_on():
    from aif_sumo.config import FAMILIES as TRAINED

    assert len(FAMILIES) >= 10 and not set(FAMILIES) & set(TRAINED)


@pytest.mark.parametrize("family", FAMILIES)
def test_each_held_out_family_is_solvable_by_the_rule_and_sumos_driver(family):
    config = Config()
    scenario = find_scenario(str(HELD_OUT), family)
    for name in ("rule", "sumo"):
        method = methods.get(name)
        agent = method.frozen(config, len(scenario.objects))
        with Simulation(scenario, seed=config.run.seed) as sim:
            outcomes = [
                method.test_episode(config, sim, agent, seed).outcome
                for seed in episode_seeds("test", 5)
            ]
        assert outcomes.count("overtake") == 5, (name, outcomes)


def _play(family: str, seeds, method: str = "rule"):
    config = Config()
    scenario = find_scenario(str(HELD_OUT), family)
    played = methods.get(method)
    agent = played.frozen(config, len(scenario.objects))
    with Simulation(scenario, seed=config.run.seed) as sim:
        return {seed: played.test_episode(config, sim, agent, seed) for seed in seeds}


def _speeds(episode, vid):
    return [states[vid].speed_s for _, states in episode.steps if vid in states]


def test_a_fluctuating_speed_fluctuates_and_is_the_same_whatever_ran_before():
    seeds = episode_seeds("test", 4)
    forward, backward = _play("fluctuating_left", seeds), _play("fluctuating_left", seeds[::-1])
    for seed in seeds:
        assert _speeds(forward[seed], "obj0") == _speeds(backward[seed], "obj0")
    assert max(np.ptp(_speeds(e, "obj0")) for e in forward.values()) > 1.0  # m/s


def test_an_object_moves_out_into_the_passing_lane_and_traffic_need_not_be_passed():
    (moving,) = _play("cut_out_right", episode_seeds("test", 1)).values()
    lanes = [states["obj0"].lane for _, states in moving.steps]
    assert lanes[0] == 0 and lanes[-1] == 1
    (behind,) = _play("traffic_behind_left", episode_seeds("test", 1)).values()
    last = behind.steps[-1][1]
    assert behind.outcome == "overtake" and last["obj1"].s > last["ego"].s  # let by, not passed
