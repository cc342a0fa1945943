"""The oncoming tier: two-way roads in the road frame, oncoming traffic realised from each
episode's seed, what the learner's eyes reach, and the tier's measure (head-on collisions,
the 1 s clearance back in lane); bad input in one line."""

import dataclasses
import math

import numpy as np
import pytest

from aif_sumo import metrics, sight
from aif_sumo.agents.rule import OvertakingRule
from aif_sumo.errors import InputError
from aif_sumo.rollout import Episode, Rollout, run_episode
from aif_sumo.scenario import find_scenario, load_scenario
from aif_sumo.sensing import Sensing
from aif_sumo.sim import Simulation, VehicleState
from aif_sumo.sim.safety import oncoming_time_gap_s, over_centre_line

from .conftest import ROOT

ONCOMING = ROOT / "sumo_scenarios" / "oncoming"
FAMILIES = ("car", "car_dense", "truck", "truck_dense", "column", "winding")


def car(vid, s, d, speed_s=10.0, role=None, length=4.5, width=1.8):
    role = role or ("learner" if vid == "L" else "object")
    return VehicleState(
        vid, role, 0.0, 0.0, s, d, speed_s, 0.0, 0, length, width, 6.4, 3.2, centre_line_m=3.2
    )


HELD_OUT = ROOT / "sumo_scenarios" / "oncoming_held_out"
VARIANTS = tuple(sorted(p.parent.name for p in HELD_OUT.glob("*/*.sumocfg")))


@pytest.mark.parametrize(
    "folder, family", [(ONCOMING, f) for f in FAMILIES] + [(HELD_OUT, f) for f in VARIANTS]
)
def test_every_family_loads_with_its_oncoming_flow_and_sight(folder, family):
    s = find_scenario(folder, family)
    assert [f.route for f in s.oncoming] == ["back"] and s.oncoming[0].rate_per_s > 0
    assert s.sight_m > 0


def test_the_learner_crosses_into_the_opposite_lane_and_back_in_the_road_frame():
    s = find_scenario(ONCOMING, "car")
    with Simulation(s) as sim:
        sim.reset(s.sample_start(np.random.default_rng(0)))
        ds = []
        for k in range(30):  # 2.4 m to the left at 1.5 m/s, held, then back
            sim.drive_learner(5.0, 1.5 if k < 8 else (0.0 if k < 16 else -1.5))
            sim.step()
            me = sim.states()["ego"]
            ds.append((me.d, me.lane))
    assert max(d for d, _ in ds) == pytest.approx(1.6 + 8 * 0.3, abs=0.05)
    assert {lane for _, lane in ds} == {0, 1}  # the opposite lane is lane 1 of the road
    assert ds[-1][0] < 1.6 + 0.1


def test_oncoming_cars_drive_against_the_learner_in_the_opposite_lane():
    s = find_scenario(ONCOMING, "car")
    with Simulation(s) as sim:
        rollout = Rollout(sim, s.sample_start(np.random.default_rng(3)))
        for _ in range(10):
            rollout.advance((10.0, 0.0))
        oncoming = [v for v in rollout.states.values() if v.role == "oncoming"]
    assert oncoming and all(v.speed_s < -5 for v in oncoming)
    assert all(v.d == pytest.approx(4.8, abs=0.1) and v.lane == 1 for v in oncoming)


def test_the_oncoming_traffic_of_an_episode_does_not_depend_on_the_episodes_before_it():
    s = find_scenario(ONCOMING, "car_dense")

    def traffic(sim, seed):
        episode = run_episode(sim, s.sample_start(np.random.default_rng(seed), "expert"))
        return [
            sorted((vid, round(v.s, 6)) for vid, v in states.items() if v.role == "oncoming")
            for _, states in episode.steps
        ]

    with Simulation(s) as sim:
        first = traffic(sim, 5)
    with Simulation(s) as sim:
        traffic(sim, 1)
        again = traffic(sim, 5)
    assert first == again and len(first[0]) > 3


