"""The situation model (paper §2.1): vocabularies, configurations, transition matrix, Eq. 3.

- A vocabulary S^i clusters one agent's generalized states with GNG-U; each cluster is a
  Gaussian with generalized mean [μ_Pos, μ_V] and a covariance.
- A configuration D = [s^E, s^O1, ...] is a tuple of clusters active together.
- The transition matrix TM[i, j] = P(D_{k+1} = j | D_k = i) counts consecutive pairs (Eq. 4).
- Eq. 3: X̃_k = A X̃_{k−1} + B μ_V(s_k) + w_k, with A = [[I, 0], [0, 0]], B = [[I dt], [I]].

`SituationModel` gathers them with the First-Person model and is stored as an npz with a
schema version: `SituationModel.load(path)` is the one way to read it back.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aif_sumo.errors import InputError
from aif_sumo.models.first_person import FirstPersonModel
from aif_sumo.models.gng import GNGU, GNGUParams

SCHEMA = "situation_model"
SCHEMA_VERSION = 3  # 2: the first person's edges are its room (observation.room); 3: an npz

GS_NAMES = ("s", "d", "speed_s", "speed_d")
# What the vocabularies are clustered over. Absolute s carries no meaning (every episode
# starts elsewhere on the road), so the expert is placed relative to the nearest object,
# as a fixed track placed the paper's expert: where it pulls out is part of its behaviour.
FEATURES = {
    "expert": ("s_to_object", "d", "speed_s", "speed_d"),
    "object": ("d", "speed_s", "speed_d"),
}


def cluster_features(ego_gs: np.ndarray, object_gs: list[np.ndarray]) -> dict[str, np.ndarray]:
    """Per agent, (N, F) the features of FEATURES from (T, 4) generalized states of one demo:
    the expert's s relative to the object nearest along s, then d and the velocities."""
    ds = np.stack([ego_gs[:, 0] - o[:, 0] for o in object_gs])  # (n, T)
    nearest = ds[np.abs(ds).argmin(axis=0), np.arange(ds.shape[1])]
    return {
        "expert": np.column_stack([nearest, ego_gs[:, 1:]]),
        "object": np.vstack([o[:, 1:] for o in object_gs]),
    }


@dataclass(frozen=True)
class Vocabulary:
    """S^i: one agent's clusters. mean: (L, 4) [μ_Pos, μ_V]; cov: (L, 4, 4); count: (L,)."""

    agent: str
    mean: np.ndarray
    cov: np.ndarray
    count: np.ndarray

    def __len__(self) -> int:
        return len(self.count)

    @property
    def mean_velocity(self) -> np.ndarray:
        """(L, 2) μ_V: the control vector of Eq. 3."""
        return self.mean[:, 2:]


def build_vocabulary(
    agent: str,
    gs: np.ndarray,
    features: np.ndarray,
    scale: np.ndarray,
    params: GNGUParams,
    rng: np.random.Generator,
) -> tuple[Vocabulary, np.ndarray]:
    """Cluster one agent's steps by `features: (N, F)`; returns the vocabulary (statistics of
    the generalized states `gs: (N, 4)` per cluster) and (N,) labels.

    `scale: (F,)` gives per feature the difference that counts as one unit: fixed physical
    scales rather than the data's spread, so that sensor noise on a car that keeps its lane
    is not blown up into clusters. Units that end with no sample are dropped.
    """
    features = features / scale
    gng = GNGU(params, rng).fit(features)
    raw = gng.predict(features)
    used, labels = np.unique(raw, return_inverse=True)
    mean = np.stack([gs[labels == c].mean(axis=0) for c in range(len(used))])
    cov = np.stack([sample_covariance(gs[labels == c]) for c in range(len(used))])
    count = np.bincount(labels, minlength=len(used))
    return Vocabulary(agent, mean, cov, count), labels


def sample_covariance(x: np.ndarray, ridge: float = 1e-6) -> np.ndarray:
    """Sample covariance, kept positive definite for clusters of one or few samples."""
    d = x.shape[1]
    cov = np.cov(x, rowvar=False) if len(x) > 1 else np.zeros((d, d))
    return np.atleast_2d(cov) + ridge * np.eye(d)


