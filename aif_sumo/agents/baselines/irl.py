"""Baseline: maximum-entropy IRL (Ziebart et al. 2008), then the policy optimal for the
learned reward.

The expert is SUMO's own driver (which overtakes on either side), its demonstrations read
as compass actions (`compass.nearest`). The reward r_θ(s) = θ·φ(s) is linear in the one-hot
bins of the discretised state (`tabular.discretise`), plus one feature per outcome, so it
generalises across states that share a bin. The dynamics are not known in closed form: the
MDP is the empirical one of the transitions met, the expert's and those the agent meets
exploring in SUMO (ε-greedy on its current policy). An action never tried in a state is not
part of it: the soft-optimal policy chooses among the tried ones, and a state in which none
was tried (only arrived at) ends the model's episodes there, as an outcome does.

Every `irl_refit_every` training episodes, and once at the end, `maxent_irl` fits θ again
from where it was: Adam ascent on the MaxEnt log-likelihood, whose gradient is the expert's
feature expectations (discounted by γ, per demonstration) minus those of the soft-optimal
policy for r_θ (soft value iteration backwards, its visitation forwards, with the same γ
over the same horizon), until the gradient's largest component is below `irl_tolerance`
or after `irl_gradient_steps` steps. The agent acts greedily on the soft Q of the learned
reward; a state it never met takes the row of the known state with the most bins in common.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import sparse

from aif_sumo.agents import compass
from aif_sumo.agents.baselines.tabular import EpisodeLog, TabularAgent, TabularParams, bins
from aif_sumo.rollout import TERMINAL_REWARD

ENDINGS = tuple(TERMINAL_REWARD)  # the absorbing states: every outcome a learner learns from
UNTRIED = np.finfo(float).min  # the saved Q of an action never tried in a state
ADAM = (0.9, 0.999, 1e-8)  # β1, β2, ε: Kingma & Ba's defaults


@dataclass(frozen=True)
class MDP:
    """An MDP over S states and A actions with rewards on states.

    P: (S·A, S), row s·A + a the distribution of where action a leads from s (all zero for
    an action never tried there); tried: (S, A); phi: (S, F) features; start: (S,) the
    distribution of first states. A state with no tried action (an outcome, or a state only
    arrived at) ends an episode: it is counted when reached, worth its reward, and left."""

    P: sparse.csr_matrix
    tried: np.ndarray
    phi: np.ndarray
    start: np.ndarray

    @property
    def leaf(self) -> np.ndarray:
        return ~self.tried.any(axis=1)


def soft_q(mdp: MDP, r: np.ndarray, gamma: float, horizon: int) -> tuple[np.ndarray, ...]:
    """Soft value iteration over `horizon` steps (fewer once V settles): Q (S, A), with
    -inf for untried actions, V (S,) and the soft-optimal policy π (S, A), zero at leaves."""
    P = mdp.P
    Q, V = _soft_value_iteration(P.indptr, P.indices, P.data, r, mdp.tried, gamma, horizon)
    with np.errstate(invalid="ignore"):  # a leaf's row: -inf - V
        pi = np.where(mdp.tried, np.exp(Q - V[:, None]), 0.0)
    return Q, V, pi


@njit(cache=True)
def _soft_value_iteration(indptr, indices, data, r, tried, gamma, horizon):
    """Q(s, a) = r(s) + γ Σ P(s' | s, a) V(s'), V(s) = log Σ_tried exp Q(s, a), a leaf's V its
    reward, over P in CSR form (rows s·A + a): compiled, since a fit runs it hundreds of
    times, each `horizon` sweeps long."""
    S, A = tried.shape
    Q = np.full((S, A), -np.inf)
    V = r.copy()
    acts = np.zeros(S, np.bool_)
    for s in range(S):
        acts[s] = tried[s].any()
        if acts[s]:
            V[s] = 0.0
    new = V.copy()
    for _ in range(horizon):
        delta = 0.0
        for s in range(S):
            if not acts[s]:
                continue
            top = -np.inf
            for a in range(A):
                if tried[s, a]:
                    row, acc = s * A + a, 0.0
                    for k in range(indptr[row], indptr[row + 1]):
                        acc += data[k] * V[indices[k]]
                    Q[s, a] = r[s] + gamma * acc
                    top = max(top, Q[s, a])
            total = 0.0
            for a in range(A):
                if tried[s, a]:
                    total += np.exp(Q[s, a] - top)
            new[s] = np.log(total) + top
            delta = max(delta, abs(new[s] - V[s]))
        V, new = new, V
        new[:] = V
        if delta < 1e-9:
            break
    return Q, V


def visitation(mdp: MDP, pi: np.ndarray, gamma: float, horizon: int) -> np.ndarray:
    """(S,) the policy's expected visits of each state over `horizon` steps, the visit at
    step t weighted γ^t, as the expert's feature expectations are: leaves absorb the flow."""
    PT = mdp.P.T.tocsr()
    D, visits = mdp.start.copy(), np.zeros(len(mdp.start))
    for t in range(horizon):
        visits += gamma**t * D
        D = PT @ (D[:, None] * pi).ravel()  # a leaf's π row is zero: its mass stops there
        if D.sum() < 1e-12:
            break
    return visits


