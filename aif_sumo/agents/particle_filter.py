"""A Markov-jump particle filter over configurations (paper §2.2).

Each particle holds a configuration D_n and a continuous First-Person state X̃_n. One step:
- prediction: D_n jumps by its TM row (the π message), X̃_n moves by Eq. 3 with the objects'
  velocity in D_n and the learner's own last action;
- update: λ(D_n) = λ(X̃_n) P(X̃_n | D_n) with λ(X̃_n) = N(Z; H X̃_n, S), then systematic
  resampling, and each particle's state corrected with the Kalman gain all particles share
  (they share A, Q, H and R, so one filterpy step gives it);
- a few particles are re-drawn each step from the configurations the observation is most
  typical of, so the filter finds its way into configurations the TM does not lead to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from aif_sumo.agents.configurations import ConfigurationSet
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS


def observation_indices(n_objects: int) -> np.ndarray:
    """The observed dimensions of the FP state: each object's (Δs, Δd) and both edges."""
    blocks = [OBJECT_DIMS * i + k for i in range(n_objects) for k in (0, 1)]
    edges = [OBJECT_DIMS * n_objects + k for k in range(EDGE_DIMS)]
    return np.array(blocks + edges)


def dynamics(n_objects: int) -> np.ndarray:
    """Eq. 3's A for the FP state: positions hold, velocities are replaced by the control."""
    D = OBJECT_DIMS * n_objects + EDGE_DIMS
    A = np.eye(D)
    for i in range(n_objects):
        A[OBJECT_DIMS * i + 2, OBJECT_DIMS * i + 2] = 0
        A[OBJECT_DIMS * i + 3, OBJECT_DIMS * i + 3] = 0
    return A


