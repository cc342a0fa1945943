"""Interval estimates for the evaluation's percentages: over test episodes (Wilson) and over
training seeds (bootstrap).

rliable itself is not used: its 1.2 release imports arch, whose 7.2 fails to import beside
pandas 3; for one scenario at a time its stratified bootstrap is scipy's over seeds.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binomtest, bootstrap

RESAMPLES = 10_000


def wilson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion `successes / n` (95% by default)."""
    if n <= 0:
        raise ValueError("a proportion needs at least one trial")
    ci = binomtest(int(successes), int(n)).proportion_ci(
        confidence_level=confidence, method="wilson"
    )
    return float(ci.low), float(ci.high)


def bootstrap_mean(
    values: np.ndarray, rng: np.random.Generator, confidence: float = 0.95
) -> tuple[float, float]:
    """The percentile bootstrap interval of the mean of `values` (n,), one per training seed:
    for one task, the stratified bootstrap over runs of rliable (Agarwal et al. 2021)."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        raise ValueError("an interval over seeds needs at least two seeds")
    if np.ptp(values) == 0:  # every seed alike: nothing to resample
        return float(values[0]), float(values[0])
    ci = bootstrap(
        (values,),
        np.mean,
        confidence_level=confidence,
        n_resamples=RESAMPLES,
        method="percentile",
        random_state=rng,
    ).confidence_interval
    return float(ci.low), float(ci.high)


def bootstrap_difference(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator, confidence: float = 0.95
) -> tuple[float, float]:
    """The percentile bootstrap interval of mean(a) − mean(b), each resampled over its own
    training seeds (the two methods' runs are independent)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if min(len(a), len(b)) < 2:
        raise ValueError("an interval over seeds needs at least two seeds of each method")
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        return float(a[0] - b[0]), float(a[0] - b[0])

    def difference(x, y, axis=-1):
        return np.mean(x, axis=axis) - np.mean(y, axis=axis)

    ci = bootstrap(
        (a, b),
        difference,
        confidence_level=confidence,
        n_resamples=RESAMPLES,
        method="percentile",
        random_state=rng,
    ).confidence_interval
    return float(ci.low), float(ci.high)
