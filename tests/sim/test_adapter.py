import dataclasses

import pytest

from aif_sumo.errors import SimulationError
from aif_sumo.rollout import run_episode
from aif_sumo.scenario import VehicleStart, find_scenario, load_scenario
from aif_sumo.seeds import episode_rng
from aif_sumo.sim import Simulation
from aif_sumo.sim.collision import footprint_kind

from ..conftest import DATA, SCENARIOS

CRASH = DATA / "crash" / "crash.sumocfg"


@pytest.fixture
def crash():
    return load_scenario(CRASH)


def _start(vid, vtype, lane, pos_m, speed_mps):
    return VehicleStart(vid, vtype, "ahead", lane, pos_m, speed_mps)


def test_default_backend_really_is_libsumo(crash):
    # traci falls back to its socket client silently when libsumo fails to import.
    with Simulation(crash) as sim:
        assert sim.backend == "libsumo"
        assert sim.api.__name__ == "libsumo"


def test_a_second_libsumo_simulation_is_refused(crash):
    with Simulation(crash) as first:
        with pytest.raises(SimulationError, match="already running in this process"):
            Simulation(crash)
        first.step()  # the first one is untouched
        assert first.time_s == pytest.approx(0.2)
    with Simulation(crash):  # and once closed, a new one may start
        pass


def test_rear_end_is_detected(crash):
    with Simulation(crash) as sim:
        sim.reset([_start("ego", "learner", 0, 20, 15), _start("obj0", "object", 0, 50, 5)])
        found = []
        for _ in range(40):
            sim.drive_learner(15.0, 0.0)
            sim.step()
            found = sim.collisions()
            if found:
                break
        assert [(c.a, c.b, c.kind) for c in found] == [("ego", "obj0", "rear-end")]
        assert found[0].source == "sumo"


def test_side_swipe_is_detected(crash):
    with Simulation(crash) as sim:
        sim.reset([_start("ego", "learner", 1, 40, 7), _start("obj0", "object", 0, 40, 7)])
        found = []
        for _ in range(20):
            sim.drive_learner(7.0, -1.5)  # straight into the object's side
            sim.step()
            found = sim.collisions()
            if found:
                break
        assert [(c.a, c.b, c.kind) for c in found] == [("ego", "obj0", "side-swipe")]
        assert not sim.learner_off_road


def test_footprint_overlap_is_classified_by_the_shallower_penetration():
    # 4.5 m long, 1.8 m wide cars: half-sums 4.5 and 1.8
    assert footprint_kind(4.0, 0.0, 4.5, 1.8) == "rear-end"
    assert footprint_kind(1.0, 1.6, 4.5, 1.8) == "side-swipe"
    assert footprint_kind(4.6, 0.0, 4.5, 1.8) is None
    assert footprint_kind(0.0, 1.9, 4.5, 1.8) is None


def test_steering_off_the_road_ends_the_episode(crash):
    with Simulation(crash) as sim:
        starts = [_start("ego", "learner", 1, 20, 10), _start("obj0", "object", 0, 200, 5)]
        episode = run_episode(sim, starts, driver=lambda states: (10.0, 2.0))
        assert episode.outcome == "off_road"
        assert episode.duration_s < 3


def test_learner_follows_the_road_frame_velocity_within_its_vtypes_limits(crash):
    # the crash learner vType sets no accel or decel: SUMO's passenger defaults, 2.6 and
    # 4.5 m/s², which SUMO's own driver of that type keeps too
    with Simulation(crash) as sim:
        sim.reset([_start("ego", "learner", 0, 20, 10), _start("obj0", "object", 1, 200, 5)])
        before = sim.states()["ego"]
        speeds = []
        for _ in range(5):
            sim.drive_learner(12.0, 1.0)  # 2 m/s faster at once: 10 m/s² asked
            sim.step()
            speeds.append(sim.states()["ego"].speed_s)
        assert speeds == pytest.approx([10.52, 11.04, 11.56, 12.0, 12.0])
        after = sim.states()["ego"]
        assert after.d - before.d == pytest.approx(5 * 0.2 * 1.0, abs=1e-6)
        assert after.s - before.s == pytest.approx(0.2 * sum(speeds), abs=1e-6)
        sim.drive_learner(0.0, 5.0)  # a stop and 5 m/s across: 4.5 m/s² and maxSpeedLat 3
        sim.step()
        last = sim.states()["ego"]
        assert last.speed_s == pytest.approx(12.0 - 4.5 * 0.2)
        assert last.d - after.d == pytest.approx(3.0 * 0.2, abs=1e-6)


