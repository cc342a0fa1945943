"""Smooth controls: the agent's preference over how its own speed will change.

Our extension beyond the paper, beside the margins of `preference`. The agent prefers to
see its acceleration along the road change from one step to the next by no more than one of
its compass speed steps changes it: it may start or stop speeding up or slowing down, but
not swap one for the other within a step, nor jump to an expert's velocity far from its
own. The limit is the action set's own, not a comfort figure chosen from outside: a compass
step from holding its speed is the gentlest change the agent can make.
"""

from __future__ import annotations

import numpy as np


def roughness(
    speeds_s: np.ndarray, speed_s: float, accel_s: float, dt_s: float, speed_step_mps: float
) -> np.ndarray:
    """How far holding each target speed along the road (speeds_s, (A,) [m/s]) from the
    current `speed_s` [m/s] breaks the preference, the last step's acceleration having been
    `accel_s` [m/s²]: by how many speed steps the change of speed over the step, |Δa| · dt,
    exceeds one (0 where it keeps the preference). (A,)."""
    change_steps = np.abs((np.asarray(speeds_s, dtype=float) - speed_s) - accel_s * dt_s)
    return np.maximum(change_steps / speed_step_mps - 1.0, 0.0)
