"""Baseline BC: behaviour cloning, the pure-imitation reference.

A classifier from the learner's observation (`observation.vector`) to the compass action
the expert took there, fitted on the demonstrations AFP learns from (`demos/demos.parquet`:
SUMO's driver overtaking on the left) and never trained in SUMO: how far imitation alone
gets before any online learning. The expert's action at a step is the compass direction
nearest to what it did over that step (`compass.of_step`, as IRL reads its demonstrations).

The classifier is scikit-learn's multi-layer perceptron on standardised observations, with
the settings [baselines] `bc_*` give it (`mlp_settings`: two ReLU layers of `bc_hidden`
units, L2 penalty `bc_l2`, Adam's step `bc_learning_rate`, at most `bc_epochs` passes),
fitted with the training run's own seed. The model file holds the scaler and the network's
weights (an npz). Acting applies them with numpy: the same argmax as `MLPClassifier.predict`,
which costs about a millisecond a call (its input checks and thread pools), more than ten
SUMO steps; a test asserts they agree.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler

from aif_sumo import observation, sensing, sight, store
from aif_sumo.agents import compass
from aif_sumo.agents.base import LastDelivered
from aif_sumo.config import BaselinesConfig, Config
from aif_sumo.scenario import find_scenario
from aif_sumo.sim import VehicleState

# 2: the observation ends with the room to the edges; 3: an npz, not JSON; 4: the room of the
# lanes a pass takes and, on a two-way road, the oncoming car and the sight
SCHEMA_VERSION = 4
EXPERT = "expert"  # the expert car's key among a demonstration step's states


def mlp_settings(b: BaselinesConfig) -> dict:
    """[baselines] bc_* as MLPClassifier's arguments."""
    return {
        "hidden_layer_sizes": (b.bc_hidden,) * 2,
        "alpha": b.bc_l2,
        "learning_rate_init": b.bc_learning_rate,
        "max_iter": b.bc_epochs,
    }


class BehaviourCloning(LastDelivered):
    """The expert's compass action as a classifier of its view predicts it, frozen once
    fitted: it learns nothing in SUMO."""

    method = "bc"

    def __init__(
        self,
        n_objects: int,
        speed_step_mps: float,
        lateral_mps: float,
        mean: np.ndarray,
        scale: np.ndarray,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        classes: np.ndarray,
    ):
        self.n_objects = n_objects
        self.speed_step_mps, self.lateral_mps = speed_step_mps, lateral_mps
        self.mean, self.scale = np.asarray(mean, float), np.asarray(scale, float)
        self.weights = [np.asarray(w, float) for w in weights]
        self.biases = [np.asarray(b, float) for b in biases]
        self.classes = np.asarray(classes, int)

    @classmethod
    def from_demos(
        cls,
        demos: pd.DataFrame,
        n_objects: int,
        speed_step_mps: float,
        lateral_mps: float,
        seed: int,
        eyes: dict[str, float | None] | None = None,
        **mlp,
    ) -> BehaviourCloning:
        """Fitted on the demonstrations in `demos` (the demos stage's rows) with `n_objects`
        objects, seen with `eyes` (`fitting_set`), `mlp` the classifier's settings
        (`mlp_settings`), its weights drawn and its batches shuffled with `seed`."""
        X, y = fitting_set(demos, n_objects, eyes)
        scaler = StandardScaler().fit(X)
        mlp = MLPClassifier(**mlp, random_state=seed)
        with warnings.catch_warnings():  # a fit stopped by max_iter: its model says so
            warnings.simplefilter("ignore", ConvergenceWarning)
            mlp.fit(scaler.transform(X), y)
        return cls(
            n_objects,
            speed_step_mps,
            lateral_mps,
            scaler.mean_,
            scaler.scale_,
            mlp.coefs_,
            mlp.intercepts_,
            mlp.classes_,
        )

    @classmethod
    def new(
        cls, config: Config, n_objects: int, demos: pd.DataFrame, seed: int
    ) -> BehaviourCloning:
        """Fitted on `demos` as [baselines] and [protocol] set it, seen with the eyes of
        the learner on each of the scenarios."""
        p = config.protocol
        eyes = {
            name: sensing.sight_of(find_scenario(config.run.scenarios_dir, name))
            for name in demos.scenario.unique()
        }
        return cls.from_demos(
            demos,
            n_objects,
            p.speed_step_mps,
            p.lateral_mps,
            seed,
            eyes,
            **mlp_settings(config.baselines),
        )

    def choose(self, X: np.ndarray) -> np.ndarray:
        """The action index for each observation row of X: the network's argmax."""
        h = (np.atleast_2d(X) - self.mean) / self.scale
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.maximum(h @ w + b, 0.0)
        out = h @ self.weights[-1] + self.biases[-1]
        if out.shape[1] == 1:  # two classes: one logistic output
            return self.classes[(out[:, 0] > 0).astype(int)]
        return self.classes[out.argmax(axis=1)]

    # --- an episode ----------------------------------------------------------------------

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        super().begin(learner, sorted(objects), rng)

    def decide(self) -> tuple[float, float]:
        states = self.seen
        me = states[self.learner]
        a = int(self.choose(observation.view(states, self.learner, self.objects))[0])
        return compass.velocity(a, me.speed_s, self.speed_step_mps, self.lateral_mps)

    # --- files ---------------------------------------------------------------------------

    def save(self, path) -> None:
        store.write_model(
            path,
            self.method,
            SCHEMA_VERSION,
            {
                "n_objects": self.n_objects,
                "speed_step_mps": self.speed_step_mps,
                "lateral_mps": self.lateral_mps,
                "mean": self.mean,
                "scale": self.scale,
                "weights": self.weights,
                "biases": self.biases,
                "classes": self.classes,
            },
        )

    @classmethod
    def load(cls, path, config: Config | None = None, n_objects: int | None = None):
        d = store.read_model(path, cls.method, SCHEMA_VERSION, stage="baselines")
        return cls(
            d["n_objects"],
            d["speed_step_mps"],
            d["lateral_mps"],
            d["mean"],
            d["scale"],
            d["weights"],
            d["biases"],
            d["classes"],
        )


