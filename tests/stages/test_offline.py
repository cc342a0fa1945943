import dataclasses

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo.config import load_config
from aif_sumo.errors import InputError
from aif_sumo.models.situation import SituationModel
from aif_sumo.stages import demos, offline

from ..conftest import ROOT, SCENARIOS

FILES = ["clusters.parquet", "configurations.parquet", "labels.parquet", "transitions.parquet"]


def _config(results, seed=7):
    config = load_config(ROOT / "pipelines" / "smoke.toml")
    run = dataclasses.replace(
        config.run, seed=seed, results_dir=str(results), scenarios_dir=str(SCENARIOS)
    )
    return dataclasses.replace(config, run=run)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    results = tmp_path_factory.mktemp("offline")
    config = _config(results)
    demos.run(config)
    return config, offline.run(config)


def test_smoke_demos_give_clusters_per_agent_and_configurations(smoke):
    _, summary = smoke
    assert set(summary.models) == {"single_left", "multi_left"}
    for model in summary.models.values():
        assert len(model.vocabularies["expert"]) >= 2
        assert len(model.vocabularies["object"]) >= 2
        assert len(model.configurations) >= 3
        assert model.TM.sum(axis=1) == pytest.approx(np.ones(len(model.TM)))
    assert summary.models["multi_left"].n_objects == 2


def test_outputs_and_model_file_round_trip(smoke):
    config, summary = smoke
    out = config.run_dir / "offline"
    for name in FILES:
        assert pq.read_table(out / name).num_rows > 0
    for name, model in summary.models.items():
        assert (out / f"fig2_{name}.png").stat().st_size > 10_000
        assert not (out / f"fig4a_{name}.png").exists()  # online draws Fig. 4a, beside 4b
        loaded = SituationModel.load(out / f"model_{name}.npz")
        assert _same(dataclasses.asdict(loaded), dataclasses.asdict(model))


def _same(a, b) -> bool:
    """Equal exactly, each array with its dtype."""
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


def test_labels_cover_every_demo_step(smoke):
    config, _ = smoke
    out = config.run_dir
    labels = pq.read_table(out / "offline" / "labels.parquet").to_pandas()
    rows = pq.read_table(out / "demos" / "demos.parquet").to_pandas()
    assert len(labels) == len(rows)
    assert labels.cluster.ge(0).all() and labels.configuration.ge(0).all()


def test_the_expert_action_in_each_configuration_is_its_mean_acceleration_and_lateral_speed(
    smoke,
):
    config, summary = smoke
    labels = pq.read_table(config.run_dir / "offline" / "labels.parquet").to_pandas()
    model = summary.models["single_left"]
    ego = labels[(labels.scenario == "single_left") & (labels.role == "expert")].copy()
    ego = ego.sort_values(["demo", "step"])
    accel = ego.groupby("demo").gs_speed_s.transform(lambda v: np.append(np.diff(v), np.nan))
    ego["accel"] = accel.ffill() / 0.2  # the last step repeats the one before
    means = ego.groupby("configuration")[["gs_speed_s", "gs_speed_d", "accel"]].mean()
    fp = model.first_person
    assert fp.velocity[means.index] == pytest.approx(means[["gs_speed_s", "gs_speed_d"]].to_numpy())
    assert fp.action[means.index, 0] == pytest.approx(means.accel.to_numpy())
    assert fp.action[:, 1] == pytest.approx(fp.velocity[:, 1])


def test_same_seed_gives_identical_files(smoke, tmp_path):
    config, _ = smoke
    again = _config(tmp_path)
    demos.run(again)
    offline.run(again)
    for name in [*FILES, "model_single_left.npz", "model_multi_left.npz"]:
        a, b = config.run_dir / "offline" / name, again.run_dir / "offline" / name
        if name.endswith(".parquet"):
            assert pq.read_table(a).equals(pq.read_table(b)), name
        else:
            assert a.read_bytes() == b.read_bytes(), name


def test_missing_demos_name_the_stage_to_run_first(tmp_path):
    with pytest.raises(InputError, match="demos.parquet: not found; run `aif-sumo demos` first"):
        offline.run(_config(tmp_path))
