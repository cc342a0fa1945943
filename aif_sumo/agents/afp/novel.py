"""The novel situations D^+ (Eq. 6's exploration): an abnormal observation falls in the
one it is near, or starts a new one."""

from __future__ import annotations

import numpy as np
from numba import njit


class NovelSituations:
    """The D^+, as leaders: an observation within `radius` (scaled Euclidean distance over the
    position dimensions) of one met before is the same one. A model's learned configurations
    are the D^+ of its training, led by their means."""

    def __init__(self, dims: np.ndarray, scale: np.ndarray, radius: float, learned: np.ndarray):
        self.dims, self.scale, self.radius = dims, scale[dims], radius
        self._leaders = learned[:, dims] / self.scale  # rows past len(self) are room to grow
        self._n = len(learned)

    def __len__(self) -> int:
        return self._n

    @property
    def leaders(self) -> np.ndarray:
        return self._leaders[: self._n]

    def assign(self, z_tilde: np.ndarray, grow: bool = True) -> tuple[int | None, bool]:
        """(index, is_new) of the D^+ the observation falls in; without `grow`, the nearest
        one however far (None if there is none)."""
        x = z_tilde[self.dims] / self.scale
        if self._n:
            j, d = _nearest(self._leaders, self._n, x)
            if d <= self.radius or not grow:
                return j, False
        if not grow:
            return None, False
        if self._n == len(self._leaders):  # thousands of D^+ by the end: double, not copy
            room = np.empty((max(self._n, 16), len(x)))
            self._leaders = np.vstack([self._leaders, room])
        self._leaders[self._n] = x
        self._n += 1
        return self._n - 1, True


@njit(cache=True)
def _nearest(leaders: np.ndarray, n: int, x: np.ndarray) -> tuple[int, float]:
    """(index, Euclidean distance) of the nearest of the first n leaders to x (the first of
    equals), with numpy's own sums: np.linalg.norm(leaders[:n] - x, axis=1).argmin()."""
    best, best_d = 0, np.inf
    for i in range(n):
        total = 0.0
        for k in range(len(x)):
            diff = leaders[i, k] - x[k]
            total += diff * diff
        d = np.sqrt(total)
        if d < best_d:
            best, best_d = i, d
    return best, best_d
