"""The dictionary D the AFP agent works with: the offline configurations, then the novel
ones it meets while exploring.

Every configuration is a Gaussian over the First-Person state (see `models.first_person`),
with the objects' mean velocity in it (Eq. 3's control for the objects) and a row of
transition counts. Offline configurations stay as learned; a novel one starts at the
observation with a prior covariance (the demonstrations' average within-configuration
covariance) and gathers its mean and covariance from what is assigned to it.

A configuration is recognised from the positions in the state (the objects' relative
positions and the distances to the road edges), not its velocities: the learner's own
velocity is its action, and a configuration recognised by it ("pulling out") would only be
recognised once the learner already does what it should decide to do. Those marginals get a
floor under their spread: SUMO keeps its lanes to the centimetre, and a learner 20 cm off
the expert's line is still in the expert's situation.
"""

from __future__ import annotations

import numpy as np

from aif_sumo.agents.abnormality import typicality
from aif_sumo.models.first_person import OBJECT_DIMS
from aif_sumo.models.situation import SituationModel

PRIOR_WEIGHT = 5.0  # pseudo-observations behind a novel configuration's prior covariance


class ConfigurationSet:
    """mean: (M, D); cov: (M, D, D); object_velocity: (M, n, 2); counts: (M, M)."""

    def __init__(self, mean, cov, object_velocity, counts, n_offline: int, prior_cov,
                 dims: np.ndarray, floor: np.ndarray, sigma_units: float = 1.0):
        self.dims = np.asarray(dims)  # the position dimensions configurations are told by
        self.floor = np.diag(np.asarray(floor, dtype=float) ** 2)
        self.sigma_units = sigma_units
        self.mean = np.array(mean, dtype=float)
        self.cov = np.array(cov, dtype=float)
        self.object_velocity = np.array(object_velocity, dtype=float)
        self.counts = np.array(counts, dtype=float)
        self.n_offline = n_offline
        self.prior_cov = np.asarray(prior_cov, dtype=float)
        self.n_seen = np.zeros(len(self.mean))  # samples behind each novel configuration
        self._sum = np.zeros_like(self.mean)
        self._sum_sq = np.zeros_like(self.cov)
        self._refresh()

    @classmethod
    def from_model(cls, model: SituationModel, dims, floor) -> ConfigurationSet:
        fp = model.first_person
        n = model.n_objects
        rel_velocity = np.stack(
            [fp.rel_mean[:, OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] for i in range(n)], axis=1
        )
        object_velocity = rel_velocity + fp.velocity[:, None, :]  # ẋ^O = (ẋ^O − ẋ^E) + ẋ^E
        weights = fp.count / fp.count.sum()
        prior_cov = np.einsum("m,mde->de", weights, fp.rel_cov)
        return cls(fp.rel_mean, fp.rel_cov, object_velocity, model.transition_counts,
                   len(fp.count), prior_cov, dims, floor)

    def __len__(self) -> int:
        return len(self.mean)

    @property
    def TM(self) -> np.ndarray:
        """P(D_{k+1} | D_k) from the counts; a configuration never left stays where it is."""
        return self._TM

    def add(self, z: np.ndarray, object_velocity: np.ndarray) -> int:
        """A novel configuration at the generalized observation z: (D,)."""
        m = len(self.mean)
        self.mean = np.vstack([self.mean, z])
        self.cov = np.concatenate([self.cov, self.prior_cov[None]])
        self.object_velocity = np.concatenate([self.object_velocity, object_velocity[None]])
        self.counts = np.pad(self.counts, ((0, 1), (0, 1)))
        self.n_seen = np.append(self.n_seen, 0.0)
        self._sum = np.vstack([self._sum, np.zeros_like(z)])
        self._sum_sq = np.concatenate([self._sum_sq, np.zeros_like(self.prior_cov)[None]])
        self.observe(m, z, object_velocity)
        return m

    def observe(self, m: int, z: np.ndarray, object_velocity: np.ndarray) -> None:
        """Assign an observation to novel configuration m and update its Gaussian."""
        if m < self.n_offline:
            return
        n = self.n_seen[m] = self.n_seen[m] + 1
        self._sum[m] += z
        self._sum_sq[m] += np.outer(z, z)
        self.mean[m] = self._sum[m] / n
        scatter = self._sum_sq[m] - n * np.outer(self.mean[m], self.mean[m])
        self.cov[m] = (PRIOR_WEIGHT * self.prior_cov + scatter) / (PRIOR_WEIGHT + n)
        self.object_velocity[m] += (object_velocity - self.object_velocity[m]) / n
        self._refresh(m)

    def typicality(self, z: np.ndarray) -> np.ndarray:
        """(M,) how typical the generalized observation z: (D,) is of each configuration,
        its distance counted in units of `sigma_units` standard deviations."""
        return typicality(z[self.dims], self.mean[:, self.dims],
                          self.cov_inv / self.sigma_units**2)

    def log_density(self, x: np.ndarray, m: np.ndarray) -> np.ndarray:
        """(N,) log N(x_n; μ_{m_n}, Σ_{m_n}) on the position marginals, up to a constant."""
        diff = x[:, self.dims] - self.mean[m][:, self.dims]
        maha = np.einsum("nd,nde,ne->n", diff, self.cov_inv[m], diff)
        return -0.5 * (maha + self.logdet[m])

    def count_transition(self, i: int, j: int) -> None:
        self.counts[i, j] += 1
        self._refresh_tm()

    def _refresh(self, m: int | None = None) -> None:
        """Recompute the inverse and log-determinant of the position marginals (all, or m)."""
        marginal = self.cov[:, self.dims][:, :, self.dims] + self.floor
        if m is None or len(self.cov) != len(getattr(self, "cov_inv", ())):
            self.cov_inv = np.linalg.inv(marginal)
            self.logdet = np.linalg.slogdet(marginal)[1]
        else:
            self.cov_inv[m] = np.linalg.inv(marginal[m])
            self.logdet[m] = np.linalg.slogdet(marginal[m])[1]
        self._refresh_tm()

    def _refresh_tm(self) -> None:
        totals = self.counts.sum(axis=1, keepdims=True)
        self._TM = np.where(totals > 0, self.counts / np.maximum(totals, 1), np.eye(len(self)))
        self.TM_cumulative = np.cumsum(self._TM, axis=1)
