"""MaxEnt IRL against a known answer: a gridworld whose reward is known, and an expert that
is soft-optimal for it."""

import numpy as np
import pytest
from scipy import sparse

from aif_sumo.agents.baselines.irl import MDP, expert_features, maxent_irl, soft_q, visitation

N = 5  # a 5 x 5 grid; the goal in the far corner ends the episode
MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (0, 0))
GAMMA, HORIZON = 0.95, 60


def _gridworld() -> tuple[MDP, np.ndarray]:
    """The grid's MDP (state N*N: the goal reached, absorbing) and its true reward: a cost
    of 0.1 a step on every cell, +1 on reaching the goal."""
    S, A = N * N + 1, len(MOVES)
    goal = N * N
    P = sparse.lil_matrix((S * A, S))
    for cell in range(N * N):
        row, col = divmod(cell, N)
        for a, (dr, dc) in enumerate(MOVES):
            r, c = min(max(row + dr, 0), N - 1), min(max(col + dc, 0), N - 1)
            P[cell * A + a, goal if (r, c) == (N - 1, N - 1) else r * N + c] = 1.0
    tried = np.zeros((S, A), dtype=bool)
    tried[:goal] = True
    start = np.zeros(S)
    start[0] = 1.0
    reward = np.full(S, -0.1)
    reward[goal] = 1.0
    return MDP(P.tocsr(), tried, np.eye(S), start), reward


def _expert(mdp: MDP, reward: np.ndarray) -> np.ndarray:
    _, _, pi = soft_q(mdp, reward, GAMMA, HORIZON)
    return pi


def _demonstrations(mdp: MDP, pi: np.ndarray, n: int, rng) -> list[list[int]]:
    """n episodes of the expert, state indices, each ending at the goal (or the horizon)."""
    A = pi.shape[1]
    episodes = []
    for _ in range(n):
        s, states = 0, [0]
        while not mdp.leaf[s] and len(states) < HORIZON:
            a = rng.choice(A, p=pi[s])
            s = int(mdp.P[s * A + a].indices[0])
            states.append(s)
        episodes.append(states)
    return episodes


def test_maxent_irl_recovers_the_experts_visitation_from_its_feature_expectations():
    mdp, reward = _gridworld()
    expert_visits = visitation(mdp, _expert(mdp, reward), GAMMA, HORIZON)
    fit = maxent_irl(
        mdp,
        expert_visits @ mdp.phi,
        GAMMA,
        HORIZON,
        learning_rate=0.1,
        max_steps=2000,
        tolerance=1e-4,
    )
    assert fit.gradient_norm < 1e-4 and fit.steps < 2000  # it converged, and said so
    learned = visitation(mdp, fit.pi, GAMMA, HORIZON)
    assert np.abs(learned - expert_visits).sum() < 0.01 * expert_visits.sum()


def test_maxent_irl_recovers_the_experts_visitation_from_sampled_demonstrations():
    mdp, reward = _gridworld()
    pi = _expert(mdp, reward)
    demos = _demonstrations(mdp, pi, 2000, np.random.default_rng(0))
    fit = maxent_irl(
        mdp,
        expert_features(mdp, demos, GAMMA),
        GAMMA,
        HORIZON,
        learning_rate=0.1,
        max_steps=2000,
        tolerance=1e-3,
    )
    expert_visits = visitation(mdp, pi, GAMMA, HORIZON)
    learned = visitation(mdp, fit.pi, GAMMA, HORIZON)
    # sampling noise: 2,000 demonstrations match the expert's visits to within a few %
    assert np.abs(learned - expert_visits).sum() < 0.05 * expert_visits.sum()
    # and the learned reward's policy reaches the goal within the horizon as often
    reached = visitation(mdp, fit.pi, 1.0, HORIZON)[-1]
    assert reached == pytest.approx(visitation(mdp, pi, 1.0, HORIZON)[-1], abs=0.02)


def test_a_learned_reward_is_the_same_on_every_fit():
    mdp, reward = _gridworld()
    mu = visitation(mdp, _expert(mdp, reward), GAMMA, HORIZON) @ mdp.phi
    a, b = (maxent_irl(mdp, mu, GAMMA, HORIZON, 0.1, 50, 0.0) for _ in range(2))
    assert a.theta.tobytes() == b.theta.tobytes() and a.steps == b.steps == 50


@pytest.mark.parametrize("untried", [(3, 0), (7, 4)])
def test_an_untried_action_is_never_chosen(untried):
    mdp, reward = _gridworld()
    tried = mdp.tried.copy()
    tried[untried] = False
    Q, _, pi = soft_q(MDP(mdp.P, tried, mdp.phi, mdp.start), reward, GAMMA, HORIZON)
    assert Q[untried] == -np.inf and pi[untried] == 0.0
    assert pi[untried[0]].sum() == pytest.approx(1.0)