def predict_states(
    x: np.ndarray, object_velocity: np.ndarray, own_velocity: np.ndarray, dt_s: float
) -> np.ndarray:
    """Eq. 3 for every particle. x: (N, D); object_velocity: (N, n, 2) from each particle's
    configuration; own_velocity: (2,) the learner's last action [m/s]."""
    n = object_velocity.shape[1]
    out = x.copy()
    rel = object_velocity - own_velocity  # ẋ^O − ẋ^L
    for i in range(n):
        b = OBJECT_DIMS * i
        out[:, b : b + 2] = x[:, b : b + 2] + rel[:, i] * dt_s
        out[:, b + 2 : b + 4] = rel[:, i]
    e = OBJECT_DIMS * n
    out[:, e] += own_velocity[1] * dt_s  # distance to the right edge grows moving left
    out[:, e + 1] -= own_velocity[1] * dt_s
    return out


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of N particles drawn by systematic resampling; weights: (N,) sum to 1."""
    N = len(weights)
    positions = (rng.random() + np.arange(N)) / N
    return np.minimum(np.searchsorted(np.cumsum(weights), positions), N - 1)


@dataclass(frozen=True)
class FilterStep:
    predicted: np.ndarray  # (N, D) X̃_{k,n} before the observation
    configuration: np.ndarray  # (N,) D_n after the π message, the configuration of each row
    log_weight: np.ndarray  # (N,) log λ(D_n), up to a constant
    pi_mean: np.ndarray  # predictive message in observation space
    pi_cov: np.ndarray


class ParticleFilter:
    def __init__(
        self,
        n_particles: int,
        n_objects: int,
        dt_s: float,
        R_obs: np.ndarray,
        velocity_sigma_mps: float,
        injection: float,
        rng: np.random.Generator,
    ):
        self.N = n_particles
        self.n_objects = n_objects
        self.dt_s = dt_s
        self.obs = observation_indices(n_objects)
        D = OBJECT_DIMS * n_objects + EDGE_DIMS
        self.H = np.eye(D)[self.obs]
        self.A = dynamics(n_objects)
        self.R = np.diag(R_obs)
        q = np.full(D, 1e-4)  # the learner knows its own motion: edges barely drift
        for i in range(n_objects):
            b = OBJECT_DIMS * i
            q[b : b + 2] = (velocity_sigma_mps * dt_s) ** 2
            q[b + 2 : b + 4] = velocity_sigma_mps**2
        self.Q = np.diag(q)
        self.injection = injection
        self.rng = rng
        # the Kalman level all particles share: one filter gives the gain and covariances
        self.kf = KalmanFilter(dim_x=D, dim_z=len(self.obs))
        self.kf.F, self.kf.H, self.kf.Q, self.kf.R = self.A, self.H, self.Q, self.R
        self.m = np.zeros(n_particles, dtype=np.int64)
        self.x = np.zeros((n_particles, D))
        self.P = self.Q.copy()
        # K, S, S^-1 and P per step since reset: they do not depend on the data, so every
        # episode runs through the same sequence, computed once by filterpy
        self._kalman_steps: list[tuple[np.ndarray, ...]] = []
        self._k = 0

    def reset(self, z_tilde: np.ndarray, configs: ConfigurationSet, typical: np.ndarray) -> None:
        """Particles start at the generalized observation, in the configurations it fits
        (`typical`: (M,) the observation's typicality under each configuration)."""
        self.m = self._propose(typical, self.N)
        self.x = np.tile(z_tilde, (self.N, 1))
        self.P = self.A @ self.Q @ self.A.T + self.Q
        self._k = 0

    def _propose(self, typical: np.ndarray, n: int) -> np.ndarray:
        cumulative = np.cumsum(typical + 1e-12)
        return np.searchsorted(cumulative, self.rng.random(n) * cumulative[-1])

    def _kalman(self, mean: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ...]:
        """Gain K, innovation covariance S, its inverse and the posterior P of the level all
        particles share, for the current step since reset."""
        if self._k == len(self._kalman_steps):
            kf = self.kf
            kf.x, kf.P = mean, self.P
            kf.predict()
            kf.update(z)
            self._kalman_steps.append((kf.K.copy(), kf.S.copy(), kf.SI.copy(), kf.P.copy()))
        self._k += 1
        return self._kalman_steps[self._k - 1]

    def step(
        self,
        z: np.ndarray,
        z_tilde: np.ndarray,
        own_velocity: np.ndarray,
        configs: ConfigurationSet,
        typical: np.ndarray,
    ) -> FilterStep:
        """z: (obs,) observed FP positions; z_tilde: (D,) generalized observation;
        typical: (M,) its typicality under each configuration."""
        rng = self.rng
        # prediction: the π message, then Eq. 3
        u = rng.random(self.N)[:, None]
        self.m = np.minimum((configs.TM_cumulative[self.m] < u).sum(axis=1), len(configs) - 1)
        predicted = predict_states(self.x, configs.object_velocity[self.m], own_velocity, self.dt_s)
        K, S, S_inv, P_post = self._kalman(predicted.mean(axis=0), z)
        hx = predicted @ self.H.T
        spread = hx - hx.mean(axis=0)
        pi_cov = S + spread.T @ spread / (self.N - 1)
        # update: λ(D_n) = N(Z; H X̃_n, S) · N(X̃_n; μ_D, Σ_D)
        innov = z - hx
        log_w = -0.5 * ((innov @ S_inv) * innov).sum(axis=1)
        log_w += configs.log_density(predicted, self.m)
        w = np.exp(log_w - log_w.max())
        keep = systematic_resample(w / w.sum(), rng)
        m_predicted = self.m
        self.m = self.m[keep]
        self.x = predicted[keep] + innov[keep] @ K.T
        self.P = P_post
        fresh = rng.random(self.N) < self.injection
        if fresh.any():
            self.m[fresh] = self._propose(typical, int(fresh.sum()))
            self.x[fresh] = z_tilde
        return FilterStep(predicted, m_predicted, log_w, hx.mean(axis=0), pi_cov)
