import dataclasses
import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo.config import load_config
from aif_sumo.errors import InputError
from aif_sumo.stages import demos

from ..conftest import ROOT, SCENARIOS


def _config(tmp_path, seed=7, per_scenario=3):
    config = load_config(ROOT / "pipelines" / "smoke.toml")
    run = dataclasses.replace(
        config.run, seed=seed, results_dir=str(tmp_path), scenarios_dir=str(SCENARIOS)
    )
    return dataclasses.replace(
        config, run=run, demos=dataclasses.replace(config.demos, per_scenario=per_scenario)
    )


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demos")
    summary = demos.run(_config(tmp))
    out = tmp / "smoke" / "demos"
    return (
        summary,
        pq.read_table(out / "demos.parquet"),
        pq.read_table(out / "outcomes.parquet"),
        out,
    )


def test_demos_rows_have_the_documented_columns(smoke):
    _, rows, outcomes, _ = smoke
    assert rows.column_names == [
        "scenario",
        "demo",
        "seed",
        "step",
        "time_s",
        "vehicle",
        "role",
        "x",
        "y",
        "s",
        "d",
        "speed_s",
        "speed_d",
        "lane",
        "length",
        "width",
        "road_width_m",
        "lane_width_m",
        "centre_line_m",
        "z_s",
        "z_d",
    ]
    assert outcomes.column_names == ["scenario", "demo", "seed", "outcome", "steps", "duration_s"]
    df = rows.to_pandas()
    # one row per vehicle per step: ego + 1 object in single_left, ego + 2 in multi_left
    per_step = df.groupby(["scenario", "demo", "step"]).size()
    assert set(per_step.loc["single_left"]) == {2} and set(per_step.loc["multi_left"]) == {3}
    assert set(df.role) == {"expert", "object"}
    assert outcomes.num_rows == 6


def test_the_expert_overtakes_on_the_left(smoke):
    summary, rows, outcomes, _ = smoke
    assert summary.overtake_share >= 0.95
    df = rows.to_pandas()
    ego = df[df.role == "expert"]
    # it pulls out into the left lane (lane 1) and never uses the right of the object
    assert (ego.groupby(["scenario", "demo"]).lane.max() == 1).all()
    assert set(outcomes.column("outcome").to_pylist()) == {"overtake"}


def test_observations_carry_sensor_noise_of_the_configured_size(smoke, tmp_path):
    df = smoke[1].to_pandas()
    noise = df[["z_s", "z_d"]].to_numpy() - df[["s", "d"]].to_numpy()
    R = _config(tmp_path).sensor.R_m2
    assert noise.std(axis=0) == pytest.approx(np.sqrt(R), rel=0.15)
    assert abs(noise.mean()) < 0.1 * np.sqrt(R[0])


def test_same_seed_same_rows_other_seed_other_rows(smoke, tmp_path):
    again = tmp_path / "again"
    demos.run(_config(again))
    assert pq.read_table(again / "smoke" / "demos" / "demos.parquet").equals(smoke[1])
    other = tmp_path / "other"
    demos.run(_config(other, seed=8))
    assert not pq.read_table(other / "smoke" / "demos" / "demos.parquet").equals(smoke[1])


def test_outputs_carry_provenance_and_no_temporary_files(smoke):
    out = smoke[3]
    meta = json.loads(pq.read_schema(out / "demos.parquet").metadata[b"aif_sumo"])
    assert meta["seed"] == 7 and meta["stage"] == "demos" and len(meta["config_hash"]) == 16
    assert "libsumo" in meta["versions"]
    assert sorted(p.name for p in out.iterdir()) == ["demos.parquet", "outcomes.parquet"]


def test_too_few_expert_overtakes_are_refused_and_nothing_is_written(tmp_path):
    # the expert cannot pass in 2 s: the gate in the stage itself refuses its demonstrations
    scenarios = tmp_path / "scenarios"
    shutil.copytree(SCENARIOS, scenarios)
    routes = scenarios / "single_left" / "single_left.rou.xml"
    routes.write_text(
        routes.read_text().replace('"aif.time_limit_s" value="40"', '"aif.time_limit_s" value="2"')
    )
    config = _config(tmp_path)
    config = dataclasses.replace(
        config,
        run=dataclasses.replace(config.run, scenarios_dir=str(scenarios)),
        demos=dataclasses.replace(config.demos, scenarios=("single_left",)),
    )
    with pytest.raises(
        InputError,
        match=r"overtook in 0\.0% of 3 demonstrations, fewer than "
        r"\[demos\] min_overtake_share = 95%",
    ):
        demos.run(config)
    out = config.run_dir / "demos"
    assert not (out / "demos.parquet").exists() and not (out / "outcomes.parquet").exists()
