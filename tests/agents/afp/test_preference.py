"""The risk term of the expected free energy: known answers on hand-made situations."""

import numpy as np
import pytest

from aif_sumo.agents.afp import preference
from aif_sumo.sim import VehicleState

DT_S, STEPS = 0.2, 5  # a second ahead
CAR = dict(
    half_length=np.array([4.5]),
    half_width=np.array([1.8]),
    gap_ahead=2.5,
    gap_behind=np.array([2.5]),
    gap_lat=0.6,
    edge_m=0.9,
)
FREE = (np.inf, np.inf)  # no lane centre stops the move across


def _risk(z_tilde, own, velocity, stops=FREE):
    return preference.risk(
        np.array(z_tilde, float),
        np.array(own, float),
        np.array(velocity, float),
        *CAR.values(),
        np.array(stops, float),
        1.0,
        DT_S,
        STEPS,
    )


def test_closing_in_line_breaks_min_gap_once_the_gap_falls_below_it():
    # an object 10 m ahead in the lane at 5 m/s, the learner at 10: the gap 5.5 m shrinks by
    # 1 m a step and falls below minGap (2.5 m) at 0.8 s and 1.0 s
    ahead = [10.0, 0.0, -5.0, 0.0, 4.8, 4.8]
    assert _risk(ahead, (10.0, 0.0), (10.0, 0.0)) == 2
    assert _risk(ahead, (10.0, 0.0), (5.0, 0.0)) == 0  # matching its speed keeps the gap
    # moving out at 2 m/s: in line at 0.8 s (1.6 m across, less than the half widths' 1.8)
    assert _risk(ahead, (10.0, 0.0), (10.0, 2.0)) == 1


def test_alongside_the_lateral_gap_must_keep_min_gap_lat():
    beside = [0.0, 2.6, 0.0, 0.0, 4.8, 4.8]  # 0.8 m of lateral gap, alongside
    assert _risk(beside, (10.0, 0.0), (10.0, 0.0)) == 0
    # drifting towards it at 0.5 m/s: below 0.6 m from 0.4 s on
    assert _risk(beside, (10.0, 0.0), (10.0, 0.5)) == 4


def test_the_body_must_stay_on_the_road():
    far = [-30.0, 0.0, 0.0, 0.0, 1.0, 4.8]  # the object well behind; 1 m of room on the right
    assert _risk(far, (10.0, 0.0), (10.0, 0.0)) == 0
    assert _risk(far, (10.0, 0.0), (10.0, -1.0)) == 5  # the half width over the edge at once


def test_a_move_across_ends_on_the_next_lane_centre():
    # 1.1 m of room on the left: 0.2 m from the half width; moving left at 1 m/s breaks from
    # 0.4 s on if the move is held, never if it ends on the lane's centre 0.15 m away
    near_edge = [-30.0, 0.0, 0.0, 0.0, 4.8, 1.1]
    assert _risk(near_edge, (10.0, 0.0), (10.0, 1.0)) == 4
    assert _risk(near_edge, (10.0, 0.0), (10.0, 1.0), stops=(np.inf, 0.15)) == 0
    # a car alongside in the next lane: a move that ends on its own lane's centre keeps the
    # lateral gap (0.8 m), one held on does not
    beside = [0.0, 2.6, 0.0, 0.0, 4.8, 4.8]
    assert _risk(beside, (10.0, 0.0), (10.0, 0.5), stops=(np.inf, 3.6)) == 4
    assert _risk(beside, (10.0, 0.0), (10.0, 0.5), stops=(np.inf, 0.1)) == 0


def test_a_move_across_lasts_a_whole_step_however_near_the_centre():
    # 0.07 m right of its lane's centre, a car alongside 2.6 m to the left (0.8 m of gap):
    # a command holds for the step, so moving left at 1.5 m/s goes 0.3 m across, past the
    # centre, and the gap is 0.5 m from the first step on
    beside = [0.0, 2.6, 0.0, 0.0, 4.8, 4.8]
    assert _risk(beside, (10.0, 0.0), (10.0, 1.5), stops=(np.inf, 0.07)) == STEPS
    assert _risk(beside, (10.0, 0.0), (10.0, 0.3), stops=(np.inf, 0.07)) == 0  # 0.06 m


def _state(d, road_width_m=7.2, lane_width_m=3.6):
    return VehicleState(
        "ego", "learner", 0.0, 0.0, 0.0, d, 10.0, 0.0, 0, 4.5, 1.8, road_width_m, lane_width_m
    )


def test_the_stops_are_the_next_lane_centres_each_way():
    assert np.allclose(preference.lane_stops(_state(1.8)), (np.inf, 3.6))  # on the right lane's
    assert np.allclose(preference.lane_stops(_state(5.4)), (3.6, np.inf))  # on the left lane's
    # half a metre right of the right lane's centre: its own centre to the left, none right
    assert np.allclose(preference.lane_stops(_state(1.3)), (np.inf, 0.5))
    assert np.allclose(preference.lane_stops(_state(3.0)), (1.2, 2.4))  # between the lanes
    assert np.allclose(preference.lane_stops(_state(1.82)), (np.inf, 3.58))  # on it, nearly


