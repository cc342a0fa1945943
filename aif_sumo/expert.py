"""The demonstrator E: SUMO's own SL2015 sublane driver in the learner's car.

Like the paper's expert it overtakes on the left only (the expert vType keeps SUMO's
`lcOvertakeRight="0"`), so overtaking on the right has to be learned online.
"""

from __future__ import annotations

import numpy as np

from aif_sumo.rollout import Episode, run_episode
from aif_sumo.sim import Simulation


def demonstrate(sim: Simulation, rng: np.random.Generator) -> Episode:
    """One demonstration from a start state drawn with `rng`; SUMO drives every car."""
    return run_episode(sim, sim.scenario.sample_start(rng, driver="expert"))