def expert_features(mdp: MDP, episodes: list[list[int]], gamma: float) -> np.ndarray:
    """(F,) the expert's feature expectations per demonstration: Σ_t γ^t φ(s_t) over each
    episode's state indices (its outcome last), averaged."""
    mu = np.zeros(mdp.phi.shape[1])
    for states in episodes:
        mu += (gamma ** np.arange(len(states))) @ mdp.phi[states]
    return mu / len(episodes)


@dataclass
class Fit:
    theta: np.ndarray
    Q: np.ndarray
    pi: np.ndarray
    steps: int
    gradient_norm: float  # the largest component of the last gradient


def maxent_irl(
    mdp: MDP,
    mu_expert: np.ndarray,
    gamma: float,
    horizon: int,
    learning_rate: float,
    max_steps: int,
    tolerance: float,
    theta: np.ndarray | None = None,
) -> Fit:
    """θ that makes the soft-optimal policy's feature expectations the expert's `mu_expert`
    (MaxEnt IRL's gradient, followed with Adam from `theta`, zeros by default), stopping
    once the gradient's largest component is below `tolerance` or after `max_steps`."""
    theta = np.zeros(mdp.phi.shape[1]) if theta is None else theta.copy()
    m, v = np.zeros_like(theta), np.zeros_like(theta)
    b1, b2, eps = ADAM
    steps = 0
    while True:
        Q, _, pi = soft_q(mdp, mdp.phi @ theta, gamma, horizon)
        grad = mu_expert - visitation(mdp, pi, gamma, horizon) @ mdp.phi
        norm = float(np.max(np.abs(grad)))
        if norm < tolerance or steps == max_steps:
            return Fit(theta, Q, pi, steps, norm)
        steps += 1
        m = b1 * m + (1 - b1) * grad
        v = b2 * v + (1 - b2) * grad**2
        theta += learning_rate * (m / (1 - b1**steps)) / (np.sqrt(v / (1 - b2**steps)) + eps)