def configurations(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """labels: (N, 1 + n_objects) clusters of E and each O per step.

    Returns the dictionary D as (M, 1 + n_objects) cluster tuples, in sorted order, and
    (N,) the configuration of every step."""
    members, index = np.unique(labels, axis=0, return_inverse=True)
    return members, index.reshape(-1)


def transition_matrix(sequences: list[np.ndarray], M: int) -> tuple[np.ndarray, np.ndarray]:
    """Counts and TM (Eq. 4) from configuration sequences, one per demonstration.

    TM[i, j] = P(D_{k+1} = j | D_k = i). A configuration never left within a demonstration
    (only seen at its end) is made absorbing, so every row is a distribution.
    """
    counts = np.zeros((M, M), dtype=np.int64)
    for seq in sequences:
        np.add.at(counts, (seq[:-1], seq[1:]), 1)
    totals = counts.sum(axis=1, keepdims=True)
    TM = np.where(totals > 0, counts / np.maximum(totals, 1), np.eye(M))
    return counts, TM


def quasi_linear_step(x: np.ndarray, mu_v: np.ndarray, dt_s: float) -> np.ndarray:
    """Eq. 3 without noise: x: (..., 4) [pos, vel]; mu_v: (..., 2) -> (..., 4)."""
    return np.concatenate(
        [x[..., :2] + mu_v * dt_s, np.broadcast_to(mu_v, x[..., 2:].shape)], axis=-1
    )


def dynamics_noise(
    gs_sequences: list[np.ndarray],
    label_sequences: list[np.ndarray],
    vocab: Vocabulary,
    dt_s: float,
) -> np.ndarray:
    """(L, 4, 4) covariance of w_k in Eq. 3 per cluster: residuals of consecutive steps."""
    residuals = [[] for _ in range(len(vocab))]
    for gs, labels in zip(gs_sequences, label_sequences, strict=True):
        predicted = quasi_linear_step(gs[:-1], vocab.mean_velocity[labels[1:]], dt_s)
        for c, r in zip(labels[1:], gs[1:] - predicted, strict=True):
            residuals[c].append(r)
    return np.stack([sample_covariance(np.array(r).reshape(-1, 4)) for r in residuals])


@dataclass(frozen=True)
class OncomingPrior:
    """What the demonstrations show of the oncoming traffic, for the agent's belief over
    the cars it cannot see (`agents.afp.occupancy`): how many there are per metre of the
    opposite lane ahead of the expert, within PRIOR_AHEAD_M, and their speed along the road
    (negative) and its spread [m/s], as SUMO reports them."""

    density_per_m: float
    speed_mps: float
    speed_sd_mps: float


PRIOR_AHEAD_M = 500.0


def oncoming_prior(rows, expert: str) -> OncomingPrior | None:
    """The `OncomingPrior` of a scenario's demonstration rows (demos.parquet's: demo, step,
    vehicle, role, s, speed_s), `expert` the expert car's id; None without oncoming cars."""
    cars = rows[rows.role == "oncoming"]
    if cars.empty:
        return None
    me = rows[rows.vehicle == expert][["demo", "step", "s"]].rename(columns={"s": "s_me"})
    ahead = cars.merge(me, on=["demo", "step"]).eval("s - s_me")
    in_view = int(((ahead > 0) & (ahead <= PRIOR_AHEAD_M)).sum())
    return OncomingPrior(
        in_view / len(me) / PRIOR_AHEAD_M, float(cars.speed_s.mean()), float(cars.speed_s.std())
    )


@dataclass(frozen=True)
class SituationModel:
    """Everything offline learning produced for one scenario: what the online agent starts
    from. configurations: (M, 1 + n_objects); TM: (M, M); dynamics_cov[agent]: (L, 4, 4);
    on a two-way road, what the demonstrations show of the oncoming traffic."""

    scenario: str
    dt_s: float
    R_m2: tuple[float, float]
    vocabularies: dict[str, Vocabulary]
    configurations: np.ndarray
    transition_counts: np.ndarray
    TM: np.ndarray
    dynamics_cov: dict[str, np.ndarray]
    first_person: FirstPersonModel
    oncoming: OncomingPrior | None = None

    @property
    def n_objects(self) -> int:
        return self.configurations.shape[1] - 1

    def save(self, path: Path) -> None:
        from aif_sumo import store

        store.write_model(
            path,
            SCHEMA,
            SCHEMA_VERSION,
            {
                "scenario": self.scenario,
                "dt_s": self.dt_s,
                "R_m2": list(self.R_m2),
                "vocabularies": {a: dataclasses.asdict(v) for a, v in self.vocabularies.items()},
                "configurations": self.configurations,
                "transition_counts": self.transition_counts,
                "TM": self.TM,
                "dynamics_cov": self.dynamics_cov,
                "first_person": dataclasses.asdict(self.first_person),
                "oncoming": self.oncoming and dataclasses.asdict(self.oncoming),
            },
        )

    @classmethod
    def load(cls, path: str | Path) -> SituationModel:
        """Read a model written by `save`; a foreign file or another schema version is an
        InputError naming the file."""
        from aif_sumo import store

        data = store.read_model(Path(path), SCHEMA, SCHEMA_VERSION, stage="offline")
        return cls(
            scenario=data["scenario"],
            dt_s=data["dt_s"],
            R_m2=tuple(data["R_m2"]),
            vocabularies={a: Vocabulary(**v) for a, v in data["vocabularies"].items()},
            configurations=data["configurations"],
            transition_counts=data["transition_counts"],
            TM=data["TM"],
            dynamics_cov=data["dynamics_cov"],
            first_person=FirstPersonModel(**data["first_person"]),
            oncoming=OncomingPrior(**data["oncoming"]) if data.get("oncoming") else None,
        )


@dataclass(frozen=True)
class DemoLabels:
    """Per demonstration: generalized states (1 + n_objects, T, 4) of E and each O, their
    clusters (T, 1 + n_objects) and the configuration (T,)."""

    generalized_states: list[np.ndarray]
    clusters: list[np.ndarray]
    configuration: list[np.ndarray]


def learn_situation_model(
    scenario: str,
    demos: list[list[np.ndarray]],
    roads: list[np.ndarray],
    dt_s: float,
    R_m2: tuple[float, float],
    Q_m2: tuple[float, float],
    scale: dict[str, tuple[float, ...]],
    gng: GNGUParams,
    rng: np.random.Generator,
) -> tuple[SituationModel, DemoLabels]:
    """Offline learning for one scenario.

    demos: per demonstration, the observations Z (T, 2) of E then of each object;
    roads: per demonstration, (T, 2) the road's width and the lane's where E is [m];
    scale: per agent, the clustering scale of each of its FEATURES.
    """
    from aif_sumo.models.first_person import acceleration, build_first_person, relative_state
    from aif_sumo.models.nff import null_force_filter

    gs = [
        [null_force_filter(z, dt_s, R_m2, Q_m2).generalized_state for z in demo] for demo in demos
    ]
    lengths = [len(demo[0]) for demo in gs]
    ego_gs = np.vstack([demo[0] for demo in gs])
    n_objects = len(gs[0]) - 1
    object_gs = np.vstack([o for demo in gs for o in demo[1:]])  # demo by demo, object by object
    demo_features = [cluster_features(demo[0], demo[1:]) for demo in gs]
    features = {a: np.vstack([f[a] for f in demo_features]) for a in FEATURES}
    vocab_e, labels_e = build_vocabulary(
        "expert", ego_gs, features["expert"], np.asarray(scale["expert"]), gng, rng
    )
    vocab_o, labels_o = build_vocabulary(
        "object", object_gs, features["object"], np.asarray(scale["object"]), gng, rng
    )

    ego_labels = np.split(labels_e, np.cumsum(lengths)[:-1])
    object_labels = np.split(labels_o, np.cumsum(np.repeat(lengths, n_objects))[:-1])
    clusters = [
        np.column_stack([ego_labels[i], *object_labels[i * n_objects : (i + 1) * n_objects]])
        for i in range(len(demos))
    ]
    members, flat = configurations(np.vstack(clusters))
    per_demo = np.split(flat, np.cumsum(lengths)[:-1])
    counts, TM = transition_matrix(per_demo, len(members))

    relative = np.vstack(
        [relative_state(demo[0], demo[1:], w) for demo, w in zip(gs, roads, strict=True)]
    )
    ego_accel = np.concatenate([acceleration(demo[0][:, 2], dt_s) for demo in gs])
    first_person = build_first_person(flat, relative, ego_gs[:, 2:], ego_accel, len(members))
    noise = {
        "expert": dynamics_noise([d[0] for d in gs], ego_labels, vocab_e, dt_s),
        "object": dynamics_noise([o for d in gs for o in d[1:]], object_labels, vocab_o, dt_s),
    }
    model = SituationModel(
        scenario,
        dt_s,
        tuple(R_m2),
        {"expert": vocab_e, "object": vocab_o},
        members,
        counts,
        TM,
        noise,
        first_person,
    )
    return model, DemoLabels([np.stack(d) for d in gs], clusters, per_demo)


def offline_models(run_dir: Path) -> dict[int, SituationModel]:
    """The offline stage's model for each object count in the run folder `run_dir` (the
    first demonstrated scenario with it)."""
    out = Path(run_dir) / "offline"
    paths = sorted(out.glob("model_*.npz"))
    if not paths:
        raise InputError(f"{out}: no offline model (model_*.npz); run `aif-sumo offline` first")
    models: dict[int, SituationModel] = {}
    for path in paths:
        model = SituationModel.load(path)
        models.setdefault(model.n_objects, model)
    return models
