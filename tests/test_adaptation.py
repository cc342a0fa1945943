"""The measures of adaptation on tables whose answers are known by hand: the AUC of a
curve, forward transfer against learning from scratch, forgetting and ε's ROC AUC."""

import math

import numpy as np
import pandas as pd
import pytest

from aif_sumo import adaptation
from aif_sumo.stages.report import adaptation_verdicts

CHECKPOINTS = [0, 50, 100]


def _episodes(safe: dict, epsilon=None) -> pd.DataFrame:
    """Test episodes: `safe` maps (method, start, run, family, checkpoint, scenario) to how
    many of 4 episodes overtook safely."""
    rows = []
    for (method, start, k, family, c, scenario), n in safe.items():
        for seed in range(4):
            rows.append(
                {
                    "method": method,
                    "start": start,
                    "training_seed": k,
                    "family": family,
                    "checkpoint": c,
                    "scenario": scenario,
                    "seed": seed,
                    "objects": 1,
                    "outcome": "overtake" if seed < n else "near_miss",
                    "epsilon": None if epsilon is None else epsilon(start, scenario, seed),
                }
            )
    return pd.DataFrame(rows)


def test_auc_is_the_mean_height_of_the_curve_over_the_budget():
    assert adaptation.auc([0, 50, 100], [0, 100, 100]) == pytest.approx(0.75)
    assert adaptation.auc([0, 100], [40, 40]) == pytest.approx(0.40)
    assert adaptation.episodes_to(90, [0, 50, 100], [10, 95, 80]) == 50
    assert adaptation.episodes_to(90, [0, 50, 100], [10, 20, 80]) is None


def test_forward_transfer_is_the_share_of_what_scratch_left_to_learn():
    safe = {}
    for k in (0, 1):
        # adapted: 50% → 100% → 100% (AUC 0.875); scratch: 0 → 50 → 100 (AUC 0.5)
        for c, n in zip(CHECKPOINTS, (2, 4, 4), strict=True):
            safe[("afp", "adapted", k, "f", c, "f")] = n
        for c, n in zip(CHECKPOINTS, (0, 2, 4), strict=True):
            safe[("afp", "scratch", k, "f", c, "f")] = n
    row = adaptation.transfer(_episodes(safe), CHECKPOINTS, np.random.default_rng(0)).iloc[0]
    assert row.auc == pytest.approx(0.875) and row.auc_scratch == pytest.approx(0.5)
    assert row.forward_transfer == pytest.approx((0.875 - 0.5) / (1 - 0.5))
    assert row.arrival_pct == 50 and row.final_pct == 100 and row.scratch_final_pct == 100
    assert row.episodes_to_90 == 50 and row.scratch_episodes_to_90 == 100


def test_forgetting_is_the_row_before_minus_after_run_by_run():
    safe = {
        ("afp", "trained", 0, "", 0, "row"): 4,
        ("afp", "trained", 1, "", 0, "row"): 3,
        ("afp", "adapted", 0, "f", 100, "row"): 2,
        ("afp", "adapted", 1, "f", 100, "row"): 3,
    }
    row = adaptation.forgetting(_episodes(safe), np.random.default_rng(0)).iloc[0]
    assert row.before_pct == pytest.approx(87.5) and row.after_pct == pytest.approx(62.5)
    assert row.forgetting == pytest.approx(25.0) and row.worst == pytest.approx(50.0)


def test_epsilon_that_rises_on_every_new_episode_tells_them_apart_perfectly():
    safe = {("afp", "adapted", k, "f", 0, "f"): 2 for k in (0, 1)}
    safe |= {("afp", "trained", k, "", 0, "row"): 2 for k in (0, 1)}
    high = _episodes(
        safe,
        lambda start, scenario, seed: 0.8 + seed / 100 if scenario == "f" else 0.1 + seed / 100,
    )
    assert adaptation.arrival(high, np.random.default_rng(0)).roc_auc.iloc[0] == 1.0
    same = _episodes(safe, lambda start, scenario, seed: 0.5)
    assert adaptation.arrival(same, np.random.default_rng(0)).roc_auc.iloc[0] == 0.5


def test_a_learner_is_slower_only_than_a_rival_that_gets_to_90():
    def transfer(afp_to_90, rival_to_90):
        return pd.DataFrame(
            {
                "method": ["afp", "qlearning"],
                "family": ["f", "f"],
                "final_pct": [95.0, 95.0],
                "scratch_final_pct": [50.0, 50.0],
                "episodes_to_90": [afp_to_90, rival_to_90],
            }
        )

    forgetting = pd.DataFrame(
        {"method": ["afp"], "scenario": ["s"], "family": ["f"], "forgetting": [0.0], "hi": [0.0]}
    )
    arrival = pd.DataFrame({"method": ["afp"], "family": ["f"], "roc_auc": [1.0]})

    def faster(afp_to_90, rival_to_90) -> str:
        lines = adaptation_verdicts(transfer(afp_to_90, rival_to_90), forgetting, arrival)
        return next(line for line in lines if "fewer episodes" in line)

    assert faster(math.nan, math.nan).endswith("yes.")  # neither gets there
    assert faster(25.0, math.nan).endswith("yes.")
    assert "no:" in faster(math.nan, 100.0)
    assert "no:" in faster(50.0, 25.0) and "no:" in faster(25.0, 25.0)
