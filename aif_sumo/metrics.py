"""Safety and comfort of one episode, read off its road-frame states (no simulation needed).

Each metric, over the steps where the learner is present ("no value": None):

- `min_lateral_clearance_m`: the smallest gap across the road to any object alongside
  (`safety.lateral_clearance`); no value if the learner is never alongside one.
- `min_gap_in_line_m`: the smallest bumper-to-bumper gap to any object in line
  (`safety.gap_in_line`, either car the follower); no value if never in line.
- `min_ttc_s`: the smallest time to collision with an object in line ahead, gap / (learner
  speed_s − object speed_s) while that is > 0; no value if the learner never closes on one.
- `max_abs_lateral_accel_mps2`: the largest |Δspeed_d / Δt| of the learner between steps.
- `max_abs_jerk_mps3`: the largest |Δa_s / Δt| of the learner, a_s = Δspeed_s / Δt between
  steps and Δt between their midpoints (the second difference of speed_s).
- `lane_changes`: how often the learner's lane index changes from one step to the next.
- `ends_in_lane`: whether at its last step the learner's footprint [d − width/2, d + width/2]
  lies inside one of `lanes` equal lanes across the road, lane k spanning [k·w, (k+1)·w],
  w = road_width_m / lanes.

(`time_to_overtake_s` is the episode's duration when it ends in an overtake: eval has it.)
"""

from __future__ import annotations

import math

import numpy as np

from aif_sumo.rollout import Episode
from aif_sumo.sim.adapter import VehicleState
from aif_sumo.sim.safety import gap_in_line, lateral_clearance

IN_LANE_TOLERANCE_M = 1e-9  # a footprint edge this close to a lane's boundary is on it

METRICS = (
    "min_lateral_clearance_m",
    "min_gap_in_line_m",
    "min_ttc_s",
    "max_abs_lateral_accel_mps2",
    "max_abs_jerk_mps3",
    "lane_changes",
    "ends_in_lane",
)


def episode_metrics(episode: Episode, learner: str, lanes: int) -> dict:
    """The metrics above of `episode` for the learner car `learner` on a road of `lanes` lanes."""
    mine = [(t, states[learner], states) for t, states in episode.steps if learner in states]
    lateral_m, in_line_m, ttc_s = [], [], []
    for _, me, states in mine:
        for vid, o in states.items():
            if vid == learner:
                continue
            if (clearance := lateral_clearance(me, o)) is not None:
                lateral_m.append(clearance)
            if (line := gap_in_line(me, o)) is not None:
                gap_m, follower = line
                in_line_m.append(gap_m)
                closing_mps = me.speed_s - o.speed_s
                if follower == learner and closing_mps > 0:
                    ttc_s.append(gap_m / closing_mps)
    t_s = np.array([t for t, _, _ in mine], dtype=float)  # (T,)
    speed_s_mps = np.array([me.speed_s for _, me, _ in mine], dtype=float)  # (T,)
    speed_d_mps = np.array([me.speed_d for _, me, _ in mine], dtype=float)  # (T,)
    lane = np.array([me.lane for _, me, _ in mine], dtype=int)  # (T,)
    dt_s = np.diff(t_s)  # (T-1,)
    lateral_accel_mps2 = np.diff(speed_d_mps) / dt_s  # (T-1,)
    accel_s_mps2 = np.diff(speed_s_mps) / dt_s  # (T-1,), at the steps' midpoints
    jerk_mps3 = np.diff(accel_s_mps2) / np.diff((t_s[1:] + t_s[:-1]) / 2)  # (T-2,)
    return {
        "min_lateral_clearance_m": _min(lateral_m),
        "min_gap_in_line_m": _min(in_line_m),
        "min_ttc_s": _min(ttc_s),
        "max_abs_lateral_accel_mps2": _max_abs(lateral_accel_mps2),
        "max_abs_jerk_mps3": _max_abs(jerk_mps3),
        "lane_changes": int(np.count_nonzero(np.diff(lane))),
        "ends_in_lane": in_one_lane(mine[-1][1], lanes) if mine else None,
    }


def in_one_lane(v: VehicleState, lanes: int) -> bool:
    """Whether the footprint of `v` across the road lies inside one of `lanes` equal lanes."""
    width_m = v.road_width_m / lanes
    right_m, left_m = v.d - v.width / 2, v.d + v.width / 2
    k = math.floor((right_m + IN_LANE_TOLERANCE_M) / width_m)
    return 0 <= k < lanes and left_m <= (k + 1) * width_m + IN_LANE_TOLERANCE_M


def _min(values: list[float]) -> float | None:
    return float(min(values)) if values else None


def _max_abs(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None
