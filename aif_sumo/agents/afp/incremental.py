"""Incremental learning (paper §3.2, Fig. 4b): the novel situations met while exploring become
new configurations, and the TM is re-estimated over old and new. It runs during training,
every [online] `incremental_every` episodes, and once more at its end: from then on the
particle filter runs over the learned configurations too, so a situation the agent has
learned is recognised as normal (ε falls there) and acted on from its learned row.

The paper clusters the explored pairs with GNG; the D^+ already are clusters (leaders within
`novel_radius`), and clustering them again merged D^+ whose rows had learned different
actions into near-uniform rows: single_right, trained alone and tested frozen, fell from
100 to 56 of 100 overtakes. So each D^+ becomes a configuration of its own:

- its Gaussian: the mean and covariance of the generalized observations explored in it (not
  of the steps later recognised as it, so a configuration does not grow by what it claims);
- its Q-table row: the D^+ row as training left it;
- the TM: the offline counts plus the learner's own transitions, each step counted in the
  configuration it was in (its D^+ when it explored).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.models.situation import sample_covariance

if TYPE_CHECKING:
    from aif_sumo.agents.afp.agent import AFPAgent


@dataclass
class Experience:
    """What exploring gathered for incremental learning, one entry per step: the episode, the
    generalized observation, the objects' velocity, and the Q-table row it was recorded in
    (a novel D^+) or the configuration it was in (when exploiting)."""

    episode: list[int] = field(default_factory=list)
    z_tilde: list[np.ndarray] = field(default_factory=list)
    object_velocity: list[np.ndarray] = field(default_factory=list)
    row: list[int] = field(default_factory=list)
    explored: list[bool] = field(default_factory=list)

    # A training checkpoint pickles the agent every 100 episodes: the observations go as one
    # array each, not as a hundred thousand small ones (seconds per checkpoint by the end)
    def __getstate__(self) -> dict:
        state = dict(vars(self))
        for name in ("z_tilde", "object_velocity"):
            if state[name]:
                state[name] = np.stack(state[name])
        return state

    def __setstate__(self, state: dict) -> None:
        for name in ("z_tilde", "object_velocity"):
            state[name] = list(state[name])  # the same values, row by row
        vars(self).update(state)


def incremental_learning(agent: AFPAgent) -> AFPModel:
    """The model of `agent`'s training so far: the model it started from with one new
    configuration per D^+ it has met."""
    return learned_model(agent.offline, agent.experience, agent.q.P, len(agent.novel))


def learned_model(start: AFPModel, e: Experience, q: np.ndarray, K: int) -> AFPModel:
    """`start` with the K D^+ of experience `e` as configurations M..M+K−1 and `q` as the
    Q-table (row M + j: D^+ j), M = start.n_offline. A model that learned configurations
    already (a run learning on from another's) keeps theirs as they were: the first D^+
    are they, and only those met since are added."""
    M, L = start.n_offline, len(start.mean)
    if K < L - M:
        raise ValueError(f"{K} D^+, fewer than the {L - M} configurations learned before")
    rows = np.array(e.row, dtype=int)
    explored = np.array(e.explored, dtype=bool)
    Z = np.array(e.z_tilde).reshape(len(rows), start.mean.shape[1])
    velocity = np.array(e.object_velocity).reshape(len(rows), *start.object_velocity.shape[1:])
    added = K - (L - M)
    members = [explored & (rows == L + j) for j in range(added)]  # each D^+ was made exploring

    def per_member(f, like: np.ndarray) -> np.ndarray:
        new = np.array([f(m) for m in members]).reshape(added, *like.shape[1:])
        return np.concatenate([like, new])

    counts = np.pad(start.counts, ((0, added), (0, added))).astype(float)
    episode = np.array(e.episode)
    same = episode[1:] == episode[:-1]
    np.add.at(counts, (rows[:-1][same], rows[1:][same]), 1)
    return dataclasses.replace(
        start,
        mean=per_member(lambda m: Z[m].mean(axis=0), start.mean),
        cov=per_member(lambda m: sample_covariance(Z[m]), start.cov),
        object_velocity=per_member(lambda m: velocity[m].mean(axis=0), start.object_velocity),
        counts=counts,
        q=np.array(q),
    )