def fitting_set(
    demos: pd.DataFrame, n_objects: int, eyes: dict[str, float | None] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(observations, actions) of every demonstration in `demos` with `n_objects` objects;
    `eyes`: per scenario, how far the learner's eyes reach (`sensing.sight_of`; none named:
    it sees every car)."""
    eyes = eyes or {}
    pairs = [
        examples(rows, eyes.get(scenario))
        for (scenario, _), rows in demos.groupby(["scenario", "demo"], sort=True)
    ]
    pairs = [p for p in pairs if p[2] == n_objects and len(p[1])]
    if not pairs:
        raise ValueError(f"no demonstration with {n_objects} objects to clone")
    return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])


def examples(rows: pd.DataFrame, eyes: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """(observations, actions, objects) of one demonstration (its rows of demos.parquet): at
    every step but the last, the learner's view of the expert's situation (as far as `eyes`
    reach on a two-way road: `sight`) and the compass action of its next step."""
    ids = sorted(rows[rows.role == "object"].vehicle.unique())
    steps = [_states(at) for _, at in rows.groupby("step", sort=True)]
    steps = [(t, states) for t, states in steps if EXPERT in states]
    X, y = [], []
    for (t0, now), (t1, nxt) in zip(steps, steps[1:], strict=False):
        seen = now if eyes is None else sight.seen(now, eyes)
        X.append(observation.view(seen, EXPERT, ids))
        me, me_next = now[EXPERT], nxt[EXPERT]
        y.append(compass.of_step(me.speed_s, me.d, me_next.speed_s, me_next.d, t1 - t0))
    two_way = bool(steps) and observation.two_way(steps[0][1][EXPERT])
    shape = (len(X), observation.size(len(ids), two_way))
    return np.array(X).reshape(shape), np.array(y, dtype=int), len(ids)


def _states(rows: pd.DataFrame) -> tuple[float, dict[str, VehicleState]]:
    """A step's rows as (time [s], the road-frame states), the expert's as the learner's."""
    states = {}
    for r in rows.itertuples():
        vid, role = (EXPERT, "learner") if r.role == "expert" else (r.vehicle, r.role)
        states[vid] = VehicleState(
            id=vid,
            role=role,
            x=r.x,
            y=r.y,
            s=r.s,
            d=r.d,
            speed_s=r.speed_s,
            speed_d=r.speed_d,
            lane=r.lane,
            length=r.length,
            width=r.width,
            road_width_m=r.road_width_m,
            lane_width_m=r.lane_width_m,
            centre_line_m=r.centre_line_m,
        )
    return rows.time_s.iloc[0], states
