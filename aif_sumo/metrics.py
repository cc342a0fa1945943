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

On a two-way road (no value on a one-way one):

- `time_in_opposite_s`: how long any of the learner's footprint was over the centre line.
- `aborts`: how often it came back from the opposite lane (its centre had crossed the
  centre line: a look past the car ahead is not a pass) with an object to pass (`to_pass`)
  still ahead of its centre: a pass given up.
- `min_oncoming_gap_s`: the smallest time gap to an oncoming car ahead
  (`safety.oncoming_time_gap_s`) while over the centre line or at the step back from it.

And on every road, `ttc_conflicts`: how many vehicles the learner closed on in line with a
time to collision below `TTC_CONFLICT_S`, oncoming cars included (SUMO's SSM device's
threshold; each vehicle counts once).

(`time_to_overtake_s` is the episode's duration when it ends in an overtake: eval has it.)
"""

from __future__ import annotations

import math

import numpy as np

from aif_sumo.rollout import Episode
from aif_sumo.sim.adapter import VehicleState
from aif_sumo.sim.safety import (
    gap_in_line,
    lateral_clearance,
    oncoming_time_gap_s,
    over_centre_line,
)

IN_LANE_TOLERANCE_M = 1e-9  # a footprint edge this close to a lane's boundary is on it
TTC_CONFLICT_S = 3.0  # SUMO's SSM device: a TTC below this is a conflict [s]

METRICS = (
    "min_lateral_clearance_m",
    "min_gap_in_line_m",
    "min_ttc_s",
    "max_abs_lateral_accel_mps2",
    "max_abs_jerk_mps3",
    "lane_changes",
    "ends_in_lane",
    "time_in_opposite_s",
    "aborts",
    "min_oncoming_gap_s",
    "ttc_conflicts",
)


def episode_metrics(
    episode: Episode, learner: str, lanes: int, to_pass: tuple[str, ...] = ()
) -> dict:
    """The metrics above of `episode` for the learner car `learner` on a road of `lanes` lanes
    (both directions'), passing the objects `to_pass`."""
    mine = [(t, states[learner], states) for t, states in episode.steps if learner in states]
    lateral_m, in_line_m, ttc_s, conflicts = [], [], [], set()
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
                    if ttc_s[-1] < TTC_CONFLICT_S:
                        conflicts.add(vid)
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
        **_opposite_lane(mine, to_pass),
        "ttc_conflicts": len(conflicts),
    }


def _opposite_lane(mine: list, to_pass: tuple[str, ...]) -> dict:
    """The two-way road's metrics above (None each on a one-way road)."""
    if not mine or math.isinf(mine[0][1].centre_line_m):
        return {"time_in_opposite_s": None, "aborts": None, "min_oncoming_gap_s": None}
    out_s, aborts, gaps_s = 0.0, 0, []
    crossed = False  # in this time out over the line, its centre went over it
    for (t0, before, _), (t1, me, states) in zip(mine, mine[1:], strict=False):
        was_out, out = over_centre_line(before), over_centre_line(me)
        out_s += (t1 - t0) if was_out else 0.0
        crossed = crossed or before.d > before.centre_line_m
        if out or was_out:
            oncoming = [o for o in states.values() if o.role == "oncoming"]
            gaps_s.append(oncoming_time_gap_s(me, oncoming))
        if was_out and not out:
            aborts += crossed and any(o in states and states[o].s > me.s for o in to_pass)
            crossed = False
    finite = [g for g in gaps_s if math.isfinite(g)]
    return {"time_in_opposite_s": out_s, "aborts": aborts, "min_oncoming_gap_s": _min(finite)}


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
