"""The rule-based floor method: it overtakes in every bundled family within SUMO's margins."""

import numpy as np
import pytest

from aif_sumo import methods
from aif_sumo.agents.rule import OvertakingRule
from aif_sumo.config import Config
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Margins, Simulation, VehicleState
from aif_sumo.sim.safety import broken_margin

FAMILIES = ("single_left", "single_right", "single_both", "multi_left", "multi_right", "multi_both")
SEEDS = episode_seeds("test", 5)


@pytest.mark.parametrize("family", FAMILIES)
def test_the_rule_overtakes_within_sumos_margins(family):
    method, config = methods.get("rule"), Config()
    scenario = find_scenario("", family)
    agent = method.frozen(config, len(scenario.objects))
    margins = {v.id: Margins(2.5, 0.6) for v in scenario.vehicles}  # SUMO's defaults
    learner, objects = scenario.learner.id, [o.id for o in scenario.objects]
    with Simulation(scenario, seed=config.run.seed) as sim:
        episodes = [method.test_episode(config, sim, agent, seed) for seed in SEEDS]
    overtakes = [e for e in episodes if e.outcome == "overtake"]
    assert len(overtakes) >= 4, [e.outcome for e in episodes]
    for episode in overtakes:
        for time_s, states in episode.steps:
            others = [states[o] for o in objects if o in states]
            assert broken_margin(states[learner], others, margins) is None, (family, time_s)


def _car(vid: str, s: float, d: float, speed_s: float) -> VehicleState:
    return VehicleState(
        id=vid,
        role="object" if vid != "ego" else "learner",
        x=s,
        y=d,
        s=s,
        d=d,
        speed_s=speed_s,
        speed_d=0.0,
        lane=1,
        length=4.5,
        width=1.8,
        road_width_m=9.6,
        lane_width_m=3.2,
    )


def test_the_rule_passes_opposite_a_drift_until_committed_and_holds_back_until_clear():
    rule = OvertakingRule(lateral_mps=1.5, reading_share=1.0)  # readings as they are
    rule.begin("ego", ["obj0"], np.random.default_rng(0))
    ego = _car("ego", 0.0, 4.8, 12.0)
    speed_s, speed_d = rule.act({"ego": ego, "obj0": _car("obj0", 12.0, 4.8, 6.0)})
    assert speed_d == pytest.approx(1.5)  # a tie: out to the left, at the lateral speed
    assert speed_s < 12.0  # 7.5 m behind it, not laterally clear: slowing towards its speed
    ego = _car("ego", 0.0, 5.1, 12.0)  # it drifts left before the learner has committed
    _, speed_d = rule.act({"ego": ego, "obj0": _car("obj0", 12.0, 4.86, 6.0)})
    assert speed_d == pytest.approx(-1.5)  # the right has more room now
    ego = _car("ego", 0.0, 4.2, 12.0)  # committed to the right: kept although it drifts back
    _, speed_d = rule.act({"ego": ego, "obj0": _car("obj0", 12.0, 4.7, 6.0)})
    assert speed_d == pytest.approx(-1.5)
    ego = _car("ego", 0.0, 1.8, 12.0)  # laterally clear of it: speeding up, 2 m/s² at most
    speed_s, speed_d = rule.act({"ego": ego, "obj0": _car("obj0", 12.0, 4.7, 6.0)})
    assert (speed_s, speed_d) == (pytest.approx(12.4), pytest.approx(0.1 / 0.2))  # to 1.9 m
