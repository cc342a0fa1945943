"""Control: Q-learning with the AFP agent's margin check bolted on.

A reviewer's question of the AFP agent's preference over observations (`afp.preference`):
does the check alone do the work? This learner is Q-learning (the tabular baseline of the
highest mean over Table 1's rows) that never takes a compass action the same check predicts
would break a margin: the states as delivered, every car held at its velocity and the learner
at the action's, over [baselines] `margin_horizon_s` (the AFP agent's horizon). Among the
actions left it learns and acts as Q-learning does; when every action is predicted to break
one, it may take those of the fewest broken steps. AFP predicts its move across ending on
the next lane's centre; this learner's is held (`HELD`), each chosen on validation seeds.
"""

from __future__ import annotations

import numpy as np

from aif_sumo.agents import compass
from aif_sumo.agents.afp import preference
from aif_sumo.agents.baselines.qlearning import QLearning

STEP_S = 0.2  # the prediction's step: the bundled scenarios' (the agent is built without one)
# its move across held over the horizon: Q-learning, unlike AFP imitating the expert's line,
# does not stop on a lane's centre
HELD = np.full(2, np.inf)


class MarginMaskedQLearning(QLearning):
    method = "qlearning_masked"

    def allowed(self) -> np.ndarray:
        me = self.seen[self.learner]
        objects = [self.seen[o] for o in self.objects]
        p = self.params
        velocities = [
            compass.velocity(a, me.speed_s, p.speed_step_mps, p.lateral_mps)
            for a in range(len(compass.COMPASS))
        ]
        risks = preference.risks(
            me, objects, velocities, STEP_S, round(p.margin_horizon_s / STEP_S), HELD
        )
        return np.flatnonzero(risks == risks.min())
