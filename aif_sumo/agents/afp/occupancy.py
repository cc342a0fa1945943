"""What the agent believes of the oncoming cars it cannot see: an occupancy grid over the
opposite lane ahead of its eye, the belief the epistemic term is about.

Cell c holds p_c, the probability that the front of an oncoming car the sensor does not
deliver lies between c and c + 1 cells ahead of the learner's eye (the middle of its front
bumper), along the opposite lane. Unseen, a stretch holds cars as the demonstrations' traffic
does: a Poisson stream of `density_per_m`, so a cell starts at p0 = 1 − exp(−density·cell).
Each step the cars come nearer at their closing speed (the cells shift towards the eye; the
far end enters at p0), and what the eye sees of the lane (`clear_ahead_m`, as the sensor
delivers it: `sight`) is known empty, every car there being delivered. The sensor is
deterministic, a cell in view known and one out of view unknown, so the information an
action is expected to give is the entropy of the cells it would bring into view
(`gain`): the epistemic value of expected free energy (Friston et al. 2015) with no
ambiguity in the likelihood.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KNOWN = 1e-4  # a cell seen empty: never certainty, so that the prediction can blur it again


@dataclass
class Occupancy:
    cell_m: float
    p: np.ndarray  # (C,): P(an unseen car's front in the cell), from the eye ahead
    prior: float  # p0, a cell's probability before it is seen

    @classmethod
    def fresh(cls, range_m: float, cell_m: float, density_per_m: float) -> Occupancy:
        """Nothing seen yet: every cell at p0 over `range_m` ahead."""
        prior = float(np.clip(1.0 - np.exp(-density_per_m * cell_m), KNOWN, 1.0 - KNOWN))
        return cls(cell_m, np.full(int(np.ceil(range_m / cell_m)), prior), prior)

    @property
    def ahead_m(self) -> np.ndarray:
        """Each cell's near edge, from the eye [m]."""
        return np.arange(len(self.p)) * self.cell_m

    def predict(self, closing_m: float) -> None:
        """The cars `closing_m` nearer (their closing speed times the step): the cells shift
        towards the eye, a fraction of a cell shared between two (the mass kept), the far
        end entering at p0."""
        shift = closing_m / self.cell_m
        whole, part = int(np.floor(shift)), shift - np.floor(shift)
        padded = np.concatenate([self.p, np.full(whole + 2, self.prior)])
        moved = (1.0 - part) * padded[whole : whole + len(self.p)]
        moved += part * padded[whole + 1 : whole + 1 + len(self.p)]
        self.p = np.clip(moved, KNOWN, 1.0 - KNOWN)

    def update(self, clear_ahead_m: float) -> None:
        """The eye sees the lane `clear_ahead_m` ahead: every cell wholly within is empty
        of unseen cars."""
        self.p[self.ahead_m + self.cell_m <= clear_ahead_m] = KNOWN

    def gain(self, clear_ahead_m: float, reach_m: float) -> float:
        """The information [nats] in seeing the lane to `reach_m` where it sees to
        `clear_ahead_m` now: the entropy of the cells that come into view."""
        near = self.ahead_m
        new = (near + self.cell_m > clear_ahead_m) & (near + self.cell_m <= reach_m)
        p = self.p[new]
        return float(-(p * np.log(p) + (1 - p) * np.log1p(-p)).sum())

    def unseen(self, near_m: float, far_m: float) -> float:
        """The probability that an unseen car's front lies between `near_m` and `far_m`
        ahead of the eye (any cell of the stretch, each on its own)."""
        near = self.ahead_m
        cells = (near + self.cell_m > near_m) & (near < far_m)
        return float(1.0 - np.exp(np.log1p(-self.p[cells]).sum()))