class MaxEntIRL(TabularAgent):
    method = "irl"
    demonstrated = True
    # its reward is fitted on the demonstrations and transitions it holds in memory, which
    # its model file does not keep: it cannot learn on from a saved model
    learns_on = False

    def __init__(self, n_objects: int, params: TabularParams, frozen: bool = False):
        super().__init__(n_objects, params, frozen)
        self.expert: list[tuple[EpisodeLog, str]] = []
        self.transitions: dict[tuple, dict] = {}  # (state, action) -> {next (state | outcome): n}
        self.theta: np.ndarray | None = None
        self.episodes = 0
        self._outcome = "timeout"  # how the episode being recorded ended, set by `finish`
        self._known: tuple[list, np.ndarray] | None = None  # Q's states, as rows of bins

    # --- features ------------------------------------------------------------------------

    def features(self, states: list) -> np.ndarray:
        """(len(states), F) one-hot bins; an outcome (a str) has only its own feature. The
        bins are those of the states' keys (a two-way road's have the oncoming traffic's
        too: `tabular.discretise`)."""
        key = next((s for s in states if not isinstance(s, str)), ())
        sizes = bins(self.n_objects, two_way=len(key) > len(bins(self.n_objects)))
        offsets = np.cumsum([0, *sizes[:-1]])
        phi = np.zeros((len(states), sum(sizes) + len(ENDINGS)))
        for i, s in enumerate(states):
            if isinstance(s, str):
                phi[i, sum(sizes) + ENDINGS.index(s)] = 1.0
            else:
                phi[i, offsets + np.minimum(s, np.array(sizes) - 1)] = 1.0
        return phi

    # --- the expert and the empirical MDP ------------------------------------------------

    def add_demonstration(self, log: EpisodeLog, outcome: str) -> None:
        """One of the expert's episodes; its transitions join the empirical MDP (one SUMO
        failed in, `error`, is left out)."""
        if outcome not in ENDINGS or not log.states:
            return
        self.expert.append((log, outcome))
        nexts = [*log.states[1:], outcome]
        for s, a, nxt in zip(log.states, log.actions, nexts, strict=True):
            self._count(s, a, nxt)

    def _count(self, state, action: int, nxt) -> None:
        counts = self.transitions.setdefault((state, action), {})
        counts[nxt] = counts.get(nxt, 0) + 1

    def _learn(self, state, action: int, reward: float, next_state) -> None:
        """Record the transition (reward aside: the reward is what IRL learns)."""
        self._count(state, action, next_state if next_state is not None else self._outcome)

    def finish(self, outcome: str) -> None:
        self._outcome = outcome
        super().finish(outcome)

    def _learn_episode(self, outcome: str) -> None:
        self.episodes += 1
        if self.episodes % self.params.irl_refit_every == 0:
            self.fit()

    def end_training(self) -> None:
        self.fit()  # the policy for the reward learned from every transition met

    def _mdp(self) -> tuple[list, MDP]:
        """The states (keys in order, then the outcomes) and the empirical MDP over them,
        starting where the expert's demonstrations start."""
        keys = {s for log, _ in self.expert for s in log.states}
        keys |= {s for s, _ in self.transitions}
        keys |= {n for c in self.transitions.values() for n in c if not isinstance(n, str)}
        states = sorted(keys) + list(ENDINGS)
        index = {s: i for i, s in enumerate(states)}
        S, A = len(states), len(compass.COMPASS)
        rows, cols, vals = [], [], []
        tried = np.zeros((S, A), dtype=bool)
        for (s, a), counts in self.transitions.items():
            tried[index[s], a] = True
            total = sum(counts.values())
            for nxt, n in counts.items():
                rows.append(index[s] * A + a)
                cols.append(index[nxt])
                vals.append(n / total)
        P = sparse.csr_matrix((vals, (rows, cols)), shape=(S * A, S))
        start = np.zeros(S)
        for log, _ in self.expert:
            start[index[log.states[0]]] += 1
        return states, MDP(P, tried, self.features(states), start / start.sum())

    def fit(self) -> None:
        """θ fitted again from where it was, then the soft-optimal Q of r_θ."""
        if not self.expert:
            raise ValueError("MaxEnt IRL needs expert demonstrations (add_demonstration)")
        p = self.params
        states, mdp = self._mdp()
        index = {s: i for i, s in enumerate(states)}
        demos = [[index[s] for s in (*log.states, outcome)] for log, outcome in self.expert]
        mu_expert = expert_features(mdp, demos, p.irl_gamma)
        fit = maxent_irl(
            mdp,
            mu_expert,
            p.irl_gamma,
            p.irl_horizon_steps,
            p.irl_learning_rate,
            p.irl_gradient_steps,
            p.irl_tolerance,
            self.theta,
        )
        self.theta = fit.theta
        Q = np.where(np.isfinite(fit.Q), fit.Q, UNTRIED)
        acted = ~mdp.leaf
        self.Q = {s: Q[i].copy() for i, s in enumerate(states) if acted[i]}
        self._known = None

    # --- acting --------------------------------------------------------------------------

    def row(self, state: tuple[int, ...]) -> np.ndarray:
        """The soft Q row of `state`, or of the known state with the most bins in common
        (the first of equals) if it was never met; all zero before the first fit."""
        q = self.Q.get(state)
        if q is not None:
            return q
        if not self.Q:
            return np.zeros(len(compass.COMPASS))
        if self._known is None:
            keys = sorted(self.Q)
            self._known = (keys, np.array(keys))
        keys, bins = self._known
        return self.Q[keys[int(np.argmax((bins == np.array(state)).sum(axis=1)))]]
