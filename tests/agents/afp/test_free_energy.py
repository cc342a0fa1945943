import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aif_sumo.agents.afp.free_energy import gaussian_kl, kl_from_observation, normalised


def _spd(rng, d):
    A = rng.standard_normal((d, d))
    return A @ A.T + 0.5 * np.eye(d)


def test_closed_form_kl_matches_monte_carlo():
    rng = np.random.default_rng(0)
    d = 4
    mu0, mu1 = rng.standard_normal(d), rng.standard_normal(d)
    S0, S1 = _spd(rng, d), _spd(rng, d)
    x = rng.multivariate_normal(mu0, S0, size=400_000)

    def logpdf(x, mu, S):
        diff = x - mu
        maha = np.einsum("nd,de,ne->n", diff, np.linalg.inv(S), diff)
        return -0.5 * (maha + np.linalg.slogdet(S)[1] + d * np.log(2 * np.pi))

    samples = logpdf(x, mu0, S0) - logpdf(x, mu1, S1)
    mc, se = samples.mean(), samples.std() / np.sqrt(len(samples))
    assert gaussian_kl(mu0, S0, mu1, S1) == pytest.approx(mc, abs=4 * se)


def test_kl_of_a_distribution_with_itself_is_zero():
    S = _spd(np.random.default_rng(1), 3)
    assert gaussian_kl(np.ones(3), S, np.ones(3), S) == pytest.approx(0, abs=1e-10)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 5), st.integers(0, 2**31))
def test_kl_is_finite_and_non_negative(d, seed):
    rng = np.random.default_rng(seed)
    kl = gaussian_kl(rng.standard_normal(d), _spd(rng, d), rng.standard_normal(d), _spd(rng, d))
    assert np.isfinite(kl) and kl >= -1e-9


def test_normalisation_maps_to_the_unit_interval():
    assert normalised(0.0, 10.0) == 0.0
    assert normalised(10.0, 10.0) == pytest.approx(1 - np.exp(-1))
    assert 0 < normalised(3.0, 10.0) < normalised(30.0, 10.0) < 1


def test_kl_from_an_observation_equals_the_general_formula():
    rng = np.random.default_rng(4)
    R = np.array([0.002, 0.002, 0.001, 0.001])
    z, mu, S = rng.standard_normal(4), rng.standard_normal(4), _spd(rng, 4)
    assert kl_from_observation(z, R, mu, S) == pytest.approx(gaussian_kl(z, np.diag(R), mu, S))
