"""Baseline: maximum-entropy IRL (Ziebart et al. 2008), then the policy optimal for the
learned reward.

The expert is SUMO's own driver (which overtakes on either side), its demonstrations read
as compass actions (`compass.nearest`). The reward is linear in the one-hot bins of the
discretised state (`tabular.discretise`) plus one feature per outcome, so it generalises
across states that share a bin. Dynamics are not known in closed form: the agent explores in
SUMO (ε-greedy on its current policy) and the MDP is the empirical one of the transitions it
has met; an action never tried in a state is taken to end the episode as a timeout. Every
`irl_refit_every` training episodes, θ follows the MaxEnt gradient (expert feature counts minus
the soft-optimal policy's expected ones, by soft value iteration and a forward pass) and the
policy becomes the soft-optimal one for r_θ.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from aif_sumo.agents import compass
from aif_sumo.agents.baselines.tabular import (
    DD_EDGES,
    DS_EDGES,
    SPEED_EDGES,
    EpisodeLog,
    TabularAgent,
    TabularParams,
)
from aif_sumo.rollout import TERMINAL_REWARD

ENDINGS = tuple(TERMINAL_REWARD)  # the absorbing states: every outcome a learner learns from
MAX_SUBLANES = 16  # the learner's sublane bin, capped: roads of up to 12.8 m


class MaxEntIRL(TabularAgent):
    method = "irl"
    demonstrated = True

    def __init__(self, n_objects: int, params: TabularParams, frozen: bool = False):
        super().__init__(n_objects, params, frozen)
        self.expert: list[tuple[EpisodeLog, str]] = []
        self.transitions: dict[tuple, dict] = {}  # (state, action) -> {next (state | outcome): n}
        self.theta = np.zeros(self._n_features())
        self.episodes = 0
        self._outcome = "timeout"  # how the episode being recorded ended, set by `finish`

    # --- features ------------------------------------------------------------------------

    def _sizes(self) -> list[int]:
        per_object = [len(DS_EDGES) + 1, len(DD_EDGES) + 1]
        return per_object * self.n_objects + [MAX_SUBLANES, len(SPEED_EDGES) + 1]

    def _n_features(self) -> int:
        return sum(self._sizes()) + len(ENDINGS)

    def features(self, states: list) -> np.ndarray:
        """(len(states), F) one-hot bins; an outcome (a str) has only its own feature."""
        sizes = self._sizes()
        offsets = np.cumsum([0, *sizes[:-1]])
        phi = np.zeros((len(states), self._n_features()))
        for i, s in enumerate(states):
            if isinstance(s, str):
                phi[i, sum(sizes) + ENDINGS.index(s)] = 1.0
            else:
                phi[i, offsets + np.minimum(s, np.array(sizes) - 1)] = 1.0
        return phi

    # --- the expert and the empirical MDP ------------------------------------------------

    def add_demonstration(self, log: EpisodeLog, outcome: str) -> None:
        self.expert.append((log, outcome))

    def _learn(self, state, action: int, reward: float, next_state) -> None:
        """Record the transition (reward aside: the reward is what IRL learns)."""
        nxt = next_state if next_state is not None else self._outcome
        counts = self.transitions.setdefault((state, action), {})
        counts[nxt] = counts.get(nxt, 0) + 1

    def finish(self, outcome: str) -> None:
        self._outcome = outcome
        super().finish(outcome)

    def _learn_episode(self, outcome: str) -> None:
        self.episodes += 1
        if self.episodes % self.params.irl_refit_every == 0:
            self.fit()

    def end_training(self) -> None:
        self.fit()  # the policy for the reward learned from every transition met

    def _mdp(self):
        """States (keys, then the outcomes), the index of each, P as (S·A, S) and r's φ."""
        keys = {s for log, _ in self.expert for s in log.states}
        keys |= {s for s, _ in self.transitions}
        keys |= {n for c in self.transitions.values() for n in c if not isinstance(n, str)}
        states = sorted(keys) + list(ENDINGS)
        index = {s: i for i, s in enumerate(states)}
        S, A = len(states), len(compass.COMPASS)
        rows, cols, vals = [], [], []
        for (s, a), counts in self.transitions.items():
            total = sum(counts.values())
            for nxt, n in counts.items():
                rows.append(index[s] * A + a)
                cols.append(index[nxt])
                vals.append(n / total)
        tried = {(index[s], a) for s, a in self.transitions}
        timeout = index["timeout"]
        for i in range(S - len(ENDINGS)):
            for a in range(A):
                if (i, a) not in tried:
                    rows.append(i * A + a)
                    cols.append(timeout)
                    vals.append(1.0)
        P = sparse.csr_matrix((vals, (rows, cols)), shape=(S * A, S))
        return states, index, P, self.features(states)

    def _soft_policy(self, P, r: np.ndarray, n_terminal: int) -> tuple[np.ndarray, np.ndarray]:
        """Soft value iteration: (Q: (S, A), π: (S, A)); outcomes are absorbing, worth r."""
        S, A = len(r), len(compass.COMPASS)
        V = np.zeros(S)
        V[-n_terminal:] = r[-n_terminal:]
        gamma = self.params.gamma
        for _ in range(self.params.irl_horizon_steps):
            Q = r[:, None] + gamma * (P @ V).reshape(S, A)
            V_new = logsumexp_rows(Q)
            V_new[-n_terminal:] = r[-n_terminal:]
            if np.max(np.abs(V_new - V)) < 1e-6:
                break
            V = V_new
        return Q, np.exp(Q - V[:, None])

    def fit(self) -> None:
        """MaxEnt gradient steps on θ over the empirical MDP, then the soft-optimal Q."""
        if not self.expert:
            raise ValueError("MaxEnt IRL needs expert demonstrations (add_demonstration)")
        states, index, P, phi = self._mdp()
        n_out = len(ENDINGS)
        S = len(states)
        expert_counts = np.zeros(S)
        start = np.zeros(S)
        for log, outcome in self.expert:
            for s in log.states:
                expert_counts[index[s]] += 1
            expert_counts[index[outcome]] += 1
            start[index[log.states[0]]] += 1
        mu_expert = expert_counts @ phi / len(self.expert)
        start /= start.sum()
        PT = P.T.tocsr()
        for _ in range(self.params.irl_gradient_steps):
            Q, pi = self._soft_policy(P, phi @ self.theta, n_out)
            # expected visits under π over the horizon; outcomes absorb, counted once
            D, visits = start.copy(), np.zeros(S)
            for _ in range(self.params.irl_horizon_steps):
                visits += D
                D = PT @ (D[:, None] * pi).ravel()
                visits[-n_out:] += D[-n_out:]
                D[-n_out:] = 0.0
                if D.sum() < 1e-9:
                    break
            self.theta += self.params.irl_learning_rate * (mu_expert - visits @ phi)
        Q, _ = self._soft_policy(P, phi @ self.theta, n_out)
        self.Q = {s: Q[i].copy() for i, s in enumerate(states[:-n_out])}


def logsumexp_rows(a: np.ndarray) -> np.ndarray:
    """scipy.special.logsumexp(a, axis=1), bit for bit, for a real 2-D array: the same
    operations in the same order (the row's maxima kept out of the sum, log1p of the rest),
    without the array-API dispatch that made scipy's ~300 µs a call most of IRL's time."""
    top = a.max(axis=1, keepdims=True)
    is_top = a == top
    m = is_top.sum(axis=1, keepdims=True, dtype=a.dtype)
    s = np.exp(np.where(is_top, -np.inf, a) - top).sum(axis=1, keepdims=True)
    s = np.where(s == 0, s, s / m)
    return (np.log1p(s) + np.log(m) + top)[:, 0]