def test_the_states_come_in_the_same_order_whatever_the_processs_hash_seed():
    # the sensor draws its noise per vehicle in the states' order, so an order that moved
    # with Python's string hashing gave the demonstrations other readings in every process
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np\n"
        "from aif_sumo.rollout import run_episode\n"
        "from aif_sumo.scenario import find_scenario\n"
        "from aif_sumo.sim import Simulation\n"
        f"s = find_scenario({str(ONCOMING)!r}, 'car_dense')\n"
        "with Simulation(s) as sim:\n"
        "    e = run_episode(sim, s.sample_start(np.random.default_rng(5), 'expert'))\n"
        "print([list(states) for _, states in e.steps[:50]])\n"
    )
    orders = [
        subprocess.run(
            [sys.executable, "-c", script],
            env={**os.environ, "PYTHONHASHSEED": seed},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for seed in ("1", "2")
    ]
    assert orders[0] == orders[1] and "oncoming" in orders[0]


def test_a_collision_with_an_oncoming_car_is_head_on():
    s = find_scenario(ONCOMING, "car_dense")
    with Simulation(s) as sim:
        # out into the middle of the opposite lane and on, whatever comes
        episode = run_episode(
            sim,
            s.sample_start(np.random.default_rng(5)),
            lambda states: (12.0, float(np.clip((4.8 - states["ego"].d) / 0.2, -1.5, 1.5))),
        )
    assert episode.outcome == "collision" and episode.broken_margin is None
    assert episode.collisions[0].kind == "head-on"


def test_back_in_lane_less_than_1_s_before_an_oncoming_car_is_a_near_miss():
    me, onc = car("L", 0.0, 1.6, 15.0), car("O1", 25.0, 4.8, -15.0, role="oncoming")
    # front to front 20.5 m at 30 m/s closing: 0.68 s
    assert oncoming_time_gap_s(me, [onc]) == pytest.approx(20.5 / 30)
    assert oncoming_time_gap_s(me, [dataclasses.replace(onc, s=-25.0)]) == math.inf  # passed
    assert over_centre_line(car("L", 0.0, 2.4)) and not over_centre_line(car("L", 0.0, 2.2))


def test_the_measure_judges_the_clearance_at_the_step_back_in_lane():
    rollout = Rollout.__new__(Rollout)
    rollout.steps = [
        (0.0, {"L": car("L", 0.0, 2.6, 15.0)}),
        (0.2, {"L": car("L", 3.0, 2.2, 15.0)}),
    ]
    assert rollout._back_in_lane(rollout.steps[-1][1]["L"])
    rollout.steps.append((0.4, {"L": car("L", 6.0, 1.8, 15.0)}))
    assert not rollout._back_in_lane(rollout.steps[-1][1]["L"])  # back a step before


def test_an_aborted_pass_is_counted_with_its_time_out_there_and_its_gaps():
    # out in the opposite lane behind the slow car for 0.4 s, an oncoming car closing, back
    # behind it: one abort; the head-on TTC below 3 s is a conflict, the slow car's 15 s not
    path = [(0.0, 1.6), (0.2, 3.5), (0.4, 3.5), (0.6, 1.6), (0.8, 1.6)]
    steps = [
        (
            t,
            {
                "L": car("L", 10.0 * t, d, 10.0),
                "C": car("C", 20.0 + 9.0 * t, 1.6, 9.0),
                "O": car("O", 60.0 - 10.0 * t, 4.8, -10.0, role="oncoming"),
            },
        )
        for t, d in path
    ]
    m = metrics.episode_metrics(Episode("timeout", 0.8, steps=steps), "L", 2, ("C",))
    assert m["time_in_opposite_s"] == pytest.approx(0.4)
    assert m["aborts"] == 1
    # front to front, at 20 m/s: 51.5 m (2.575 s) out at 0.2 s, 43.5 m at the step back
    assert m["min_oncoming_gap_s"] == pytest.approx(43.5 / 20)
    assert m["ttc_conflicts"] == 1
    peek = [
        (t, {**st, "L": dataclasses.replace(st["L"], d=min(st["L"].d, 2.6))}) for t, st in steps
    ]
    m = metrics.episode_metrics(Episode("timeout", 0.8, steps=peek), "L", 2, ("C",))
    assert m["aborts"] == 0 and m["time_in_opposite_s"] == pytest.approx(0.4)  # a look
    one_way = [
        (t, {k: dataclasses.replace(v, centre_line_m=math.inf) for k, v in states.items()})
        for t, states in steps
    ]
    m = metrics.episode_metrics(Episode("timeout", 0.8, steps=one_way), "L", 2, ("C",))
    assert m["time_in_opposite_s"] is m["aborts"] is m["min_oncoming_gap_s"] is None


def test_a_truck_ahead_hides_an_oncoming_car_until_the_learner_pulls_out():
    truck = car("T", 20.0, 1.6, 8.0, length=12.0, width=2.5)  # s 14..26, d 0.35..2.85
    oncoming = car("O1", 150.0, 4.8, -15.0, role="oncoming")
    behind = car("L", 0.0, 1.6)  # eye (2.25, 1.6): every sight line to O1 crosses the truck
    states = {"L": behind, "T": truck, "O1": oncoming}
    assert set(sight.seen(states, 400.0)) == {"L", "T"}
    out = car("L", 0.0, 3.0)  # eye at d 3.0, past the truck's left edge
    assert set(sight.seen({**states, "L": out}, 400.0)) == {"L", "T", "O1"}
    assert set(sight.seen({**states, "L": out}, 100.0)) == {"L", "T"}  # beyond sight


def test_how_far_ahead_the_opposite_lane_is_seen_past_a_truck():
    truck = car("T", 20.0, 1.6, 8.0, length=12.0, width=2.5)
    # the eye at (2.25, 1.6), the lane's middle at d 4.8: the truck's near corner (14,
    # 2.85) hides the lane from u_hi = 1.25 / 3.2 of the way on: x >= 11.75 / 0.390625
    seen = sight.seen({"L": car("L", 0.0, 1.6), "T": truck}, 400.0)
    assert seen["L"].clear_ahead_m == pytest.approx(11.75 / (1.25 / 3.2))
    # an eye past the truck's edge sees as far as its sight
    assert sight.seen({"L": car("L", 0.0, 3.0), "T": truck}, 400.0)["L"].clear_ahead_m == 400.0


def test_a_sight_line_crosses_a_box_only_through_it():
    box = (10.0, 20.0, 0.0, 2.0)
    assert sight.crosses((0.0, 1.0), (30.0, 1.0), box)
    assert not sight.crosses((0.0, 3.0), (30.0, 3.0), box)  # beside it
    assert not sight.crosses((0.0, 1.0), (8.0, 1.0), box)  # short of it
    assert sight.crosses((0.0, -1.0), (30.0, 3.0), box)  # diagonally through


def test_the_rule_pulls_out_to_look_and_passes_only_on_a_gap_it_sees():
    rule = OvertakingRule(lateral_mps=1.5, reading_share=1.0)
    rule.begin("L", ["T"], np.random.default_rng(0))
    truck = car("T", 30.0, 1.6, 7.0, length=12.0, width=2.5)
    me = dataclasses.replace(car("L", 0.0, 1.6, 7.0), clear_ahead_m=30.0)
    _, speed_d = rule.act({"L": me, "T": truck})
    assert speed_d > 0  # it cannot see: it moves out to look, not to pass
    rule.act({"L": me, "T": truck})
    assert not rule.passing
    me = dataclasses.replace(me, d=2.8, clear_ahead_m=400.0)  # it sees the lane is empty
    rule.act({"L": me, "T": truck})
    assert rule.passing
    oncoming = car("O1", 120.0, 4.8, -15.0, role="oncoming")
    rule.act({"L": me, "T": truck, "O1": oncoming})
    assert not rule.passing  # a car 120 m away leaves no room for the pass: it waits


def _rou(tmp_path, edit):
    src = ONCOMING / "car"
    (tmp_path / "car").mkdir()
    (tmp_path / "networks").symlink_to(ONCOMING / "networks")
    (tmp_path / "car" / "car.sumocfg").write_text((src / "car.sumocfg").read_text())
    text = edit((src / "car.rou.xml").read_text())
    (tmp_path / "car" / "car.rou.xml").write_text(text)
    return tmp_path / "car" / "car.sumocfg"


def test_a_sight_distance_of_zero_is_refused_in_one_line(tmp_path):
    cfg = _rou(
        tmp_path, lambda t: t.replace('"aif.sight_m" value="400"', '"aif.sight_m" value="0"')
    )
    with pytest.raises(
        InputError, match=r"car.rou.xml:\d+: vehicle 'ego' aif.sight_m = '0': expected a number > 0"
    ):
        load_scenario(cfg)


def test_a_density_below_zero_is_refused_in_one_line(tmp_path):
    cfg = _rou(tmp_path, lambda t: t.replace('vehsPerHour="300"', 'vehsPerHour="-5"'))
    with pytest.raises(InputError, match=r"flow 'oncoming' rate '-5': expected .* >= 0"):
        load_scenario(cfg)


def test_oncoming_traffic_on_a_road_without_an_opposite_lane_is_refused_in_one_line(tmp_path):
    paper = ROOT / "sumo_scenarios" / "paper" / "networks" / "two_lane.net.xml"
    cfg = _rou(tmp_path, lambda t: t)
    cfg.write_text(cfg.read_text().replace("../networks/two_way.net.xml", str(paper)))
    (tmp_path / "car" / "car.rou.xml").write_text(
        (tmp_path / "car" / "car.rou.xml").read_text().replace('edges="-road"', 'edges="road"')
    )
    with pytest.raises(InputError, match="has no opposite lane .*netconvert --opposites.guess"):
        load_scenario(cfg)


def test_the_world_sensor_sees_as_the_scenario_says_on_a_two_way_road_only():
    from aif_sumo.config import load_config

    config = load_config(ROOT / "pipelines" / "paper.toml")
    assert Sensing.of(config, find_scenario(ONCOMING, "winding"), True).sight_m == 250.0
    assert Sensing.of(config, find_scenario("", "single_left"), True).sight_m is None


def test_the_expert_demonstrates_passes_through_the_opposite_lane_judged_by_the_tier():
    # SUMO's driver (lcOpposite) passes out in the oncoming traffic's lane and back; the
    # demonstrations offline keeps are its overtakes, which the tier's measure judged safe
    from aif_sumo import expert
    from aif_sumo.seeds import episode_rng

    scenario = load_scenario(ONCOMING / "car" / "car.sumocfg")
    learner = scenario.learner.id
    outcomes = []
    with Simulation(scenario) as sim:
        for seed in range(8):
            episode = expert.demonstrate(sim, episode_rng(0, "car", seed))
            outcomes.append(episode.outcome)
            if episode.outcome != "overtake":
                continue
            path = [states[learner] for _, states in episode.steps if learner in states]
            assert max(v.d for v in path) > path[0].centre_line_m  # its centre out there
            assert not over_centre_line(path[-1])  # and back in its own lane
            oncoming = {
                vid for _, st in episode.steps for vid, v in st.items() if v.role == "oncoming"
            }
            assert oncoming  # against traffic
    assert "overtake" in outcomes


# --- every learner's view of a two-way road ------------------------------------------------


def test_every_learner_sees_the_nearest_oncoming_car_not_yet_past_and_how_far_it_sees():
    from aif_sumo import observation

    me = dataclasses.replace(car("L", 100.0, 1.6), clear_ahead_m=250.0)
    slow = car("O", 120.0, 1.6, speed_s=8.0)
    past = car("p", 90.0, 4.8, speed_s=-15.0, role="oncoming")  # its near end behind me's rear
    near = car("n", 300.0, 4.8, speed_s=-15.0, role="oncoming")
    far = car("f", 500.0, 4.8, speed_s=-20.0, role="oncoming")
    v = observation.vector(me, [slow], [far, past, near])
    assert len(v) == observation.size(1, two_way=True) == observation.size(1) + 5
    assert v[: observation.size(1)] == pytest.approx(observation.vector(me, [slow]))
    assert v[-5:] == pytest.approx([200.0, 3.2, -25.0, 0.0, 250.0])
    # none seen: the car's part all zeros; unlimited sight reads as the cap
    blind = dataclasses.replace(me, clear_ahead_m=math.inf)
    assert observation.vector(blind, [slow], [past])[-5:] == pytest.approx(
        [0, 0, 0, 0, observation.SIGHT_CAP_M]
    )
    # a one-way road's view has no such part, whatever the states hold
    one_way = dataclasses.replace(me, centre_line_m=math.inf)
    states = {"L": one_way, "O": slow, "n": near}
    assert len(observation.view(states, "L", ["O"])) == observation.size(1)
    assert len(observation.view({**states, "L": me}, "L", ["O"])) == observation.size(1, True)


def test_the_tabular_key_of_a_two_way_road_bins_the_time_to_meet_and_the_sight():
    from aif_sumo.agents.baselines.tabular import bins, discretise, state_of

    me = dataclasses.replace(car("L", 100.0, 1.6), clear_ahead_m=250.0)
    slow = car("O", 120.0, 1.6, speed_s=8.0)
    near = car("n", 300.0, 4.8, speed_s=-15.0, role="oncoming")
    # front to front 200 - 4.5 = 195.5 m closing at 25 m/s: 7.8 s, in the bin 6-9 s; 250 m
    # of sight in the bin 200-300 m
    key = state_of({"L": me, "O": slow, "n": near}, "L", ["O"])
    assert key[:-2] == discretise(me, [slow]) and key[-2:] == (2, 2)
    assert len(key) == len(bins(1, two_way=True)) == len(bins(1)) + 2
    assert state_of({"L": me, "O": slow}, "L", ["O"])[-2:] == (5, 2)  # none seen: the last bin
    # the key's car is the vector's: one alongside, its centre just behind, meets it now
    alongside = car("a", 99.0, 4.8, speed_s=-15.0, role="oncoming")
    assert state_of({"L": me, "O": slow, "a": alongside, "n": near}, "L", ["O"])[-2] == 0


def test_irl_reads_a_two_way_roads_keys_with_their_oncoming_bins():
    from aif_sumo.agents.baselines.irl import ENDINGS, MaxEntIRL
    from aif_sumo.agents.baselines.tabular import TabularParams, bins
    from aif_sumo.config import Config

    irl = MaxEntIRL(1, TabularParams.from_config(Config()))
    one_way, two_way = (0, 1, 2, 3, 1), (0, 1, 2, 3, 1, 4, 2)
    assert irl.features([one_way]).shape == (1, sum(bins(1)) + len(ENDINGS))
    phi = irl.features([two_way, "overtake"])
    assert phi.shape == (2, sum(bins(1, two_way=True)) + len(ENDINGS))
    assert phi[0].sum() == len(two_way) and phi[1].sum() == 1


def test_irl_reads_sumos_drivers_demonstrations_as_the_learners_eyes_see_them():
    from aif_sumo import expert
    from aif_sumo.seeds import episode_rng
    from aif_sumo.stages.baselines import as_compass

    scenario = load_scenario(ONCOMING / "truck" / "truck.sumocfg")
    with Simulation(scenario) as sim:
        episode = expert.demonstrate(sim, episode_rng(0, "truck", 1))
    seen = as_compass(episode, scenario)
    # without eyes the sight bin is the cap's; behind the truck the learner sees less
    assert {k[-1] for k in seen.states} - {3} and len(seen.states[0]) == 7


def test_the_gym_environment_of_a_two_way_road_passes_gymnasiums_checks():
    from gymnasium.utils.env_checker import check_env

    from aif_sumo import observation
    from aif_sumo.config import Config, RunConfig
    from aif_sumo.gym import OvertakeEnv

    config = Config(run=RunConfig(scenarios_dir=str(ONCOMING)))
    env = OvertakeEnv("truck", config)
    try:
        assert env.scenario.two_way and not find_scenario("", "single_left").two_way
        check_env(env, skip_render_check=True)
        obs, _ = env.reset(seed=1)
        assert obs.shape == (observation.size(1, two_way=True),)
        assert 0 < obs[-1] <= env.scenario.sight_m  # how far it sees past the truck
    finally:
        env.close()


def test_behaviour_cloning_learns_from_the_demonstrations_as_the_learners_eyes_see_them(tmp_path):
    # SUMO's driver sees past the truck; the clone is fitted on what the learner would see
    import pyarrow.parquet as pq

    from aif_sumo import observation
    from aif_sumo.agents.baselines.behaviour_cloning import examples
    from aif_sumo.config import Config, DemosConfig, RunConfig
    from aif_sumo.stages import demos

    config = Config(
        run=RunConfig(name="tier", results_dir=str(tmp_path), scenarios_dir=str(ONCOMING)),
        demos=DemosConfig(scenarios=("truck",), per_scenario=2, min_overtake_share=0.0),
    )
    demos.run(config)
    rows = pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()
    one = rows[rows.demo == 0]
    sight_m = find_scenario(ONCOMING, "truck").sight_m
    seen, _, n = examples(one, sight_m)
    everything, actions, _ = examples(one)
    assert n == 1 and seen.shape == everything.shape == (len(actions), observation.size(1, True))
    assert (seen[:, -1] < everything[:, -1]).any()  # the truck hides some of the road
    hidden = (seen[:, -5] == 0) & (everything[:, -5] != 0)
    assert hidden.any()  # and an oncoming car SUMO's driver saw


@pytest.mark.slow  # it trains DQN and PPO (the rl extra)
def test_every_method_trains_and_plays_on_the_tier_through_the_stages(tmp_path):
    # the tier's own demonstrations, offline models and training, then eval: every method's
    # rows, the oncoming traffic measured in them
    import pandas as pd

    from aif_sumo.config import (
        Config,
        DemosConfig,
        EvalConfig,
        ProtocolConfig,
        RunConfig,
    )
    from aif_sumo.stages import STAGES

    config = Config(
        run=RunConfig(name="tier", results_dir=str(tmp_path), scenarios_dir=str(ONCOMING)),
        demos=DemosConfig(scenarios=("truck", "column"), per_scenario=3, min_overtake_share=0.0),
        protocol=ProtocolConfig(scenarios=("truck", "column"), start_positions=4, attempts=1),
        eval=EvalConfig(scenarios=("truck", "column"), episodes=1),
    )
    config = dataclasses.replace(config, run=dataclasses.replace(config.run, training_seeds=1))
    for stage in ("demos", "offline", "online", "baselines", "eval"):
        STAGES[stage].run(config)
    df = pd.read_parquet(config.run_dir / "eval" / "episodes.parquet")
    assert set(df.method) == set(config.eval.methods)
    assert df.groupby("method").scenario.nunique().eq(2).all()
    assert df.min_oncoming_gap_s.notna().any()  # the tier's columns, measured


def test_how_hard_says_where_sumos_driver_is_no_ceiling():
    import pandas as pd

    from aif_sumo.stages.report import difficulty

    df = pd.DataFrame(
        {
            "method": ["rule", "sumo", "rule", "sumo"],
            "scenario": ["truck", "truck", "winding", "winding"],
            "overtake_pct": [95.5, 72.0, 48.0, 97.5],
        }
    )
    lines = difficulty(df)
    assert "| truck | 95.50 | 72.00 |" in lines
    assert (
        lines[-1]
        == "SUMO's driver passes safely less often than the rule in truck: there it is no ceiling."
    )


def test_a_method_that_trains_nothing_plays_as_many_episodes_as_a_trained_ones_runs():
    # the tier's eval lists dqn and ppo, which exist only with the optional extra
    pytest.importorskip("stable_baselines3", reason="the optional extra aif_sumo[rl] is needed")
    from aif_sumo import plan
    from aif_sumo.config import load_config

    config = load_config(ROOT / "pipelines" / "oncoming.toml")
    seeds = {}
    for t in plan.tasks(config, "eval"):
        seeds.setdefault(t.params["method"], set()).add(len(t.params["seeds"]))
    assert seeds["rule"] == seeds["sumo"] == {200}
    assert seeds["afp"] == seeds["ppo"] == {40} and config.run.training_seeds * 40 == 200


def test_a_route_two_way_on_some_edges_only_is_refused_in_one_line(tmp_path):
    # a view keeps its size over an episode: a road is two-way all along or not at all
    import re
    import subprocess
    from pathlib import Path

    from aif_sumo.sim import sumo_binary

    net = tmp_path / "networks"
    net.mkdir()
    (net / "n.nod.xml").write_text(
        '<nodes><node id="w" x="0" y="0"/><node id="m" x="800" y="0"/>'
        '<node id="e" x="1600" y="0"/></nodes>'
    )
    (net / "n.edg.xml").write_text(
        '<edges><edge id="a" from="w" to="m" numLanes="1" width="3.2"/>'
        '<edge id="-a" from="m" to="w" numLanes="1" width="3.2"/>'
        '<edge id="b" from="m" to="e" numLanes="1" width="3.2"/></edges>'
    )
    subprocess.run(
        [Path(sumo_binary()).with_name("netconvert"), "-n", net / "n.nod.xml"]
        + ["-e", net / "n.edg.xml"]
        + ["--opposites.guess", "--no-turnarounds", "-o", net / "two_way.net.xml"],
        check=True,
        capture_output=True,
    )
    (tmp_path / "car").mkdir()
    (tmp_path / "car" / "car.sumocfg").write_text((ONCOMING / "car" / "car.sumocfg").read_text())
    rou = (ONCOMING / "car" / "car.rou.xml").read_text().replace('edges="road"', 'edges="a b"')
    rou = re.sub(r"<flow [^>]*>.*?</flow>|<flow [^>]*/>", "", rou, flags=re.S)
    (tmp_path / "car" / "car.rou.xml").write_text(rou.replace('edges="-road"', 'edges="-a"'))
    with pytest.raises(
        InputError, match=r"route 'ahead' has an opposite lane on some edges only \(not on b\)"
    ) as e:
        load_scenario(tmp_path / "car" / "car.sumocfg")
    assert "\n" not in str(e.value)


PAPER_NETS = ROOT / "sumo_scenarios" / "paper" / "networks"


def test_a_training_run_of_one_way_and_two_way_roads_is_refused_in_one_line(tmp_path):
    from aif_sumo import plan
    from aif_sumo.config import Config, ProtocolConfig, RunConfig

    both = tmp_path / "both"
    both.mkdir()
    for folder, family in ((ROOT / "sumo_scenarios" / "paper", "single_left"), (ONCOMING, "car")):
        (both / family).symlink_to(folder / family)
    (both / "networks").mkdir()  # the tier's networks and the paper's
    for net in [*(ONCOMING / "networks").glob("*.net.xml"), PAPER_NETS / "two_lane.net.xml"]:
        (both / "networks" / net.name).symlink_to(net)
    config = Config(
        run=RunConfig(scenarios_dir=str(both)),
        protocol=ProtocolConfig(scenarios=("single_left", "car")),
    )
    with pytest.raises(InputError, match=r"\[protocol\] scenarios mixes one-way and two-way"):
        plan.tasks(config, "baselines")


def test_offline_learns_what_the_demonstrations_show_of_the_oncoming_traffic(tmp_path):
    # the density and speed AFP's belief over the cars it cannot see starts from
    import pyarrow.parquet as pq

    from aif_sumo.config import Config, DemosConfig, RunConfig
    from aif_sumo.models.situation import PRIOR_AHEAD_M, offline_models
    from aif_sumo.stages import demos, offline

    config = Config(
        run=RunConfig(name="tier", results_dir=str(tmp_path), scenarios_dir=str(ONCOMING)),
        demos=DemosConfig(scenarios=("car",), per_scenario=3, min_overtake_share=0.0),
    )
    demos.run(config)
    offline.run(config)
    prior = offline_models(config.run_dir)[1].oncoming
    rows = pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()
    outcomes = pq.read_table(config.run_dir / "demos" / "outcomes.parquet").to_pandas()
    kept = outcomes[outcomes.outcome == "overtake"].demo
    rows = rows[rows.demo.isin(kept)]
    cars = rows[rows.role == "oncoming"]
    assert prior.speed_mps == pytest.approx(cars.speed_s.mean()) and prior.speed_mps < -10
    assert 0 < prior.density_per_m < 300 / 3600 / 10  # 300 an hour, none slower than 10 m/s
    assert PRIOR_AHEAD_M == 500.0
    # a one-way road's model has none
    assert offline_models(ROOT / "results" / "paper")[1].oncoming is None
