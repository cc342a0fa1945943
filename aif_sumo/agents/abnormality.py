"""Abnormality (paper Eq. 5) and the exploration rate ε = 1 − α.

cos θ_n = Z̃ · X̃_n / (‖Z̃‖ ‖X̃_n‖) compares the generalized observation with each particle's
prediction, on features divided by their spread in the demonstrations so that metres and
metres per second weigh alike.

The particle of highest weight λ(D_n) gives the active configuration D̊_k; α_k is its weight
on an absolute scale, not its share among particles (normalising over particles would call
the best of a bad lot "expected"): (1 + cos θ_n) / 2 times how typical the observation is of
D̊_k, the χ² tail probability of its Mahalanobis distance — 1 at the configuration's mean,
1/2 at its median distance, 0 for what the model never saw.
"""

from __future__ import annotations

import numpy as np
from scipy.special import chdtrc


def cosine_similarity(Z: np.ndarray, X: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Eq. 5. Z: (D,) generalized observation; X: (N, D) particle predictions; -> (N,)."""
    z = Z / scale
    x = X / scale
    denom = np.linalg.norm(x, axis=1) * np.linalg.norm(z)
    return np.where(denom > 0, x @ z / np.maximum(denom, 1e-300), 1.0)


def typicality(Z: np.ndarray, mean: np.ndarray, cov_inv: np.ndarray) -> np.ndarray:
    """(M,) χ² tail probability of Z: (D,) under each configuration N(mean[m], cov[m])."""
    diff = Z[None, :] - mean
    maha2 = (np.matmul(diff[:, None, :], cov_inv)[:, 0, :] * diff).sum(axis=1)
    return chdtrc(Z.shape[0], np.maximum(maha2, 0.0))


def alpha(cos: float, typical: float) -> float:
    """α in [0, 1] for the particle of highest weight, from its Eq. 5 similarity and the
    typicality of the observation under its configuration."""
    return float(0.5 * (1 + cos) * typical)
