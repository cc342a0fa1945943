"""The oncoming tier's measures: per method and family, over its test episodes, what a pass
against oncoming traffic shows beside the safe share (eval/episodes.parquet's columns,
`aif_sumo.metrics`).

SUMO's driver sees every oncoming car, however far or hidden; every other method gets what
the sensor delivers. Its row is a privileged ceiling, and labelled so wherever it is shown.
"""

from __future__ import annotations

import pandas as pd

from aif_sumo.scenario import find_scenario
from aif_sumo.sim.collision import HEAD_ON

PRIVILEGED = " (sees all)"  # after SUMO's driver's label on a two-way road
# what the tier's table reads of eval/episodes.parquet
COLUMNS = [
    "method",
    "scenario",
    "outcome",
    "broken_margin",
    "collision_type",
    "time_to_overtake_s",
    "time_in_opposite_s",
    "aborts",
    "min_oncoming_gap_s",
    "ttc_conflicts",
]
# the table's columns: (title, what each method's episodes in a family give)
MEASURES = [
    ("safe %", lambda e: 100 * (e.outcome == "overtake").mean()),
    ("head-on %", lambda e: 100 * (e.collision_type == HEAD_ON).mean()),
    (
        "other collision %",
        lambda e: 100 * (e.collision_type.notna() & (e.collision_type != HEAD_ON)).mean(),
    ),
    ("clearance < 1 s %", lambda e: 100 * (e.broken_margin == "clearance").mean()),
    ("margins broken %", lambda e: 100 * e.broken_margin.isin(["minGap", "minGapLat"]).mean()),
    ("off road %", lambda e: 100 * (e.outcome == "off_road").mean()),
    ("timeout %", lambda e: 100 * (e.outcome == "timeout").mean()),
    ("aborts per episode", lambda e: e.aborts.astype(float).mean()),
    ("time to pass [s]", lambda e: e.time_to_overtake_s.astype(float).median()),
    ("time in the opposite lane [s]", lambda e: e.time_in_opposite_s.astype(float).median()),
    ("min oncoming gap [s]", lambda e: e.min_oncoming_gap_s.astype(float).median()),
    ("TTC conflicts per episode", lambda e: e.ttc_conflicts.astype(float).mean()),
]


def has_oncoming(scenarios_dir: str, names) -> bool:
    """Whether any of the scenarios `names` has oncoming traffic: a two-way tier."""
    return any(find_scenario(scenarios_dir, n).oncoming for n in names)


def measures(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per method and family (in the order of `episodes`), a column per measure."""
    rows = []
    for (method, scenario), e in episodes.groupby(["method", "scenario"], sort=False):
        rows.append(
            {"method": method, "scenario": scenario, "episodes": len(e)}
            | {title: f(e) for title, f in MEASURES}
        )
    return pd.DataFrame(rows)


def table(df: pd.DataFrame, labels: dict[str, str]) -> str:
    """`measures` as Markdown: medians over the episodes where a measure has a value."""
    head = ["method", "family", "episodes", *(title for title, _ in MEASURES)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for r in df.to_dict("records"):
        cells = [labels.get(r["method"], r["method"]), r["scenario"], str(r["episodes"])]
        cells += ["—" if pd.isna(r[t]) else f"{r[t]:.2f}" for t, _ in MEASURES]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
