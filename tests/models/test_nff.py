import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from aif_sumo.models.nff import A, H, NullForceFilter, null_force_filter


def _constant_velocity(v, T=400, dt=0.2, sigma=0.03, seed=0):
    rng = np.random.default_rng(seed)
    truth = np.arange(T)[:, None] * dt * np.asarray(v)[None, :]
    return truth, truth + sigma * rng.standard_normal(truth.shape)


def test_innovation_over_dt_is_the_velocity_on_constant_velocity_data():
    v = np.array([12.0, -0.8])
    _, z = _constant_velocity(v)
    R = (0.03**2, 0.03**2)
    out = null_force_filter(z, 0.2, R, Q_m2=(100.0, 100.0))
    velocity = out.velocity[5:]  # past the start-up transient
    # per step, innovation/dt carries sqrt(2) sigma / dt of noise; its mean is the velocity
    sigma_mean = np.sqrt(2) * 0.03 / 0.2 / np.sqrt(len(velocity))
    tolerance = 4 * sigma_mean + 0.002 * np.abs(v)  # noise, and the filter's small lag
    assert np.all(np.abs(velocity.mean(axis=0) - v) < tolerance)
    assert velocity.std(axis=0) == pytest.approx([np.sqrt(2) * 0.03 / 0.2] * 2, rel=0.25)
    assert out.generalized_state.shape == (len(z), 4)


def _filterpy(z, R, Q):
    """(innovations, filtered positions) of filterpy's KalmanFilter with the NFF's model."""
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F, kf.H, kf.R = A, H, np.diag(R)
    kf.Q = np.diag([*Q, 0, 0])
    kf.x = np.concatenate([z[0], [0, 0]])
    kf.P = np.diag([*R, 0, 0])
    innovations, positions = [np.zeros(2)], [z[0]]
    for k in range(1, len(z)):
        kf.predict()
        kf.update(z[k])
        innovations.append(kf.y.copy())
        positions.append(kf.x[:2].copy())
    return np.array(innovations), np.array(positions)


def test_matches_filterpy_kalman_filter_step_by_step():
    _, z = _constant_velocity([5.0, 1.0], T=50)
    R, Q = (0.001, 0.002), (1.0, 2.0)
    out = null_force_filter(z, 0.2, R, Q)
    innovations, positions = _filterpy(z, R, Q)
    assert out.innovation == pytest.approx(innovations)
    assert out.position == pytest.approx(positions)


def test_a_car_at_rest_has_zero_velocity_within_noise():
    z = 0.01 * np.random.default_rng(3).standard_normal((300, 2)) + [100.0, 1.6]
    out = null_force_filter(z, 0.1, (1e-4, 1e-4), (1.0, 1.0))
    assert np.abs(out.velocity.mean(axis=0)).max() < 0.02


def test_filters_sharing_their_gains_still_match_filterpy():
    # the first trajectory fills the shared gains; the second one only reuses them
    R, Q = (0.001, 0.001), (1.0, 1.0)
    gains = []
    null_force_filter(_constant_velocity([3.0, 0.0], T=80, seed=1)[1], 0.2, R, Q, gains)
    _, z = _constant_velocity([8.0, 0.5], T=60, seed=2)
    out = null_force_filter(z, 0.2, R, Q, gains)
    innovations, positions = _filterpy(z, R, Q)
    assert len(gains) == 79
    assert out.innovation == pytest.approx(innovations, abs=1e-9)
    assert out.position == pytest.approx(positions, abs=1e-9)


def test_filters_side_by_side_match_filterpy_one_by_one():
    R, Q = (0.001, 0.002), (1.0, 2.0)
    z = np.stack([_constant_velocity(v, T=40, seed=s)[1] for s, v in enumerate([[5, 1], [-3, 0]])])
    bank = NullForceFilter(z[:, 0], R, Q)
    steps = [bank.step(z[:, k]) for k in range(1, z.shape[1])]
    for i in range(2):
        innovations, positions = _filterpy(z[i], R, Q)
        assert np.array([y[i] for _, y in steps]) == pytest.approx(innovations[1:])
        assert np.array([p[i] for p, _ in steps]) == pytest.approx(positions[1:])
