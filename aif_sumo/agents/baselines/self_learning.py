"""Baseline SL: self-learning without expert data, as self-imitation — Q-learning that also
replays its own successful trajectories.

After every episode it replays `sl_replays` overtakes drawn from those it has achieved so far,
each backwards from its end (so the +1 reaches the first step in one pass). Before its first
success it is plain Q-learning.
"""

from __future__ import annotations

from aif_sumo.agents.baselines.tabular import EpisodeLog, TabularAgent, TabularParams
from aif_sumo.rollout import TERMINAL_REWARD


class SelfLearning(TabularAgent):
    method = "self_learning"

    def __init__(self, n_objects: int, params: TabularParams, frozen: bool = False):
        super().__init__(n_objects, params, frozen)
        self.successes: list[EpisodeLog] = []

    def _learn_episode(self, outcome: str) -> None:
        if outcome == "overtake":
            self.successes.append(self.log)
        if not self.successes:
            return
        for i in self.rng.integers(len(self.successes), size=self.params.sl_replays):
            log = self.successes[int(i)]
            end = TERMINAL_REWARD["overtake"] - self.params.step_cost
            self._learn(log.states[-1], log.actions[-1], end, None)
            for k in range(len(log.states) - 2, -1, -1):
                self._learn(
                    log.states[k], log.actions[k], -self.params.step_cost, log.states[k + 1]
                )
