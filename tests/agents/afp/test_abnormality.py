import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import chdtrc

from aif_sumo.agents.afp.abnormality import typicality


@settings(max_examples=50, deadline=None)  # the first call compiles
@given(st.sampled_from([1, 2, 3, 4, 6]), st.integers(0, 2**32 - 1))
def test_typicality_is_the_chi2_tail_of_the_mahalanobis_distance(k, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(5, k, k))
    cov_inv = A @ A.transpose(0, 2, 1) + np.eye(k)
    mean, z = rng.normal(size=(5, k)), 3 * rng.normal(size=k)
    d2 = np.einsum("ma,mab,mb->m", z - mean, cov_inv, z - mean)
    assert np.allclose(typicality(z, mean, cov_inv), chdtrc(k, d2), rtol=1e-12, atol=1e-300)
