"""The held-out suite (sumo_scenarios/held_out): roads no learner trains, tunes or is
demonstrated on. Each family is solvable: the rule and SUMO's driver pass a sample of its
test seeds safely, so a failure there is the learner's. (Its XML and its networks are
checked with the bundled ones, in test_scenario.)"""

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
            outcomes = [method.test_episode(config, sim, agent, seed).outcome
                        for seed in episode_seeds("test", 5)]  # fmt: skip
        assert outcomes.count("overtake") == 5, (name, outcomes)
