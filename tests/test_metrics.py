"""metrics.episode_metrics: known answers on hand-built road-frame states; and the report's
table of their medians."""

import math

import pandas as pd
import pytest

from aif_sumo.metrics import METRICS, episode_metrics
from aif_sumo.rollout import Episode
from aif_sumo.sim.adapter import VehicleState

ROAD_M = 6.4  # two 3.2 m lanes
LENGTH_M, WIDTH_M = 5.0, 1.8


def car(vid, s, d, speed_s=10.0, speed_d=0.0, lane=0):
    role = "learner" if vid == "L" else "object"
    return VehicleState(
        vid, role, 0.0, 0.0, s, d, speed_s, speed_d, lane, LENGTH_M, WIDTH_M, ROAD_M, ROAD_M / 2
    )


def episode(steps):
    return Episode("overtake", steps[-1][0] if steps else 0.0, [], steps)


def test_a_pass_at_a_fixed_lateral_clearance():
    # L drives 0.3 m clear of O's side while passing it at 5 m/s relative
    d_l = 1.6 + WIDTH_M + 0.3
    steps = [
        (0.1 * k, {"L": car("L", -20 + 0.5 * k, d_l, 15.0, lane=1), "O": car("O", 0, 1.6)})
        for k in range(81)
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["min_lateral_clearance_m"] == pytest.approx(0.3)
    assert m["min_gap_in_line_m"] is None and m["min_ttc_s"] is None  # never in line
    assert m["lane_changes"] == 0
    assert m["max_abs_lateral_accel_mps2"] == 0 and m["max_abs_jerk_mps3"] == 0


def test_closing_at_2_mps_from_10_m_is_5_s_to_collision():
    ahead_m = 10 + LENGTH_M  # centre to centre: a 10 m gap
    steps = [
        (0.0, {"L": car("L", 0, 1.6, 12.0), "O": car("O", ahead_m + 4, 1.6, 10.0)}),
        (0.1, {"L": car("L", 4, 1.6, 12.0), "O": car("O", ahead_m + 4, 1.6, 10.0)}),
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["min_ttc_s"] == pytest.approx(5.0)  # the closest: 10 m at 2 m/s
    assert m["min_gap_in_line_m"] == pytest.approx(10.0)
    assert m["min_lateral_clearance_m"] is None


def test_an_object_pulling_away_or_behind_has_no_time_to_collision():
    steps = [
        (
            0.0,
            {
                "L": car("L", 0, 1.6, 10.0),
                "O": car("O", 20, 1.6, 12.0),
                "B": car("B", -20, 1.6, 15.0),
            },
        )
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["min_ttc_s"] is None
    assert m["min_gap_in_line_m"] == pytest.approx(15.0)  # B follows L: in line too


def test_a_lane_change_is_counted_and_ends_inside_a_lane():
    lanes = [0, 0, 1, 1, 1]
    steps = [
        (0.1 * k, {"L": car("L", k, 1.6 + 3.2 * lane, lane=lane)}) for k, lane in enumerate(lanes)
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["lane_changes"] == 1
    assert m["ends_in_lane"] is True


def test_straddling_two_lanes_at_the_end_is_not_in_a_lane():
    steps = [(0.0, {"L": car("L", 0, 1.6)}), (0.1, {"L": car("L", 1, 3.2, lane=1)})]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["ends_in_lane"] is False
    # a footprint flush with the lane's edges is inside it
    flush = [(0.0, {"L": car("L", 0, WIDTH_M / 2)})]
    assert episode_metrics(episode(flush), "L", lanes=2)["ends_in_lane"] is True
    assert episode_metrics(episode(flush), "L", lanes=4)["ends_in_lane"] is False  # 1.6 m lanes


def test_constant_acceleration_has_no_jerk_and_a_lateral_kick_is_its_accel():
    dt_s, accel = 0.1, 1.5
    steps = [
        (dt_s * k, {"L": car("L", k, 1.6, 10 + accel * dt_s * k, 0.2 if k == 3 else 0.0)})
        for k in range(20)
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["max_abs_jerk_mps3"] == pytest.approx(0, abs=1e-9)
    assert m["max_abs_lateral_accel_mps2"] == pytest.approx(2.0)  # 0.2 m/s in 0.1 s


def test_steps_without_the_learner_are_skipped_and_no_steps_give_no_values():
    steps = [
        (0.0, {"L": car("L", 0, 1.6, 10.0)}),
        (0.1, {"O": car("O", 50, 1.6)}),
        (0.2, {"L": car("L", 2, 1.6, 11.0)}),
    ]
    m = episode_metrics(episode(steps), "L", lanes=2)
    assert m["max_abs_jerk_mps3"] is None  # two of the learner's steps: no second difference
    empty = episode_metrics(episode([]), "L", lanes=2)
    assert set(empty) == set(METRICS)
    assert empty["lane_changes"] == empty["ttc_conflicts"] == 0  # counts
    assert all(empty[k] is None for k in METRICS if k not in ("lane_changes", "ttc_conflicts"))


def test_the_report_table_has_the_medians_per_method_and_scenario():
    from aif_sumo.stages import report

    nan = math.nan
    df = pd.DataFrame(
        {
            "method": ["afp", "afp", "afp", "tabular"],
            "scenario": ["single_left"] * 4,
            "outcome": ["overtake", "overtake", "collision", "timeout"],
            "min_lateral_clearance_m": [0.2, 0.4, 1.0, nan],
            "min_gap_in_line_m": [3.0, 5.0, 4.0, 8.0],
            "min_ttc_s": [2.0, nan, 4.0, nan],
            "time_to_overtake_s": [10.0, 12.0, nan, nan],
            "max_abs_lateral_accel_mps2": [1.0, 2.0, 3.0, 0.5],
            "max_abs_jerk_mps3": [0.0, 1.0, 2.0, 0.0],
            "lane_changes": [1, 2, 2, 0],
            "ends_in_lane": [True, False, True, None],
        }
    )
    lines = report.safety_table(df).splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("| method | scenario | episodes | min lateral clearance [m] |")
    afp = [c.strip() for c in lines[2].strip("|").split(" | ")]
    assert afp[1:] == [
        "single_left",
        "3",
        "0.40",
        "4.00",
        "3.00",
        "11.00",
        "2.00",
        "1.00",
        "2.00",
        "66.7",
    ]
    tabular = [c.strip() for c in lines[3].strip("|").split(" | ")]
    assert tabular[3:] == ["—", "8.00", "—", "—", "0.50", "0.00", "0.00", "—"]


def test_the_safety_figure_is_drawn(tmp_path):
    from aif_sumo import figures

    df = pd.DataFrame(
        {
            "method": ["afp", "afp", "tabular", "tabular"],
            "scenario": ["single_left", "multi_left"] * 2,
            **{c: [0.5, 1.0, math.nan, 2.0] for c, _, _ in figures.SAFETY_PANELS},
        }
    )
    path = tmp_path / "figures" / "safety.png"
    figures.safety_boxes(df, {"afp": "AFP (ours)"}, path)
    assert path.read_bytes().startswith(b"\x89PNG")
