"""The preference for smooth controls: known answers at a compass speed step of 1 m/s."""

import numpy as np

from aif_sumo.agents.afp import comfort

DT_S, STEP_MPS = 0.2, 1.0


def _rough(speeds, speed, accel):
    return comfort.roughness(np.array(speeds), speed, accel, DT_S, STEP_MPS)


def test_starting_or_stopping_a_speed_change_is_smooth_swapping_one_for_another_is_not():
    speeds = [11.0, 10.0, 9.0]  # speed up, hold, slow down from 10 m/s
    holding, speeding_up = 0.0, STEP_MPS / DT_S
    assert list(_rough(speeds, 10.0, holding)) == [0.0, 0.0, 0.0]
    # after a step of speeding up: on, or holding, is smooth; slowing down at once is not
    assert list(_rough(speeds, 10.0, speeding_up)) == [0.0, 0.0, 1.0]
    assert list(_rough(speeds, 10.0, -speeding_up)) == [1.0, 0.0, 0.0]


def test_the_further_from_the_last_step_the_rougher():
    # an expert's velocity 2.5 m/s above the learner's own, from holding its speed
    assert np.allclose(_rough([12.5, 11.5], 10.0, 0.0), [1.5, 0.5])
