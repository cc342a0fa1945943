"""The Gymnasium environment: it passes gymnasium's checker, is seedable, runs in spawn
subprocesses and ends episodes with the pipeline's outcomes."""

import functools

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aif_sumo.gym import ENV_ID, OvertakeEnv


@pytest.fixture
def env():
    env = OvertakeEnv("single_left")  # the bundled scenario, the default settings
    yield env
    env.close()


def test_it_passes_gymnasiums_checker(env):
    check_env(env, skip_render_check=True)


def test_the_same_seed_gives_the_same_episode(env):
    def trajectory(seed):
        obs, _ = env.reset(seed=seed)
        out, done = [obs], False
        while not done:
            obs, reward, terminated, truncated, info = env.step(0)  # N: speed up, keep lane
            out.append(obs)
            done = terminated or truncated
        return np.array(out), reward, info["outcome"]

    (a, reward_a, outcome_a), (b, reward_b, _), (c, _, _) = (
        trajectory(3),
        trajectory(3),
        trajectory(4),
    )
    assert np.array_equal(a, b) and reward_a == reward_b
    assert not np.array_equal(a[0], c[0])  # another seed, another start
    # speeding up in lane, within the vType's accel, closes on the object ahead until it
    # crowds it inside SUMO's minGap: the pipeline's near miss, reward -1
    assert outcome_a == "near_miss" and reward_a == pytest.approx(-1 - 0.01)


def test_it_runs_in_spawn_subprocesses():
    make = functools.partial(gymnasium.make, ENV_ID, scenario="multi_left")
    envs = gymnasium.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 4 * 2 + 4) and not np.array_equal(obs[0], obs[1])
        for _ in range(5):
            obs, reward, terminated, truncated, info = envs.step(np.array([6, 6]))  # W: left
        assert np.isfinite(obs).all() and reward.shape == (2,)
    finally:
        envs.close()
