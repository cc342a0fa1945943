import numpy as np
import pytest

from aif_sumo.models.gng import GNGU, GNGUParams

CENTRES = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 6.0], [6.0, 6.0]])


def _blobs(seed=0, n=400, sigma=0.3):
    rng = np.random.default_rng(seed)
    return np.vstack([c + sigma * rng.standard_normal((n, 2)) for c in CENTRES])


def test_well_separated_blobs_get_one_unit_each_near_the_centre():
    X = _blobs()
    # min_error: above one well-placed unit per blob (2 sigma^2 plus the neighbours' pull),
    # far below one unit short (a blob ~6 away)
    params = GNGUParams(max_units=20, min_error=2.0, beta=0.005, epochs=4, eps_n=0.002)
    gng = GNGU(params, np.random.default_rng(1)).fit(X)
    units = gng.units
    assert len(units) == len(CENTRES)
    nearest = np.linalg.norm(units[:, None] - CENTRES[None], axis=-1).argmin(axis=1)
    assert sorted(nearest) == [0, 1, 2, 3]  # one per blob
    # the neighbours' pull (eps_n) biases units towards each other by ~0.4 here; the
    # clusters' sample means are exact
    assert np.linalg.norm(units - CENTRES[nearest], axis=1).max() < 0.6
    labels = gng.predict(X)
    means = np.stack([X[labels == i].mean(axis=0) for i in range(4)])
    assert np.linalg.norm(means - CENTRES[nearest], axis=1).max() < 0.05


def test_a_unit_stranded_in_an_empty_region_is_removed_by_the_utility_rule():
    X = _blobs(n=300)
    # edges never age out, so only the utility rule can remove a unit
    params = GNGUParams(max_units=5, max_age=10**9, epochs=2, min_error=2.0, beta=0.005)
    gng = GNGU(params, np.random.default_rng(1)).fit(X)
    assert len(gng.units) == 4
    stranded = gng._add(np.array([30.0, -30.0]))
    gng._connect(stranded, int(np.flatnonzero(gng.alive)[0]))
    assert len(gng.units) == 5
    before = gng.utility_removals
    gng.partial_fit(X)
    assert gng.utility_removals > before
    assert len(gng.units) == 4
    assert np.linalg.norm(gng.units - [30.0, -30.0], axis=1).min() > 20


def test_same_generator_same_units():
    X = _blobs()
    a = GNGU(GNGUParams(epochs=1), np.random.default_rng(5)).fit(X).units
    b = GNGU(GNGUParams(epochs=1), np.random.default_rng(5)).fit(X).units
    c = GNGU(GNGUParams(epochs=1), np.random.default_rng(6)).fit(X).units
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_growth_stops_at_max_units():
    gng = GNGU(GNGUParams(max_units=3, epochs=2), np.random.default_rng(0)).fit(_blobs())
    assert len(gng.units) == 3


def test_needs_two_samples():
    with pytest.raises(ValueError):
        GNGU(GNGUParams(), np.random.default_rng(0)).fit(np.zeros((1, 2)))
