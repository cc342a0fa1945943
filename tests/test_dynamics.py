"""AFP's learning dynamics and the ROC AUC of ε, on logs made up so the answer is known."""

import numpy as np
import pandas as pd
import pytest

from aif_sumo import dynamics


def _logs(epsilon_left, epsilon_right, episodes=1000):
    """Two training seeds of a single agent alternating single_left and single_right, three
    decisions an episode; the left family's ε is `epsilon_left`, the right's `epsilon_right`
    (either a number or a function of the episode)."""
    rows = []
    for seed in (0, 1):
        for k in range(episodes):
            scenario = "single_left" if k % 2 else "single_right"
            eps = epsilon_left if k % 2 else epsilon_right
            eps = eps(k) if callable(eps) else eps
            rows.append(
                (
                    "single",
                    seed,
                    scenario,
                    k,
                    "overtake" if k % 4 else "collision",
                    40 - k // 100,
                    0.3,
                    3,
                    3 * (eps >= 0.7),
                    eps,
                    k,
                )
            )
    return pd.DataFrame(rows, columns=[*dynamics.COLUMNS, "order"])


def test_first_and_last_episodes_measure_what_changed():
    episodes = _logs(0.1, lambda k: 1.0 if k < 500 else 0.2)
    ends = dynamics.first_and_last(episodes, n=500)
    right = ends[ends.scenario == "single_right"].set_index(["training_seed", "block"])
    assert right.exploring.loc[(0, 0)] == 1 and right.exploring.loc[(0, 1)] == 0
    assert right.epsilon.loc[(1, 1)] == pytest.approx(0.2)
    left = ends[ends.scenario == "single_left"].set_index(["training_seed", "block"])
    # actions of safe overtakes only: 40 − k // 100 over the odd episodes that succeeded
    first = episodes[
        (episodes.order < 500)
        & (episodes.scenario == "single_left")
        & (episodes.outcome == "overtake")
    ].actions.mean()
    assert left.actions.loc[(0, 0)] == pytest.approx(first)
    assert left.actions.loc[(0, 1)] < left.actions.loc[(0, 0)]
    blocks = dynamics.per_block(episodes, block=250)
    assert sorted(set(blocks.block)) == [0, 1, 2, 3]
    curves = dynamics.over_seeds(blocks, np.random.default_rng(0))
    assert set(curves.measure) == set(dynamics.MEASURES)
    mean = curves["mean"]
    assert (curves.lo <= mean + 1e-12).all() and (mean <= curves.hi + 1e-12).all()


def test_epsilon_auc_is_one_when_it_separates_and_a_half_when_it_does_not():
    rng = np.random.default_rng(0)
    episodes = _logs(lambda k: rng.uniform(0, 0.5), lambda k: rng.uniform(0.6, 1))
    separated = dynamics.epsilon_auc(episodes, first=250)
    assert separated.auc.tolist() == [1.0, 1.0]
    alike = dynamics.epsilon_auc(_logs(0.4, 0.4), last=250)
    assert alike.auc.tolist() == [0.5, 0.5]
    # learned late: the right family looks normal in the last episodes, not in the first
    episodes = _logs(0.1, lambda k: 0.9 if k < 500 else 0.05)
    assert dynamics.epsilon_auc(episodes, first=250).auc.min() == 1.0
    assert dynamics.epsilon_auc(episodes, last=250).auc.max() == 0.0
