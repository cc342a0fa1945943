"""Reference: SUMO's own driver (SL2015 sublane model, the expert vType) in the learner's car.

Not a learner: it is what a SUMO user would pick instead of a learned agent, and the optimal
expert MaxEnt IRL learns from. It is the demonstrator's driver, so an episode of it is one
`expert.demonstrate`: SUMO keeps control of every car.
"""

from __future__ import annotations

from aif_sumo.expert import demonstrate as drive

METHOD = "sumo"
__all__ = ["METHOD", "drive"]
