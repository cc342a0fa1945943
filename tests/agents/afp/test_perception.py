"""The room the agent perceives: to the edges of the lanes an overtake needs, on any road."""

import numpy as np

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
