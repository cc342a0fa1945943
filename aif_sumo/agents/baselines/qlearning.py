"""Baseline: tabular Q-learning (Watkins) on the discretised relative state, ε-greedy.

It learns from its own rewards only, with no expert; ε falls linearly from 1 to
`epsilon_min` over the first `explore_share` of training (see `epsilon`).
"""

from __future__ import annotations

from aif_sumo.agents.baselines.tabular import TabularAgent


class QLearning(TabularAgent):
    method = "qlearning"


def epsilon(episode: int, episodes: int, explore_share: float = 0.5, epsilon_min: float = 0.05):
    """ε for a training episode: from 1 down to `epsilon_min`, then held there."""
    return max(epsilon_min, 1.0 - (1.0 - epsilon_min) * episode / max(explore_share * episodes, 1))
