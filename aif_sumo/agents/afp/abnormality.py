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
from numba import njit
from scipy.special import chdtrc


@njit(cache=True)
def cosine_similarity(Z: np.ndarray, X: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Eq. 5. Z: (D,) generalized observation; X: (N, D) particle predictions; -> (N,)."""
    z = Z / scale
    out = np.ones(len(X))
    for n in range(len(X)):
        x = X[n] / scale
        denom = np.sqrt((x * x).sum() * (z * z).sum())
        if denom > 0:
            out[n] = (x * z).sum() / denom
    return out


def typicality(Z: np.ndarray, mean: np.ndarray, cov_inv: np.ndarray, dims=None) -> np.ndarray:
    """(M,) χ² tail probability of Z: (D,) under each configuration N(mean[m], cov[m]), on
    the dimensions `dims` of Z (all of them when None)."""
    dims = np.arange(len(Z)) if dims is None else dims
    d2 = mahalanobis2(Z, dims, mean, cov_inv)
    if len(dims) % 2:
        return chdtrc(len(dims), d2)
    return _chi2_tail_even(len(dims), d2)  # every step, over every configuration: compiled


@njit(cache=True)
def _chi2_tail_even(k: int, x: np.ndarray) -> np.ndarray:
    """chdtrc(k, x) for even k, in closed form: e^(−x/2) Σ_{i<k/2} (x/2)^i / i!."""
    out = np.empty(len(x))
    for m in range(len(x)):
        h, term, total = x[m] / 2, 1.0, 1.0
        for i in range(1, k // 2):
            term *= h / i
            total += term
        out[m] = np.exp(-h) * total
    return out


@njit(cache=True)
def mahalanobis2(Z, dims, mean, cov_inv):
    M, D = mean.shape
    out = np.zeros(M)
    for m in range(M):
        for a in range(D):
            for b in range(D):
                out[m] += (Z[dims[a]] - mean[m, a]) * cov_inv[m, a, b] * (Z[dims[b]] - mean[m, b])
    return np.maximum(out, 0.0)


def alpha(cos: float, typical: float) -> float:
    """α in [0, 1] for the particle of highest weight, from its Eq. 5 similarity and the
    typicality of the observation under its configuration."""
    cos = min(max(cos, -1.0), 1.0)  # rounding can put a cosine a hair outside [-1, 1]
    return float(0.5 * (1 + cos) * typical)
