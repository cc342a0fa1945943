"""Incremental learning (paper §3.2, Fig. 4b): after training, the novel situations met while
exploring become new configurations, and the TM is re-estimated over old and new.

The paper clusters the explored pairs with GNG; the D^+ already are clusters (leaders within
`novel_radius`), and clustering them again merged D^+ whose rows had learned different
actions into near-uniform rows: single_right, trained alone and tested frozen, fell from
100 to 56 of 100 overtakes. So each D^+ becomes a configuration of its own:

- its Gaussian: the mean and covariance of the generalized observations recorded in it;
- its Q-table row: the D^+ row as training left it;
- the TM: the offline counts plus the learner's own transitions, each step counted in the
  configuration it was in (its D^+ when it explored).
"""

from __future__ import annotations

import numpy as np

from aif_sumo.agents.afp.agent import AFPAgent, AFPModel
from aif_sumo.models.situation import sample_covariance


def incremental_learning(agent: AFPAgent) -> AFPModel:
    """The model after training `agent`, started from an offline model (no learned
    configurations yet), with one new configuration per D^+ it met."""
    model, e = agent.model, agent.experience
    M, K = model.n_offline, len(agent.novel)
    if len(model.mean) != M:
        raise ValueError("incremental learning starts from an offline model")
    rows = np.array(e.row, dtype=int)
    Z = np.array(e.z_tilde).reshape(len(rows), model.mean.shape[1])
    velocity = np.array(e.object_velocity).reshape(len(rows), *model.object_velocity.shape[1:])
    members = [rows == M + j for j in range(K)]  # every D^+ was met while exploring

    def per_member(f, like: np.ndarray) -> np.ndarray:
        return np.concatenate([like, np.array([f(m) for m in members]).reshape(K, *like.shape[1:])])

    counts = np.pad(model.counts, ((0, K), (0, K))).astype(float)
    episode = np.array(e.episode)
    same = episode[1:] == episode[:-1]
    np.add.at(counts, (rows[:-1][same], rows[1:][same]), 1)
    return AFPModel(
        model.n_objects, model.dt_s, model.R_m2, M,
        per_member(lambda m: Z[m].mean(axis=0), model.mean),
        per_member(lambda m: sample_covariance(Z[m]), model.cov),
        per_member(lambda m: velocity[m].mean(axis=0), model.object_velocity),
        counts, agent.q.P, model.expert_actions, model.scale,
    )  # fmt: skip
