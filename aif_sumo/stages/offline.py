"""offline: expert demonstrations → the situation and First-Person models, per scenario.

Writes under results/<run>/offline/: clusters, configurations, transitions and labels as
Parquet (a `scenario` column in each), `model_<scenario>.npz` (load it with
`SituationModel.load`), and the paper's Fig. 2 as PNG (its Fig. 4a, the TM of each object
count's model, is drawn by the online stage beside Fig. 4b).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from aif_sumo import store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.models.gng import GNGUParams
from aif_sumo.models.situation import (
    GS_NAMES,
    DemoLabels,
    SituationModel,
    learn_situation_model,
    oncoming_prior,
)
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import derive_rng
from aif_sumo.stages import STAGES

STAGE = STAGES["offline"]

DEMO_COLUMNS = [
    "scenario",
    "demo",
    "step",
    "vehicle",
    "role",
    "s",
    "speed_s",
    "road_width_m",
    "lane_width_m",
    "z_s",
    "z_d",
]


@dataclass(frozen=True)
class OfflineSummary:
    models: dict[str, SituationModel]
    path: str

    def lines(self) -> list[str]:
        return [
            *(
                f"offline: {name}: "
                + ", ".join(f"{len(v)} {agent} clusters" for agent, v in model.vocabularies.items())
                + f", {len(model.configurations)} configurations"
                for name, model in self.models.items()
            ),
            f"offline: written to {self.path}",
        ]


def gng_params(config: Config) -> GNGUParams:
    c = config.offline
    return GNGUParams(
        max_units=c.gng_max_units,
        lambda_=c.gng_lambda,
        eps_b=c.gng_eps_b,
        eps_n=c.gng_eps_n,
        max_age=c.gng_max_age,
        alpha=c.gng_alpha,
        beta=c.gng_beta,
        k=c.gng_k,
        epochs=c.gng_epochs,
        min_error=c.gng_min_error,
    )


def run(config: Config, executor: Executor = IN_PROCESS, stale=None) -> OfflineSummary:
    """Learn every demonstrated scenario's models, in this process (`executor` unused: the
    scenarios are few and quick)."""
    from aif_sumo import figures  # matplotlib: slow to import, so only where it draws

    demos_dir = config.run_dir / "demos"
    rows = store.read_table(demos_dir / "demos.parquet", DEMO_COLUMNS, stage="demos").to_pandas()
    outcomes = store.read_table(
        demos_dir / "outcomes.parquet", ["scenario", "demo", "outcome"], stage="demos"
    ).to_pandas()
    # Only what the expert did well is imitated; the traffic is as every demonstration met it.
    everything = rows
    good = outcomes[outcomes.outcome == "overtake"][["scenario", "demo"]]
    rows = rows.merge(good, on=["scenario", "demo"])
    out = config.run_dir / "offline"
    tables = {name: [] for name in ("clusters", "configurations", "transitions", "labels")}
    models = {}
    for name in sorted(rows.scenario.unique()):
        scenario = find_scenario(config.run.scenarios_dir, name)
        df = rows[rows.scenario == name].sort_values(["demo", "step"])
        order = [v.id for v in scenario.vehicles]  # E first, then the objects
        demos, roads, keys = [], [], []
        for demo, d in df.groupby("demo", sort=True):
            demos.append([d[d.vehicle == v][["z_s", "z_d"]].to_numpy() for v in order])
            roads.append(d[d.vehicle == order[0]][["road_width_m", "lane_width_m"]].to_numpy())
            keys.append(demo)
        model, labels = learn_situation_model(
            name,
            demos,
            roads,
            scenario.step_length_s,
            config.sensor.R_m2,
            config.offline.nff_Q_m2,
            {"expert": config.offline.cluster_scale, "object": config.offline.cluster_scale[1:]},
            gng_params(config),
            derive_rng(config.run.seed, "offline", name),
        )
        traffic = oncoming_prior(everything[everything.scenario == name], order[0])
        model = dataclasses.replace(model, oncoming=traffic)
        models[name] = model
        model.save(out / f"model_{name}.npz")
        tables["clusters"].append(_clusters(model))
        tables["configurations"].append(_configurations(model))
        tables["transitions"].append(_transitions(model))
        tables["labels"].append(_labels(name, keys, order, labels))
        figures.fig2_situation(
            name, labels.generalized_states, labels.clusters, out / f"fig2_{name}.png"
        )
    meta = STAGE.meta(config, STAGE.fingerprint(config))
    for table, parts in tables.items():
        store.write_table(out / f"{table}.parquet", pa.concat_tables(parts), meta)
    return OfflineSummary(models, str(out))


def _clusters(model: SituationModel) -> pa.Table:
    cols = {
        "scenario": [],
        "agent": [],
        "cluster": [],
        "count": [],
        **{f"mean_{n}": [] for n in GS_NAMES},
        "cov": [],
    }
    for agent, v in model.vocabularies.items():
        for c in range(len(v)):
            cols["scenario"].append(model.scenario)
            cols["agent"].append(agent)
            cols["cluster"].append(c)
            cols["count"].append(int(v.count[c]))
            for i, n in enumerate(GS_NAMES):
                cols[f"mean_{n}"].append(float(v.mean[c, i]))
            cols["cov"].append(v.cov[c].reshape(-1).tolist())
    return pa.table(cols)


def _configurations(model: SituationModel) -> pa.Table:
    fp = model.first_person
    M = len(model.configurations)
    return pa.table(
        {
            "scenario": [model.scenario] * M,
            "configuration": np.arange(M),
            "expert_cluster": model.configurations[:, 0],
            "object_clusters": model.configurations[:, 1:].tolist(),
            "count": fp.count,
            "rel_mean": fp.rel_mean.tolist(),
            "rel_cov": fp.rel_cov.reshape(M, -1).tolist(),
            "expert_speed_s": fp.velocity[:, 0],
            "expert_speed_d": fp.velocity[:, 1],
            "action_accel_s": fp.action[:, 0],
            "action_speed_d": fp.action[:, 1],
        }
    )


def _transitions(model: SituationModel) -> pa.Table:
    i, j = np.nonzero(model.TM)
    return pa.table(
        {
            "scenario": [model.scenario] * len(i),
            "from": i,
            "to": j,
            "count": model.transition_counts[i, j],
            "probability": model.TM[i, j],
        }
    )


def _labels(name: str, demos: list[int], order: list[str], labels: DemoLabels) -> pa.Table:
    cols = {
        k: []
        for k in (
            "scenario",
            "demo",
            "step",
            "vehicle",
            "role",
            "cluster",
            "configuration",
            *(f"gs_{n}" for n in GS_NAMES),
        )
    }
    for demo, gs, clusters, conf in zip(
        demos, labels.generalized_states, labels.clusters, labels.configuration, strict=True
    ):
        T = len(conf)
        for v, vid in enumerate(order):
            cols["scenario"] += [name] * T
            cols["demo"] += [demo] * T
            cols["step"] += list(range(T))
            cols["vehicle"] += [vid] * T
            cols["role"] += ["expert" if v == 0 else "object"] * T
            cols["cluster"] += clusters[:, v].tolist()
            cols["configuration"] += conf.tolist()
            for i, n in enumerate(GS_NAMES):
                cols[f"gs_{n}"] += gs[v, :, i].tolist()
    return pa.table(cols)
