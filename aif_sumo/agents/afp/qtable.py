"""The probabilistic Q-table of the AFP agent: one distribution over actions per configuration.

Rows are P(a | D). Eq. 8 gives the new value of the entry just used,
Q* = (1 − η) P(a_{k−1} | D_{k−1}) + η [(1 − F_k) + γ max_a P(a | D_k)],
and the row is renormalised so it stays a distribution. Rows are added as novel
configurations are met while exploring; those learn from how their episode ended
(`QTable.reinforce`, see `afp`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def move_towards(row: np.ndarray, action: int, target: float, eta: float) -> np.ndarray:
    """The row with P(action) moved a share `eta` of the way to `target`, renormalised.
    row: (A,) a distribution; returns a distribution."""
    new = row.copy()
    new[action] = (1 - eta) * row[action] + eta * target
    return new / new.sum()


def eq8(
    row: np.ndarray, action: int, F: float, next_best: float, eta: float, gamma: float
) -> np.ndarray:
    """The row P(· | D_{k−1}) after Eq. 8 for `action`; next_best = max_a P(a | D_k), 0 at the
    end of an episode."""
    return move_towards(row, action, (1 - F) + gamma * next_best, eta)


@njit(cache=True)
def _argmax(row: np.ndarray) -> tuple[int, int]:
    """(the first best index, how many share the best value): the greedy choice every step."""
    best, ties = 0, 1
    for a in range(1, len(row)):
        if row[a] > row[best]:
            best, ties = a, 1
        elif row[a] == row[best]:
            ties += 1
    return best, ties


def greedy(row: np.ndarray, rng: np.random.Generator) -> int:
    """The index of the largest value in `row`, ties broken at random (no draw without one)."""
    a, ties = _argmax(row)
    if ties == 1:  # the common case
        return a
    best = np.flatnonzero(row == row[a])
    return int(best[rng.integers(len(best))])  # rng.choice(best)'s draw, at a third of its cost


class QTable:
    """rows: (n_configurations, n_actions); each row sums to 1."""

    def __init__(self, rows: np.ndarray):
        rows = np.asarray(rows, dtype=float)
        self._rows = [r / r.sum() for r in rows]

    @property
    def P(self) -> np.ndarray:
        return np.array(self._rows)

    def __len__(self) -> int:
        return len(self._rows)

    def row(self, row: int) -> np.ndarray:
        """P(· | D_row), read-only."""
        return self._rows[row]

    def add_row(self, prior: np.ndarray) -> int:
        self._rows.append(np.asarray(prior, dtype=float) / np.sum(prior))
        return len(self._rows) - 1

    def best(self, row: int, rng: np.random.Generator) -> int:
        """argmax_a P(a | D), ties broken at random."""
        return greedy(self._rows[row], rng)

    def max(self, row: int) -> float:
        return float(self._rows[row].max())

    def update(
        self, row: int, action: int, F: float, next_row: int | None, eta: float, gamma: float
    ) -> None:
        next_best = 0.0 if next_row is None else self.max(next_row)
        self._rows[row] = eq8(self._rows[row], action, F, next_best, eta, gamma)

    def reinforce(self, row: int, action: int, target: float, eta: float) -> None:
        self._rows[row] = move_towards(self._rows[row], action, target, eta)

    def sample(self, row: int, rng: np.random.Generator, precision: float = 1.0) -> int:
        """An action drawn from P(a | D)^precision, renormalised: P itself at precision 1,
        nearer the greedy choice above it."""
        r = self._rows[row]
        if precision != 1.0:  # scaled by the largest first, so no precision underflows it
            r = (r / r.max()) ** precision
            r = r / r.sum()
        return draw(r, rng)


def draw(p: np.ndarray, rng: np.random.Generator) -> int:
    """An index drawn from the distribution p: (A,): the draw of `rng.choice(len(p), p=p)`,
    the same number from the same generator, without its checks of p (half its cost, on a
    path every exploring step takes)."""
    cdf = np.cumsum(p)
    cdf /= cdf[-1]
    return int(cdf.searchsorted(rng.random(), side="right"))
