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

from typing import NamedTuple

import numpy as np
from filterpy.kalman import KalmanFilter
from numba import njit

from aif_sumo.agents.afp.configurations import ConfigurationSet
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


@njit(cache=True)
def _filter_step(
    m,
    x,
    u,
    TM_cumulative,
    object_velocity,
    own,
    dt_s,
    obs,
    z,
    z_tilde,
    S,
    S_inv,
    K,
    mean,
    cov_inv,
    logdet,
    injection,
    typical,
):
    """One prediction, update and resampling over all particles, compiled: at 256 particles
    the same steps as numpy array expressions cost several times the SUMO step they drive.

    m: (N,) configurations; x: (N, D) states; u: (3N + 1,) uniform draws; own: (2,) the
    learner's last action; obs: the observed (and configuration) dimensions; S, S_inv, K:
    the shared Kalman level; mean: (M, len(obs)), cov_inv, logdet: the configurations'
    position marginals; typical: (M,) the observation's typicality, which injected particles
    are drawn by. Returns the resampled (m, x), the prediction (m, x̃), log λ(D_n) and the π
    message's mean and covariance in observation space."""
    N, D = x.shape
    M, n_obs = mean.shape
    n_obj = object_velocity.shape[1]
    u_jump, u_resample, u_inject, u_propose = u[:N], u[N], u[N + 1 : 2 * N + 1], u[2 * N + 1 :]
    m_pred = np.empty(N, np.int64)
    predicted = x.copy()
    hx = np.empty((N, n_obs))
    log_w = np.empty(N)
    e = OBJECT_DIMS * n_obj
    for n in range(N):
        # the π message: D_n jumps by its TM row
        j = min(np.searchsorted(TM_cumulative[m[n]], u_jump[n]), M - 1)
        m_pred[n] = j
        # Eq. 3: positions move by the relative velocity, which replaces the velocities
        for i in range(n_obj):
            b = OBJECT_DIMS * i
            for k in range(2):
                rel = object_velocity[j, i, k] - own[k]
                predicted[n, b + k] += rel * dt_s
                predicted[n, b + 2 + k] = rel
        # the right edge falls behind moving left. Not clipped to the observed [0, cap]: a
        # prediction held at the cap cannot tell a learner moving out on a wide road from
        # one standing still, and the filter then misreads the two-object pass on the
        # right (validation: multi_right 58.4, worst run 0.0, with the clip; see the docs)
        predicted[n, e] += own[1] * dt_s
        predicted[n, e + 1] -= own[1] * dt_s
        # λ(D_n) = N(Z; H X̃_n, S) · N(H X̃_n; μ_D, Σ_D)
        for a in range(n_obs):
            hx[n, a] = predicted[n, obs[a]]
        maha = logdet[j]
        for a in range(n_obs):
            for b in range(n_obs):
                maha += (z[a] - hx[n, a]) * S_inv[a, b] * (z[b] - hx[n, b])
                maha += (hx[n, a] - mean[j, a]) * cov_inv[j, a, b] * (hx[n, b] - mean[j, b])
        log_w[n] = -0.5 * maha
    # the π message in observation space: the particles' mean, their spread plus S
    pi_mean = hx.sum(axis=0) / N
    spread = hx - pi_mean
    pi_cov = S + spread.T @ spread / max(N - 1, 1)  # one particle: no spread
    # systematic resampling, then each survivor corrected with the shared Kalman gain
    w = np.exp(log_w - log_w.max())
    cumulative = np.cumsum(w / w.sum())
    proposal = np.cumsum(typical + 1e-12)
    new_m = np.empty(N, np.int64)
    new_x = np.empty((N, D))
    src, corrected_src, corrected = 0, -1, np.empty(D)
    for n in range(N):
        position = (u_resample + n) / N
        while src < N - 1 and cumulative[src] < position:
            src += 1
        new_m[n] = m_pred[src]
        if src != corrected_src:  # sources come in order: each corrected once, however often drawn
            corrected_src = src
            for d in range(D):
                acc = predicted[src, d]
                for a in range(n_obs):
                    acc += K[d, a] * (z[a] - hx[src, a])
                corrected[d] = acc
        new_x[n] = corrected
        # a few particles re-drawn from the configurations the observation is typical of
        if u_inject[n] < injection:
            new_m[n] = min(np.searchsorted(proposal, u_propose[n] * proposal[-1]), M - 1)
            new_x[n] = z_tilde
    return new_m, new_x, m_pred, predicted, log_w, pi_mean, pi_cov


class FilterStep(NamedTuple):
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

    def _kalman(self, z: np.ndarray) -> tuple[np.ndarray, ...]:
        """Gain K, innovation covariance S, its inverse and the posterior P of the level all
        particles share, for the current step since reset (none of them depends on the state
        or the observation filterpy is given)."""
        if self._k == len(self._kalman_steps):
            kf = self.kf
            kf.x, kf.P = np.zeros(kf.dim_x), self.P
            kf.predict()
            kf.update(z)
            self._kalman_steps.append((kf.K.copy(), kf.S.copy(), kf.SI.copy(), kf.P.copy()))
        self._k += 1
        return self._kalman_steps[self._k - 1]

    def step(
        self,
        z: np.ndarray,
        z_tilde: np.ndarray,
        own_velocity: tuple[float, float],
        configs: ConfigurationSet,
        typical: np.ndarray,
    ) -> FilterStep:
        """z: (obs,) observed FP positions; z_tilde: (D,) generalized observation;
        own_velocity: the learner's last action (along s, across d) [m/s]; typical: (M,) the
        observation's typicality under each configuration."""
        K, S, S_inv, P_post = self._kalman(z)
        self.m, self.x, m_predicted, predicted, log_w, pi_mean, pi_cov = _filter_step(
            self.m,
            self.x,
            self.rng.random(3 * self.N + 1),
            configs.TM_cumulative,
            configs.object_velocity,
            own_velocity,
            self.dt_s,
            self.obs,
            z,
            z_tilde,
            S,
            S_inv,
            K,
            configs.position_mean,
            configs.cov_inv,
            configs.logdet,
            self.injection,
            typical,
        )
        self.P = P_post
        return FilterStep(predicted, m_predicted, log_w, pi_mean, pi_cov)

    def predict(self, own_velocity: tuple[float, float], configs: ConfigurationSet) -> FilterStep:
        """A step without an observation (the sensors delivered nothing): the particles move
        by their configurations (the π message) and are weighed by them alone; nothing is
        corrected or injected. The shared Kalman level keeps its schedule (an approximation:
        its covariance would grow by one prediction)."""
        D, n_obs = self.x.shape[1], len(self.obs)
        self.m, self.x, m_predicted, predicted, log_w, pi_mean, pi_cov = _filter_step(
            self.m,
            self.x,
            self.rng.random(3 * self.N + 1),
            configs.TM_cumulative,
            configs.object_velocity,
            own_velocity,
            self.dt_s,
            self.obs,
            np.zeros(n_obs),
            np.zeros(D),
            np.zeros((n_obs, n_obs)),
            np.zeros((n_obs, n_obs)),
            np.zeros((D, n_obs)),
            configs.position_mean,
            configs.cov_inv,
            configs.logdet,
            0.0,
            np.ones(len(configs.logdet)),
        )
        return FilterStep(predicted, m_predicted, log_w, pi_mean, pi_cov)
