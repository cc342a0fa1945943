"""The dictionary D the AFP agent works with, as Gaussians over the First-Person state.

Each configuration holds the mean and covariance of the FP state (see
`models.first_person`), the objects' mean velocity in it (Eq. 3's control for the objects)
and a row of transition counts, from which the TM follows.

A configuration is recognised from the positions in the state (the objects' relative
positions and the distances to the road edges), not its velocities: the learner's own
velocity is its action, and a configuration recognised by it ("pulling out") would only be
recognised once the learner already does what it should decide to do. Those marginals get a
floor under their spread: SUMO keeps its lanes to the centimetre, and a learner 20 cm off
the expert's line is still in the expert's situation.
"""

from __future__ import annotations

import numpy as np

from aif_sumo.agents.afp.abnormality import typicality
from aif_sumo.models.first_person import OBJECT_DIMS
from aif_sumo.models.situation import SituationModel


def from_first_person(model: SituationModel) -> tuple[np.ndarray, ...]:
    """(mean, cov, object_velocity, counts) of the offline configurations."""
    fp = model.first_person
    rel_velocity = np.stack(
        [fp.rel_mean[:, OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] for i in range(model.n_objects)],
        axis=1,
    )
    object_velocity = rel_velocity + fp.velocity[:, None, :]  # ẋ^O = (ẋ^O − ẋ^E) + ẋ^E
    return fp.rel_mean, fp.rel_cov, object_velocity, model.transition_counts


def transition_matrix(counts: np.ndarray) -> np.ndarray:
    """The TM from transition counts (M, M); a configuration never left stays where it is,
    so every row is a distribution."""
    totals = counts.sum(axis=1, keepdims=True)
    return np.where(totals > 0, counts / np.where(totals > 0, totals, 1), np.eye(len(counts)))


class ConfigurationSet:
    """mean: (M, D); cov: (M, D, D); object_velocity: (M, n, 2); counts: (M, M);
    dims: the position dimensions configurations are told by; floor: (len(dims),) [m]."""

    def __init__(self, mean, cov, object_velocity, counts, dims, floor, sigma_units: float):
        self.mean = np.asarray(mean, dtype=float)
        self.cov = np.asarray(cov, dtype=float)
        self.object_velocity = np.asarray(object_velocity, dtype=float)
        self.counts = np.asarray(counts, dtype=float)
        self.dims = np.asarray(dims)
        self.position_mean = np.ascontiguousarray(self.mean[:, self.dims])
        marginal = self.cov[:, self.dims][:, :, self.dims] + np.diag(np.asarray(floor) ** 2)
        self.cov_inv = np.linalg.inv(marginal)
        self.logdet = np.linalg.slogdet(marginal)[1]
        self.sigma_units = sigma_units
        self._typicality_inv = self.cov_inv / sigma_units**2
        self.TM = transition_matrix(self.counts)
        self.TM_cumulative = np.cumsum(self.TM, axis=1)

    def __len__(self) -> int:
        return len(self.mean)

    def typicality(self, z: np.ndarray) -> np.ndarray:
        """(M,) how typical the generalized observation z: (D,) is of each configuration,
        its distance counted in units of `sigma_units` standard deviations."""
        return typicality(z, self.position_mean, self._typicality_inv, self.dims)