def test_with_the_line_stop_a_move_out_stops_first_at_the_centre_line():
    from dataclasses import replace

    two_way = replace(_state(1.8), centre_line_m=3.6)  # its side 0.9 m from the line
    assert np.allclose(preference.lane_stops(two_way), (np.inf, 3.6))
    assert np.allclose(preference.lane_stops(two_way, at_line=True), (np.inf, 0.9))
    # on the line already, or over it: on to the opposite lane's centre
    on_line = replace(_state(2.7), centre_line_m=3.6)
    assert np.allclose(preference.lane_stops(on_line, at_line=True), (0.9, 2.7))
    # a one-way road has no line to stop at
    assert np.allclose(preference.lane_stops(_state(1.8), at_line=True), (np.inf, 3.6))


def test_the_choice_is_the_rows_unless_a_break_is_predicted():
    log_p = np.log([0.6, 0.3, 0.1])
    assert preference.choose(log_p, np.zeros(3)) == 0
    assert preference.choose(log_p, 4.0 * np.array([2.0, 0.0, 0.0])) == 1
    assert preference.choose(log_p, 0.0 * np.array([2.0, 0.0, 0.0])) == 0  # no weight: the row
    # an action the row never takes (log 0) wins only once its probability has a floor
    never = np.log([0.6, 0.4, 1e-6])
    assert preference.choose(never, np.array([8.0, 8.0, 0.0])) == 0
    assert preference.choose(never, np.array([20.0, 20.0, 0.0])) == 2


def test_the_states_check_ends_the_move_on_a_lane_centre_unless_told_it_is_held():
    # half a metre right of the left lane's centre, moving left at 1.5 m/s: ended on the
    # centre it keeps its half width on the road; held, it is over the edge by the last step
    me = _state(4.9)
    stops = preference.lane_stops(me)
    assert preference.risks(me, [], [(10.0, 1.5)], DT_S, STEPS, stops).tolist() == [0]
    assert preference.risks(me, [], [(10.0, 1.5)], DT_S, STEPS, FREE).tolist() == [1]


# --- against oncoming traffic: a learner out in the opposite lane (d 4.8 of a 6.4 m road,
# the centre line at 3.2) at 15 m/s, an oncoming car of the same size at -15 m/s --------------


def _oncoming_risk(x_m, velocity, escape_s=0.0, objects=None, unseen=None):
    objects = np.zeros((0, 3)) if objects is None else np.array(objects, dtype=float)
    return preference.oncoming_risk(
        np.array([x_m, 0.0, -15.0, 0.0]),
        np.array(velocity, dtype=float),
        np.array([3.2, np.inf]),  # the own lane's centre 3.2 m to the right
        4.8,
        3.2,
        0.9,
        4.5,
        1.8,
        0.6,
        objects,
        np.full(len(objects), 2.5),
        1.5,
        1.0,
        escape_s,
        0.2,
        10,
        np.zeros(1) if unseen is None else np.concatenate([[0.0], np.cumsum(np.log1p(-unseen))]),
        5.0,
        -20.0,
        np.zeros(10),
    )


def test_back_in_its_lane_with_less_than_the_clearance_is_one_broken_step():
    # back over the line at 1.5 m/s: d + 0.9 <= 3.2 first at step 9 (1.8 s, d 2.1); the
    # oncoming car is then X - 54 m ahead, front to front X - 58.5 m at 30 m/s closing
    assert _oncoming_risk(88.0, (15.0, -1.5)) == 1
    assert _oncoming_risk(89.0, (15.0, -1.5)) == 0


def test_touching_the_oncoming_car_breaks_every_step_they_overlap():
    # 10 m apart closing at 30 m/s: front to front 5.5 m, they overlap from step 1 (0.2 s:
    # 4 m apart, under the 4.5 m of half lengths) while in line
    assert _oncoming_risk(10.0, (15.0, 0.0)) >= 1


def test_out_there_without_a_way_back_is_dispreferred():
    # holding out there with 120 m to the oncoming car: the way back takes (5.7 - 3.2) / 1.5
    # = 1.67 s, which from 1.2 s on leaves less than 1 s (steps 6 to 10)
    assert _oncoming_risk(120.0, (15.0, 0.0), escape_s=8.0) == 5
    assert _oncoming_risk(120.0, (15.0, 0.0)) == 0  # not judged
    # beside a car at 10 m/s it must pass it first: 7 m (the half lengths and its minGap
    # behind) at 5 m/s closing, 1.4 s, then 1.67 s back; within 2 s only from 1.07 s on
    beside = [(0.0, 10.0, 4.5)]
    assert _oncoming_risk(500.0, (15.0, 0.0), escape_s=8.0, objects=beside) == 0
    assert _oncoming_risk(500.0, (15.0, 0.0), escape_s=2.0, objects=beside) == 5
    # no faster than it: no way back past it
    assert _oncoming_risk(500.0, (10.0, 0.0), escape_s=8.0, objects=beside) == 10


def test_out_there_the_cars_it_cannot_see_count_by_their_probability():
    # nothing seen (the slot's car far away), every 5 m cell ahead of the eye at p 0.01:
    # holding out there, each step's return reaches (15 + 20)(t + 1.67 + 1) m ahead
    p = np.full(200, 0.01)
    risk = _oncoming_risk(1e9, (15.0, 0.0), escape_s=8.0, unseen=p)
    cells = [int(np.ceil(35 * (0.2 * k + 2.5 / 1.5 + 1) / 5)) for k in range(1, 11)]
    assert risk == pytest.approx(sum(1 - 0.99**c for c in cells))
    assert _oncoming_risk(1e9, (15.0, 0.0), escape_s=8.0, unseen=np.full(200, 1e-9)) < 1e-5
