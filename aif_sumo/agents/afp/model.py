"""What the AFP agent knows, and its model file: the configurations (the expert's, then
those it learned), their transition counts and the probabilistic Q-table."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from aif_sumo import store
from aif_sumo.agents.afp.configurations import (
    ConfigurationSet,
    from_first_person,
    transition_matrix,
)
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.agents.afp.particle_filter import observation_indices
from aif_sumo.agents.compass import COMPASS
from aif_sumo.models.situation import OncomingPrior, SituationModel

SCHEMA = "afp_model"
# 2: configurations past n_offline are learned D^+ (not GNG-U clusters); 3: edges are room;
# 4: an npz, not JSON
SCHEMA_VERSION = 4


@dataclass
class AFPModel:
    """What the agent knows: configurations (the `n_offline` offline ones, then the learned
    ones, one per D^+), their transition counts and the probabilistic Q-table.

    mean: (M, D); cov: (M, D, D); object_velocity: (M, n, 2); counts: (M, M); q: (M, A);
    expert_actions: (n_offline, 2) A^E as [accel_s [m/s²], speed_d [m/s]]; scale: (D,) the
    spread of each feature over the demonstrations."""

    n_objects: int
    dt_s: float
    R_m2: tuple[float, float]
    n_offline: int
    mean: np.ndarray
    cov: np.ndarray
    object_velocity: np.ndarray
    counts: np.ndarray
    q: np.ndarray
    expert_actions: np.ndarray
    scale: np.ndarray
    # on a two-way road, what the demonstrations show of the oncoming traffic
    oncoming: OncomingPrior | None = None

    @classmethod
    def from_situation(cls, model: SituationModel, expert_prior: float | None) -> AFPModel:
        """The starting point of online learning: the FP model, each configuration's row
        putting `expert_prior` on the expert's action in it (imitation first); None: every
        row uniform (the ablation without the imitation prior)."""
        mean, cov, object_velocity, counts = from_first_person(model)
        fp = model.first_person
        M = len(fp.count)
        n_actions = M + len(COMPASS)
        expert_prior = 1 / n_actions if expert_prior is None else expert_prior
        q = np.full((M, n_actions), (1 - expert_prior) / (n_actions - 1))
        q[np.arange(M), np.arange(M)] = expert_prior
        # the spread of the FP state over all demonstration steps, per feature
        w = fp.count / fp.count.sum()
        mu = w @ fp.rel_mean
        second = np.einsum(
            "m,mde->de", w, fp.rel_cov + np.einsum("md,me->mde", fp.rel_mean, fp.rel_mean)
        )
        scale = np.sqrt(np.maximum(np.diag(second - np.outer(mu, mu)), 1e-6))
        return cls(
            model.n_objects,
            model.dt_s,
            tuple(model.R_m2),
            M,
            mean,
            cov,
            object_velocity,
            counts,
            q,
            fp.action.copy(),
            scale,
            model.oncoming,
        )

    @property
    def TM(self) -> np.ndarray:
        """The TM over every configuration, learned ones included (Fig. 4b)."""
        return transition_matrix(self.counts)

    def configurations(self, params: AFPParams) -> ConfigurationSet:
        """Every configuration, the expert's and the learned: the dictionary the particle
        filter runs over (the expert's alone in the ablation "no_incremental")."""
        M = self.n_offline if params.ablation == "no_incremental" else len(self.mean)
        return ConfigurationSet(
            self.mean[:M],
            self.cov[:M],
            self.object_velocity[:M],
            self.counts[:M, :M],
            observation_indices(self.n_objects),
            params.floor(self.n_objects),
            params.sigma_units,
        )

    def save(self, path) -> None:
        # the counts as (from, to, count) triples: with a configuration per D^+ the matrix is
        # thousands wide and nearly empty
        i, j = np.nonzero(self.counts)
        store.write_model(
            path,
            SCHEMA,
            SCHEMA_VERSION,
            {
                "n_objects": self.n_objects,
                "dt_s": self.dt_s,
                "R_m2": list(self.R_m2),
                "n_offline": self.n_offline,
                "mean": self.mean,
                "cov": self.cov,
                "object_velocity": self.object_velocity,
                "transitions": np.column_stack([i, j, self.counts[i, j]]),
                "q": self.q,
                "expert_actions": self.expert_actions,
                "scale": self.scale,
                "oncoming": self.oncoming and dataclasses.asdict(self.oncoming),
            },
        )

    @classmethod
    def load(cls, path) -> AFPModel:
        data = store.read_model(path, SCHEMA, SCHEMA_VERSION, stage="online")
        scalars = {"n_objects", "dt_s", "n_offline"}
        M = len(data["mean"])
        counts = np.zeros((M, M))
        i, j, n = data.pop("transitions").T
        counts[i.astype(int), j.astype(int)] = n
        prior = data.pop("oncoming", None)
        return cls(
            counts=counts,
            oncoming=OncomingPrior(**prior) if prior else None,
            **{
                k: (data[k] if k in scalars else tuple(data[k]) if k == "R_m2" else data[k])
                for k in cls.__dataclass_fields__
                if k not in ("counts", "oncoming")
            },
        )
