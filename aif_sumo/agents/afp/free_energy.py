"""Free energy (paper Eq. 7): KL between the diagnostic and the predictive message.

F = KL(λ(X̃_k) ‖ π(X̃_k)) with λ = N(Z_k, R) (what the sensor says) and π the Gaussian of
the particles' prediction, both in observation space, in closed form. It is normalised to
[0, 1] as F = 1 − exp(−KL / scale): 0 when prediction and observation agree, 1/e short of 1
at `scale` nats, monotone in between. The agent's prior preference adds the ends the paper's
reward 1 − F cannot see: a collision, leaving the road or a timeout is F = 1, an overtake
F = 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def gaussian_kl(mu0: np.ndarray, S0: np.ndarray, mu1: np.ndarray, S1: np.ndarray) -> float:
    """KL(N(mu0, S0) ‖ N(mu1, S1)) in nats; mu: (d,), S: (d, d) positive definite."""
    d = len(mu0)
    L1 = np.linalg.cholesky(S1)
    solve = np.linalg.solve
    # tr(S1^-1 S0) and the Mahalanobis term through the Cholesky factor of S1
    A = solve(L1, np.linalg.cholesky(S0))
    diff = solve(L1, mu1 - mu0)
    logdet = 2 * (np.log(np.diag(L1)).sum() - np.log(np.diag(np.linalg.cholesky(S0))).sum())
    return float(0.5 * ((A * A).sum() + diff @ diff - d + logdet))


@njit(cache=True)
def kl_from_observation(z: np.ndarray, R_diag: np.ndarray, mu: np.ndarray, S: np.ndarray) -> float:
    """KL(N(z, diag(R)) ‖ N(mu, S)): `gaussian_kl` for a diagonal first covariance, the case
    of Eq. 7 on every step, with one Cholesky factorisation (compiled: it runs every step)."""
    d = len(z)
    L = np.linalg.cholesky(S)
    B = np.empty((d, d + 1))
    for i in range(d):
        for j in range(d):
            B[i, j] = np.sqrt(R_diag[i]) if i == j else 0.0
        B[i, d] = mu[i] - z[i]
    # forward substitution L A = B: tr(S^-1 R) and the Mahalanobis term from A
    A = np.empty_like(B)
    for i in range(d):
        for j in range(d + 1):
            acc = B[i, j]
            for k in range(i):
                acc -= L[i, k] * A[k, j]
            A[i, j] = acc / L[i, i]
    trace = (A[:, :d] ** 2).sum()
    maha = (A[:, d] ** 2).sum()
    logdet = 2 * np.log(np.diag(L)).sum() - np.log(R_diag).sum()
    return 0.5 * (trace + maha - d + logdet)


def normalised(kl: float, scale_nats: float) -> float:
    """F in [0, 1] from a KL in nats."""
    return 1.0 - math.exp(-max(kl, 0.0) / scale_nats)
