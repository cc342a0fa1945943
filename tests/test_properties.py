"""Properties on random inputs (hypothesis): the filters, GNG-U, the TM and the KL never give
NaN or inf, probabilities stay probabilities, covariances stay positive definite."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aif_sumo.agents.afp import abnormality, free_energy
from aif_sumo.agents.afp.configurations import ConfigurationSet, transition_matrix
from aif_sumo.agents.afp.particle_filter import ParticleFilter, observation_indices
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS
from aif_sumo.models.gng import GNGU, GNGUParams
from aif_sumo.models.nff import NullForceFilter

seeds = st.integers(0, 2**32 - 1)
variances = st.floats(1e-6, 10.0)


def _positive_definite(S: np.ndarray) -> bool:
    return np.allclose(S, S.T, atol=1e-9) and np.linalg.eigvalsh(S).min() > 0


def _spd(rng, d, scale=1.0):
    A = rng.standard_normal((d, d)) * scale
    return A @ A.T + 0.1 * np.eye(d)


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 3), st.integers(2, 40), variances, variances, st.floats(0.1, 1e3))
def test_the_nff_stays_finite_and_its_covariance_positive(seed, n, T, R, Q, spread):
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((T, n, 2)) * spread
    nff = NullForceFilter(z[0], (R, R), (Q, Q))
    for k in range(1, T):
        position, innovation = nff.step(z[k])
        assert np.isfinite(position).all() and np.isfinite(innovation).all()
        position_cov = nff.P[:2, :2]
        assert _positive_definite(position_cov)
        assert np.linalg.eigvalsh(nff.P).min() > -1e-12  # the velocity block may be singular


def _configurations(rng, n_objects, M):
    D = OBJECT_DIMS * n_objects + EDGE_DIMS
    dims = observation_indices(n_objects)
    mean = rng.standard_normal((M, D)) * 10
    cov = np.stack([_spd(rng, D) for _ in range(M)])
    counts = rng.integers(0, 5, (M, M)).astype(float)
    floor = np.full(len(dims), 0.3)
    velocity = rng.standard_normal((M, n_objects, 2))
    return ConfigurationSet(mean, cov, velocity, counts, dims, floor, 2.0), D


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 2), st.integers(1, 8), st.integers(1, 64), st.integers(2, 15))
def test_the_particle_filter_keeps_finite_weights_and_a_positive_predictive(
    seed, n_objects, M, particles, steps
):
    rng = np.random.default_rng(seed)
    configs, D = _configurations(rng, n_objects, M)
    obs = observation_indices(n_objects)
    R = np.full(len(obs), 1e-3)
    pf = ParticleFilter(particles, n_objects, 0.2, R, 1.0, 0.05, np.random.default_rng(seed))
    z_tilde = rng.standard_normal(D) * 10
    pf.reset(z_tilde, configs, configs.typicality(z_tilde))
    for _ in range(steps):
        z_tilde = z_tilde + rng.standard_normal(D)  # anything, however unlikely
        typical = configs.typicality(z_tilde)
        assert ((typical >= 0) & (typical <= 1)).all()
        fs = pf.step(z_tilde[obs], z_tilde, tuple(rng.standard_normal(2)), configs, typical)
        assert ((fs.configuration >= 0) & (fs.configuration < M)).all()
        assert np.isfinite(fs.predicted).all() and np.isfinite(fs.log_weight.max())
        assert np.isfinite(fs.pi_mean).all() and _positive_definite(fs.pi_cov)
        kl = free_energy.kl_from_observation(z_tilde[obs], R, fs.pi_mean, fs.pi_cov)
        F = free_energy.normalised(kl, 10.0)
        assert np.isfinite(kl) and kl >= -1e-9 and 0 <= F <= 1


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 6), st.floats(1e-3, 1e3))
def test_the_kl_is_finite_and_non_negative(seed, d, spread):
    rng = np.random.default_rng(seed)
    z, mu = rng.standard_normal(d) * spread, rng.standard_normal(d) * spread
    R = rng.uniform(1e-6, 1.0, d)
    kl = free_energy.kl_from_observation(z, R, mu, _spd(rng, d, spread))
    assert np.isfinite(kl) and kl >= -1e-9
    assert 0 <= free_energy.normalised(kl, 10.0) <= 1


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 40), st.floats(0, 1e6))
def test_the_tm_is_a_stochastic_matrix(seed, M, scale):
    counts = np.random.default_rng(seed).random((M, M)) * scale
    counts[counts < scale / 2] = 0  # rows never left, too
    TM = transition_matrix(counts)
    assert np.isfinite(TM).all() and ((TM >= 0) & (TM <= 1)).all()
    assert np.allclose(TM.sum(axis=1), 1)


@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(2, 150), st.integers(1, 4), st.integers(2, 12), st.floats(1e-3, 1e3))
def test_gng_u_units_are_finite_and_every_sample_has_one(seed, N, d, max_units, spread):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((N, d)) * spread
    params = GNGUParams(max_units=max_units, lambda_=10, epochs=2)
    gng = GNGU(params, np.random.default_rng(seed)).fit(X)
    units = gng.units
    assert 2 <= len(units) <= max_units and np.isfinite(units).all()
    labels = gng.predict(X)
    assert ((labels >= 0) & (labels < len(units))).all()


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 6))
def test_alpha_is_a_probability(seed, d):
    rng = np.random.default_rng(seed)
    z, x = rng.standard_normal(d) * 100, rng.standard_normal((1, d)) * 100
    cos = abnormality.cosine_similarity(z, x, rng.uniform(0.1, 10, d))[0]
    typical = rng.random()
    a = abnormality.alpha(cos, typical)
    assert np.isfinite(a) and 0 <= a <= 1
