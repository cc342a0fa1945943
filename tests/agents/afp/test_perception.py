"""The room the agent perceives: to the edges of the lanes an overtake needs, on any road."""

import numpy as np
import pytest

from aif_sumo.agents.afp import perception

LANE_M = 3.2


def _room(me_d, object_d, lanes, ds=20.0):
    seen = np.array([[0.0, me_d], [ds, object_d]])
    z, _ = perception.relative(seen, np.array([lanes * LANE_M, LANE_M]))
    return tuple(np.round(z[-2:], 6))


def test_a_two_lane_road_is_itself():
    for d in (0.9, 1.6, 3.0, 4.8, 5.5):
        road = np.round((min(d, 4.8), min(2 * LANE_M - d, 4.8)), 6)
        assert _room(d, 1.6, 2) == tuple(road)


def test_the_middle_lane_of_three_passing_the_right_lane_reads_as_the_passing_lane_of_two():
    assert _room(4.8, 1.6, 3) == _room(4.8, 1.6, 2) == (4.8, 1.6)
    # behind the car, in its lane by the edge: the lane beside it is the room to pass in
    assert _room(1.6, 1.6, 3) == _room(1.6, 1.6, 2) == (1.6, 4.8)


def test_sharing_a_middle_lane_with_the_car_leaves_room_on_both_sides():
    assert _room(8.0, 8.0, 4) == (4.8, 4.8)


def test_the_object_nearest_along_the_road_sets_the_lanes():
    seen = np.array([[0.0, 4.8], [60.0, 8.0], [-5.0, 1.6]])  # far ahead on the left, just behind
    z, _ = perception.relative(seen, np.array([3 * LANE_M, LANE_M]))
    assert tuple(np.round(z[-2:], 6)) == (4.8, 1.6)


def test_every_learner_sees_the_room_the_agent_perceives():
    # the baselines' view (observation.vector, the tabular key) and AFP's alike, on a road
    # of three lanes and of four
    from aif_sumo import observation
    from aif_sumo.sim import VehicleState

    def car(vid, s, d, lanes):
        return VehicleState(vid, "x", 0, 0, s, d, 10.0, 0.0, 0, 4.5, 1.8, lanes * LANE_M, LANE_M)

    for me_d, object_d, lanes in ((4.8, 1.6, 3), (1.6, 1.6, 3), (8.0, 8.0, 4)):
        me, o = car("L", 0.0, me_d, lanes), car("O", 20.0, object_d, lanes)
        assert tuple(np.round(observation.passing_room(me, [o]), 6)) == _room(me_d, object_d, lanes)
        assert tuple(np.round(observation.vector(me, [o])[-2:], 6)) == _room(me_d, object_d, lanes)
    # the road's own edges stay what a move off the road is judged by
    assert observation.room_of(car("L", 0.0, 4.8, 3)) == pytest.approx((4.8, 4.8))
