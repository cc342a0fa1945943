"""A^+: the 8 compass directions every learner acts with, in the road frame.

N speeds up, S slows down, W moves left (towards larger d), E right, and the diagonals
combine both; a direction is a target velocity for the next step, from the current speed.
"""

from __future__ import annotations

COMPASS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
STEPS = ((1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1))  # (along, across)


def velocity(k: int, speed_mps: float, speed_step_mps: float, lateral_mps: float):
    """(speed along s, speed across d) [m/s] of direction k at the current speed."""
    ds, dd = STEPS[k]
    return max(speed_mps + ds * speed_step_mps, 0.0), dd * lateral_mps


def nearest(accel_s: float, speed_d: float, dead_band_mps2: float, dead_band_mps: float) -> int:
    """The direction closest to a driver's acceleration and lateral speed, each counted as
    zero inside its dead band: how a demonstration is read in compass actions."""
    along = 0 if abs(accel_s) < dead_band_mps2 else (1 if accel_s > 0 else -1)
    across = 0 if abs(speed_d) < dead_band_mps else (1 if speed_d > 0 else -1)
    if (along, across) == (0, 0):
        along = 1  # holding speed and lane is closest to N among the 8
    return STEPS.index((along, across))


# how a demonstration is read: speed changes under 0.3 m/s² and lateral speeds under 0.2 m/s
# count as none
DEAD_BANDS = (0.3, 0.2)


def of_step(speed_s: float, d: float, next_speed_s: float, next_d: float, dt_s: float) -> int:
    """The direction nearest to what a driver did over one step of `dt_s`, from its speed
    along the road and its distance from the right edge before and after."""
    return nearest((next_speed_s - speed_s) / dt_s, (next_d - d) / dt_s, *DEAD_BANDS)
