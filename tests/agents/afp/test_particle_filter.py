import numpy as np
import pytest

from aif_sumo.agents.afp.configurations import ConfigurationSet
from aif_sumo.agents.afp.particle_filter import ParticleFilter, observation_indices

DT = 0.2


def _two_configurations():
    """One object: 20 m ahead in the learner's lane (0), or level with it in the lane to
    the left (1), both at 8 m/s while the learner drives 10 m/s; it stays where it is."""
    # FP state [Δs, Δd, Δspeed_s, Δspeed_d, d to the right edge, d to the left edge]
    mean = np.array([[20.0, 0.0, -2.0, 0.0, 1.6, 4.8], [0.0, 3.2, -2.0, 0.0, 1.6, 4.8]])
    cov = np.stack([np.diag([4.0, 0.1, 0.5, 0.1, 0.1, 0.1])] * 2)
    object_velocity = np.array([[[8.0, 0.0]], [[8.0, 0.0]]])
    counts = np.eye(2) * 10
    dims = observation_indices(1)
    return ConfigurationSet(mean, cov, object_velocity, counts, dims, [1.0, 0.3, 0.3, 0.3], 2.0)


def _filter(seed=0):
    R = np.array([0.002, 0.002, 0.001, 0.001])
    return ParticleFilter(256, 1, DT, R, 1.0, 0.05, np.random.default_rng(seed))


def _run(pf, configs, track, lateral=0.0):
    """Filter an object closing in along `track` (its Δs per step) at Δd = `lateral`; the
    last step."""
    for k, gap in enumerate(track):
        z = np.array([gap, lateral, 1.6, 4.8])
        z_tilde = np.array([gap, lateral, -2.0, 0.0, 1.6, 4.8])
        typical = configs.typicality(z_tilde)
        if k == 0:
            pf.reset(z_tilde, configs, typical)
        else:
            step = pf.step(z, z_tilde, (10.0, 0.0), configs, typical)
    return step


@pytest.mark.parametrize("start, lateral, expected", [(24.0, 0.0, 0), (4.0, 3.2, 1)])
def test_the_filter_settles_in_the_configuration_the_object_is_in(start, lateral, expected):
    configs = _two_configurations()
    track = start - 2.0 * DT * np.arange(20)
    step = _run(_filter(), configs, track, lateral)
    best = int(step.log_weight.argmax())
    assert step.configuration[best] == expected
    assert (step.configuration == expected).mean() > 0.9
    # the prediction follows the object: the closing speed of 2 m/s moves it 0.4 m a step
    assert step.pi_mean[0] == pytest.approx(track[-1], abs=0.3)
    assert np.all(np.linalg.eigvalsh(step.pi_cov) > 0)


def test_the_same_seed_gives_the_same_particles():
    configs = _two_configurations()
    track = 24.0 - 2.0 * DT * np.arange(10)
    a, b = _run(_filter(3), configs, track), _run(_filter(3), configs, track)
    assert np.array_equal(a.predicted, b.predicted) and np.array_equal(a.log_weight, b.log_weight)
