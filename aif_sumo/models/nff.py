"""Null Force Filter (paper §2.1, Eq. 2): a Kalman filter that assumes the agent is at rest.

The state is the generalized state X̃ = [x, ẋ] (x in the road frame, d = 2), the dynamics
A = [[I, 0], [0, 0]] predict "no motion", and H = [I 0] observes the position (Eq. 1). Because
the filter expects no motion, its innovation Z − H X̃ is the displacement over one step, so
innovation / dt is the agent's velocity: the generalized error the vocabularies are built on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy import kalman
from numba import njit

D = 2  # road frame (s, d)
A = np.block([[np.eye(D), np.zeros((D, D))], [np.zeros((D, D)), np.zeros((D, D))]])
H = np.hstack([np.eye(D), np.zeros((D, D))])


@dataclass(frozen=True)
class NFFResult:
    position: np.ndarray  # (T, 2) filtered position [m]
    innovation: np.ndarray  # (T, 2) Z_k − H X̃_k|k−1 [m]: the generalized error
    velocity: np.ndarray  # (T, 2) innovation / dt [m/s]

    @property
    def generalized_state(self) -> np.ndarray:
        """(T, 4): [filtered position, innovation / dt]."""
        return np.hstack([self.position, self.velocity])


class NullForceFilter:
    """The NFF one observation at a time (the online agent's view); see `null_force_filter`.

    z0: (d,) one agent's first observation, or (n, d) for n agents filtered side by side.
    The gain does not depend on the data, only on the number of steps since the start, so
    filters with the same R and Q share it, and so can later filters through `gains`:
    filterpy computes each step's gain once and every filter applies it."""

    def __init__(self, z0: np.ndarray, R_m2, Q_m2, gains: list[np.ndarray] | None = None):
        z0 = np.asarray(z0, dtype=float)
        d = z0.shape[-1]
        self.F = np.block([[np.eye(d), np.zeros((d, d))], [np.zeros((d, d)), np.zeros((d, d))]])
        self.H = np.hstack([np.eye(d), np.zeros((d, d))])
        self.R = np.diag(R_m2)
        self.Q = np.diag([*Q_m2, *np.zeros(d)])
        self.x = np.concatenate([z0, np.zeros_like(z0)], axis=-1)
        self.P = np.diag([*R_m2, *np.zeros(d)])
        self.gains = [] if gains is None else gains
        self.k = 0

    def step(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filter the next observation (shaped as z0); returns (filtered position,
        innovation)."""
        self.x, y = correct(self.x, z, self.gain())
        return self.x[..., : z.shape[-1]], y

    def gain(self) -> np.ndarray:
        """The next step's Kalman gain (filterpy's, computed once per step since the start
        and shared), for a caller that applies it itself (`correct`) and sets `x`."""
        if self.k == len(self.gains):
            d = self.x.shape[-1] // 2
            x, P = kalman.predict(np.zeros(2 * d), self.P, F=self.F, Q=self.Q)
            _, self.P, _, K, *_ = kalman.update(
                x, P, np.zeros(d), self.R, H=self.H, return_all=True
            )
            self.gains.append(K)
        self.k += 1
        return self.gains[self.k - 1]


@njit(cache=True)
def correct(x: np.ndarray, z: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corrected states and the innovations; x: (..., 2d), z: (..., d). F X̃ holds the
    position and predicts no motion, so the innovation is z minus the last position."""
    d = z.shape[-1]
    y = z - x[..., :d]
    out = y @ K.T
    out[..., :d] += x[..., :d]
    return out, y


def null_force_filter(
    z: np.ndarray, dt_s: float, R_m2, Q_m2, gains: list[np.ndarray] | None = None
) -> NFFResult:
    """Filter one agent's observations `z: (T, d)` taken every `dt_s` seconds (d = 2 here).

    R_m2: (d,) sensor noise variances; Q_m2: (d,) process noise variances of the position,
    which must be large enough to let a moving agent through a filter that expects rest.
    The first step has no earlier observation to differ from, so it takes the second step's
    velocity.
    """
    z = np.asarray(z, dtype=float)
    nff = NullForceFilter(z[0], R_m2, Q_m2, gains)
    position = np.empty_like(z)
    innovation = np.zeros_like(z)
    position[0] = z[0]
    for k in range(1, len(z)):
        position[k], innovation[k] = nff.step(z[k])
    velocity = innovation / dt_s
    if len(z) > 1:
        velocity[0] = velocity[1]
    return NFFResult(position, innovation, velocity)
