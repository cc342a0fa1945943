"""A safe pass keeps SUMO's margins: a pass at 0.3 m is a near miss, at 0.7 m an overtake,
touching a collision (minGapLat 0.6 m, SUMO's default, as the bundled vTypes leave it)."""

import pytest

from aif_sumo.rollout import judge, run_episode
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng
from aif_sumo.sim import Margins, Simulation, VehicleState
from aif_sumo.sim.safety import broken_margin, gap_in_line, lateral_clearance

DEFAULT = Margins(2.5, 0.6)


def _car(vid, s, d, speed=10.0):
    return VehicleState(vid, "object", s, d, s, d, speed, 0.0, 0, 4.5, 1.8, 6.4, 3.2)


def test_the_margins_in_the_road_frame():
    me = _car("ego", 100.0, 4.0)
    assert lateral_clearance(me, _car("o", 102.0, 1.6)) == pytest.approx(0.6)
    assert lateral_clearance(me, _car("o", 110.0, 1.6)) is None  # not alongside
    assert gap_in_line(me, _car("o", 110.0, 4.5)) == (pytest.approx(5.5), "ego")
    assert gap_in_line(me, _car("o", 90.0, 4.5)) == (pytest.approx(5.5), "o")
    margins = {"ego": DEFAULT, "o": DEFAULT}
    assert broken_margin(me, [_car("o", 101.0, 1.9)], margins) == "minGapLat"  # 0.3 m
    assert broken_margin(me, [_car("o", 101.0, 1.3)], margins) is None  # 0.9 m
    assert broken_margin(me, [_car("o", 106.0, 4.0)], margins) == "minGap"  # 1.5 m behind it
    assert broken_margin(me, [_car("o", 92.0, 4.0)], margins) is None  # 3.5 m ahead of it


def test_a_broken_margin_ends_the_episode_as_a_near_miss_before_anything_else():
    scenario = find_scenario("", "single_left")
    states = {"ego": _car("ego", 100.0, 4.0), "obj0": _car("obj0", 60.0, 1.6)}
    assert judge(scenario, states, [], False, 1.0) == "overtake"
    assert judge(scenario, states, [], False, 1.0, "minGapLat") == "near_miss"
    assert judge(scenario, states, [], True, 1.0, "minGapLat") == "off_road"


def _pass_at(clearance_m: float):
    """A driver that moves out beside the object to `clearance_m` and then speeds past."""

    def drive(states):
        me, obj = states["ego"], states["obj0"]
        target_d = obj.d + (me.width + obj.width) / 2 + clearance_m
        speed_d = max(min((target_d - me.d) / 0.2, 1.5), -1.5)
        aside = me.d - obj.d >= (me.width + obj.width) / 2 + clearance_m - 0.05
        return (me.speed_s + 0.4 if aside else min(me.speed_s, obj.speed_s + 1.0)), speed_d

    return drive


@pytest.mark.parametrize(
    "clearance_m, outcome, broken",
    [(0.3, "near_miss", "minGapLat"), (0.7, "overtake", None), (0.0, "collision", None)],
)
def test_a_pass_is_judged_by_its_clearance_in_sumo(clearance_m, outcome, broken):
    scenario = find_scenario("", "single_left")
    with Simulation(scenario, seed=0) as sim:
        start = scenario.sample_start(episode_rng(0, scenario.name, 1))
        episode = run_episode(sim, start, driver=_pass_at(clearance_m))
        assert sim.margins["ego"] == DEFAULT  # read from SUMO: the vType's defaults
    assert (episode.outcome, episode.broken_margin) == (outcome, broken)
