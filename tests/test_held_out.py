"""The held-out suite (sumo_scenarios/held_out): roads no learner trains, tunes or is
demonstrated on. Each family is valid SUMO XML, its networks are what netconvert builds from
the plain files beside them, and it is solvable: the rule and SUMO's driver pass a sample of
its test seeds safely, so a failure there is the learner's."""

import shutil
import subprocess
from pathlib import Path

import pytest

from aif_sumo import methods
from aif_sumo.config import Config
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Simulation, sumo_binary

HELD_OUT = Path(__file__).resolve().parent.parent / "sumo_scenarios" / "held_out"
FAMILIES = sorted(p.parent.name for p in HELD_OUT.glob("*/*.sumocfg"))


def test_the_suite_is_not_what_anyone_trains_on():
    from aif_sumo.config import FAMILIES as TRAINED

    assert len(FAMILIES) >= 10 and not set(FAMILIES) & set(TRAINED)


@pytest.mark.parametrize("netccfg", sorted((HELD_OUT / "networks").glob("*.netccfg")),
                         ids=lambda p: p.stem)  # fmt: skip
def test_held_out_networks_are_what_netconvert_builds(netccfg, tmp_path):
    for f in netccfg.parent.glob(f"{netccfg.stem}.*"):
        if not f.name.endswith(".net.xml"):
            shutil.copy(f, tmp_path)
    netconvert = str(Path(sumo_binary()).with_name("netconvert"))
    run = subprocess.run([netconvert, "-c", netccfg.name], cwd=tmp_path, capture_output=True,
                         text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr
    built = (tmp_path / f"{netccfg.stem}.net.xml").read_text()
    shipped = (netccfg.parent / f"{netccfg.stem}.net.xml").read_text()
    assert built.split("-->", 1)[1] == shipped.split("-->", 1)[1]  # the header has the date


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
