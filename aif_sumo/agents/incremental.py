"""Incremental learning (paper §3.2, Fig. 4b): after training, the novel situations met while
exploring are clustered with GNG-U into new configurations, and the dictionary, the TM and
the Q-table are re-estimated over old and new.

- new configurations: Gaussians of the generalized observations of each GNG-U cluster, found
  over the position dimensions in units of each feature's spread, like the D^+ themselves;
- their Q-table rows: the mean of the rows of the D^+ their observations were recorded in,
  one vote per step;
- the TM: the offline counts plus the learner's own transitions, steps relabelled (a step
  that explored counts in its new configuration, one that exploited in the configuration it
  was in).
"""

from __future__ import annotations

import numpy as np

from aif_sumo.agents.afp import AFPAgent, AFPModel
from aif_sumo.agents.particle_filter import observation_indices
from aif_sumo.models.gng import GNGU, GNGUParams
from aif_sumo.models.situation import sample_covariance


def incremental_learning(agent: AFPAgent, gng: GNGUParams, rng: np.random.Generator) -> AFPModel:
    model = agent.model
    e = agent.experience
    M = len(agent.configs)
    explored = np.array(e.explored, dtype=bool)
    if explored.sum() < 2:  # nothing novel enough to cluster: the model is what it was
        return AFPModel(
            model.n_objects,
            model.dt_s,
            model.R_m2,
            model.n_offline,
            model.mean,
            model.cov,
            model.object_velocity,
            model.counts,
            agent.q.P[:M],
            model.expert_actions,
            model.scale,
        )
    Z = np.array(e.z_tilde)
    dims = observation_indices(model.n_objects)
    novel = Z[explored]
    labels = (
        GNGU(gng, rng)
        .fit(novel[:, dims] / model.scale[dims])
        .predict(novel[:, dims] / model.scale[dims])
    )
    used, labels = np.unique(labels, return_inverse=True)
    K = len(used)
    velocity = np.array(e.object_velocity)[explored]
    rows = np.array(e.row)[explored]
    Q = agent.q.P
    mean = np.stack([novel[labels == c].mean(axis=0) for c in range(K)])
    cov = np.stack([sample_covariance(novel[labels == c]) for c in range(K)])
    object_velocity = np.stack([velocity[labels == c].mean(axis=0) for c in range(K)])
    q_new = np.stack([Q[rows[labels == c]].mean(axis=0) for c in range(K)])

    configuration = np.array(e.row)
    configuration[explored] = M + labels
    counts = np.pad(model.counts, ((0, K), (0, K))).astype(float)
    episode = np.array(e.episode)
    same = episode[1:] == episode[:-1]
    np.add.at(counts, (configuration[:-1][same], configuration[1:][same]), 1)
    return AFPModel(
        model.n_objects, model.dt_s, model.R_m2, model.n_offline,
        np.vstack([model.mean, mean]), np.concatenate([model.cov, cov]),
        np.concatenate([model.object_velocity, object_velocity]), counts,
        np.vstack([Q[:M], q_new]), model.expert_actions, model.scale,
    )  # fmt: skip