def test_road_frame_state_of_every_vehicle(crash):
    with Simulation(crash) as sim:
        sim.reset([_start("ego", "learner", 0, 20, 10), _start("obj0", "object", 1, 60, 5)])
        states = sim.states()
        ego, obj = states["ego"], states["obj0"]
        # s is the centre (front bumper 20 m, length 4.5 m); d from the right edge, lanes 3.2 m
        assert (ego.s, ego.d, ego.lane) == pytest.approx((17.75, 1.6, 0))
        assert (obj.s, obj.d, obj.lane) == pytest.approx((57.75, 4.8, 1))
        assert (ego.speed_s, obj.speed_s) == pytest.approx((10, 5))
        assert (ego.role, obj.role) == ("learner", "object")


def _rows(backend, scenario, seed):
    with Simulation(scenario, backend=backend) as sim:
        starts = scenario.sample_start(episode_rng(0, scenario.name, seed), driver="expert")
        episode = run_episode(sim, starts)
    return episode.outcome, [
        (t, [dataclasses.astuple(v) for v in states.values()]) for t, states in episode.steps
    ]


def test_traci_backend_gives_the_same_episode_as_libsumo():
    scenario = find_scenario(SCENARIOS, "single_left")
    with Simulation(scenario, backend="traci") as sim:
        assert sim.api.__class__.__name__ == "Connection"
    fast, slow = _rows("libsumo", scenario, 2), _rows("traci", scenario, 2)
    assert fast[0] == "overtake"
    assert fast == slow


def test_traci_reports_a_sumo_that_cannot_start(tmp_path):
    scenario = dataclasses.replace(load_scenario(CRASH), sumocfg=tmp_path / "gone.sumocfg")
    with pytest.raises(SimulationError, match="gone.sumocfg: SUMO did not start"):
        Simulation(scenario, backend="traci")


def test_an_episode_does_not_depend_on_the_episodes_before_it():
    # SUMO's driver on the same start, first in a fresh SUMO and after the 259 episodes
    # before it in a test run (SUMO's own per-vehicle draws once made this one differ)
    scenario, seed = find_scenario(SCENARIOS, "multi_left"), 2022

    def trace(episode):
        return [(t, v.s, v.d, v.speed_s) for t, states in episode.steps for v in states.values()]

    def expert(sim, k):
        return run_episode(
            sim, scenario.sample_start(episode_rng(seed, scenario.name, k), "expert")
        )

    with Simulation(scenario, seed=seed) as sim:
        fresh = trace(expert(sim, 519))
    with Simulation(scenario, seed=seed) as sim:
        for k in range(1, 519, 2):
            expert(sim, k)
        assert trace(expert(sim, 519)) == fresh


def test_a_vehicle_vanishing_mid_episode_is_an_error_episode_and_the_next_one_runs():
    scenario = find_scenario(SCENARIOS, "single_left")
    start = scenario.sample_start(episode_rng(0, scenario.name, 1), "expert")
    with Simulation(scenario) as sim:
        clean = run_episode(sim, start)
        steps = 0

        def vanish(states):  # SUMO loses the object on the fourth step
            nonlocal steps
            steps += 1
            if steps == 4:
                sim.api.vehicle.remove("obj0")
            me = states[scenario.learner.id]
            return me.speed_s, 0.0

        broken = run_episode(sim, scenario.sample_start(episode_rng(0, scenario.name, 1)), vanish)
        assert broken.outcome == "error" and len(broken.steps) == 4
        assert "obj0 left the simulation at" in broken.error
        after = run_episode(sim, start)  # the same SUMO goes on as if nothing had happened
    assert after.outcome == clean.outcome == "overtake" and after.steps == clean.steps


def test_the_limits_give_the_nearest_velocity_a_step_can_reach():
    from aif_sumo.sim.adapter import Limits

    limits = Limits(accel_mps2=3.0, decel_mps2=6.0, max_speed_mps=15.0, max_speed_lat_mps=1.0)
    assert limits.velocity(10.0, 20.0, 0.5, 0.2) == pytest.approx((10.6, 0.5))  # accel
    assert limits.velocity(10.0, 0.0, -3.0, 0.2) == pytest.approx((8.8, -1.0))  # decel, lat
    assert limits.velocity(14.9, 20.0, 0.0, 0.2) == pytest.approx((15.0, 0.0))  # maxSpeed
    assert limits.velocity(0.5, 0.0, 0.0, 0.2) == pytest.approx((0.0, 0.0))  # no reversing
    # above maxSpeed (a start faster than the vType): slowing down as fast as it may
    assert limits.velocity(18.0, 18.0, 0.0, 0.2) == pytest.approx((16.8, 0.0))
