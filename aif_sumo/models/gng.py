"""Growing Neural Gas with utility, GNG-U (Fritzke 1997).

A graph of units that grows towards the data: the winner and its topological neighbours move
towards each sample, edges age and die, a unit is inserted every λ samples where the
accumulated error is largest, and a unit whose utility (how much the error would grow without
it) is tiny against the largest error is removed, so units left behind in an empty region
do not stay. Seeded by a `numpy.random.Generator`; no global random state.

Utility removal is checked every λ samples, just before an insertion, and growth can stop
at a resolution (`min_error`) rather than only at `max_units`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GNGUParams:
    max_units: int = 10
    lambda_: int = 100  # insert a unit every λ samples
    eps_b: float = 0.05  # winner's step towards the sample
    eps_n: float = 0.006  # neighbours' step
    max_age: int = 50  # edges older than this are removed
    alpha: float = 0.5  # error decrease of the two units that get a new neighbour
    beta: float = 0.005  # error and utility decay per sample
    k: float = 3.0  # remove the least useful unit i when max(error) / utility_i > k
    epochs: int = 5
    # Our addition: growth stops while the mean squared distance of the last λ samples to
    # their winner is below this (the resolution asked for); 0 grows up to max_units.
    min_error: float = 0.0


class GNGU:
    """Fit with `fit(X)`; `units` are the reference vectors, `predict(X)` the nearest unit."""

    def __init__(self, params: GNGUParams, rng: np.random.Generator):
        self.params = params
        self.rng = rng
        n = params.max_units
        self.w = np.zeros((0, 0))
        self.alive = np.zeros(n, dtype=bool)
        self.error = np.zeros(n)
        self.utility = np.zeros(n)
        self.age = np.full((n, n), -1, dtype=np.int64)  # -1: no edge
        self.samples_seen = 0
        self.utility_removals = 0
        self._recent_error = 0.0  # squared winner distances since the last insertion check

    @property
    def units(self) -> np.ndarray:
        """(n_units, D) reference vectors of the living units."""
        return self.w[self.alive]

    def fit(self, X: np.ndarray) -> GNGU:
        """X: (N, D). Starts from two random samples, then `epochs` shuffled passes."""
        X = np.asarray(X, dtype=float)
        if len(X) < 2:
            raise ValueError("GNG-U needs at least two samples")
        self.w = np.zeros((self.params.max_units, X.shape[1]))
        first, second = self.rng.choice(len(X), size=2, replace=False)
        self._add(X[first])
        self._add(X[second])
        self._connect(0, 1)
        return self.partial_fit(X)

    def partial_fit(self, X: np.ndarray) -> GNGU:
        for _ in range(self.params.epochs):
            for x in X[self.rng.permutation(len(X))]:
                self._adapt(x)
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        """(N,) index into `units` of each sample's nearest unit."""
        units = self.units
        d2 = ((np.asarray(X, dtype=float)[:, None, :] - units[None, :, :]) ** 2).sum(-1)
        return d2.argmin(axis=1)

    # --- the algorithm -----------------------------------------------------------------

    def _adapt(self, x: np.ndarray) -> None:
        p = self.params
        d2 = ((self.w - x) ** 2).sum(axis=1)
        d2[~self.alive] = np.inf
        s1, s2 = np.argpartition(d2, 1)[:2]
        if d2[s2] < d2[s1]:
            s1, s2 = s2, s1
        neighbours = np.flatnonzero(self.age[s1] >= 0)
        self.age[s1, neighbours] += 1
        self.age[neighbours, s1] += 1
        self.error[s1] += d2[s1]
        self._recent_error += d2[s1]
        self.utility[s1] += d2[s2] - d2[s1]
        self.w[s1] += p.eps_b * (x - self.w[s1])
        self.w[neighbours] += p.eps_n * (x - self.w[neighbours])
        self._connect(s1, s2)
        self._remove_old_edges()
        self.samples_seen += 1
        if self.samples_seen % p.lambda_ == 0:
            self._remove_useless()
            if self._recent_error / p.lambda_ > p.min_error:
                self._insert()
            self._recent_error = 0.0
        self.error *= 1 - p.beta
        self.utility *= 1 - p.beta

    def _add(self, w: np.ndarray, error: float = 0.0, utility: float = 0.0) -> int:
        i = int(np.flatnonzero(~self.alive)[0])
        self.alive[i] = True
        self.w[i] = w
        self.error[i] = error
        self.utility[i] = utility
        self.age[i, :] = self.age[:, i] = -1
        return i

    def _connect(self, a: int, b: int) -> None:
        self.age[a, b] = self.age[b, a] = 0

    def _remove(self, i: int) -> None:
        self.alive[i] = False
        self.age[i, :] = self.age[:, i] = -1

    def _remove_old_edges(self) -> None:
        self.age[self.age > self.params.max_age] = -1
        lonely = self.alive & ~(self.age >= 0).any(axis=1)
        for i in np.flatnonzero(lonely):
            self._remove(i)

    def _remove_useless(self) -> None:
        if self.alive.sum() <= 2:
            return
        living = np.flatnonzero(self.alive)
        i = living[self.utility[living].argmin()]
        if self.error[living].max() > self.params.k * self.utility[i]:
            self._remove(i)
            self.utility_removals += 1

    def _insert(self) -> None:
        if self.alive.all():
            return
        living = np.flatnonzero(self.alive)
        q = living[self.error[living].argmax()]
        neighbours = np.flatnonzero(self.age[q] >= 0)
        if len(neighbours) == 0:
            return
        f = neighbours[self.error[neighbours].argmax()]
        self.error[q] *= 1 - self.params.alpha
        self.error[f] *= 1 - self.params.alpha
        r = self._add(
            (self.w[q] + self.w[f]) / 2, self.error[q], (self.utility[q] + self.utility[f]) / 2
        )
        self.age[q, f] = self.age[f, q] = -1
        self._connect(q, r)
        self._connect(r, f)
