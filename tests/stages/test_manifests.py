"""Make-style stages: an up-to-date stage does nothing; a changed config reruns the stages
that read it and those after them only; a stage reads the outputs of those before it."""

import shutil

import pandas as pd
import pyarrow.parquet as pq
import pytest

from aif_sumo import plan
from aif_sumo.cli import main
from aif_sumo.config import load_config
from aif_sumo.stages import STAGES as RECORDS
from aif_sumo.stages import evaluate

from ..conftest import smoke_config_file

STAGES = ["demos", "offline", "online", "baselines", "eval", "report"]
AFP_MODELS = ("afp", "afp_no_preference")  # the methods that play AFP's trained models


def _run(config_file, stage, capsys) -> str:
    assert main([stage, "--config", str(config_file), "--workers", "1"]) == 0
    return capsys.readouterr().out


def test_up_to_date_stages_do_nothing_and_a_change_reruns_what_follows(
    pipeline,
    tmp_path,
    capsys,
):
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    config_file = smoke_config_file(tmp_path, results)
    config = load_config(config_file)
    for stage in STAGES:  # as if `aif-sumo <stage>` had made the copied results
        RECORDS[stage].record(config)
    for stage in STAGES:
        out = _run(config_file, stage, capsys)
        assert "up to date" in out, stage
    assert "Table 1" in out  # `make run` ends with it, up to date or not
    assert not (config.run_dir / "timings.json").exists()  # nothing ran

    # more test episodes: only eval and the report are out of date
    config_file.write_text(config_file.read_text().replace("episodes = 4", "episodes = 3"))
    config = load_config(config_file)
    assert config.eval.episodes == 3
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    assert stale == ["eval", "report"]
    assert "episodes written" in _run(config_file, "eval", capsys)
    assert "up to date" not in _run(config_file, "report", capsys)
    assert all(RECORDS[s].up_to_date(config) for s in STAGES)

    # an output removed by hand: that stage runs again; the stages after it read its key,
    # not its bytes, and stay up to date
    (config.run_dir / "offline" / "model_single_left.npz").unlink()
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    assert stale == ["offline"]
    _run(config_file, "offline", capsys)
    assert all(RECORDS[s].up_to_date(config) for s in STAGES)

    # a table that offline reads: it and the stages after it, not demos or the baselines
    config_file.write_text(config_file.read_text() + "\n[offline]\ngng_max_units = 8\n")
    config = load_config(config_file)
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    assert stale == ["offline", "online", "eval", "report"]
    assert set(RECORDS["eval"].status(config)) == {
        t.name for t in RECORDS["eval"].tasks(config) if t.params["method"] in AFP_MODELS
    }


def _recorded(pipeline, tmp_path, extra=""):
    results = tmp_path / "results"
    shutil.copytree(pipeline.run_dir, results / pipeline.run.name)
    config_file = smoke_config_file(tmp_path, results, extra)
    config = load_config(config_file)
    for stage in STAGES:  # as if `aif-sumo <stage>` had made the copied results
        RECORDS[stage].record(config)
    return config_file, config


def _files(folder) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _eval_rows(config, methods):
    rows = pq.read_table(config.run_dir / "eval" / "episodes.parquet").to_pandas()
    return rows[rows.method.isin(methods)].reset_index(drop=True)


def test_a_change_to_an_afp_module_reruns_afp_and_no_baseline(
    pipeline, tmp_path, capsys, monkeypatch
):
    config_file, config = _recorded(pipeline, tmp_path)
    baselines = _files(config.run_dir / "baselines")
    manifest = RECORDS["baselines"].manifest_path(config).read_bytes()
    others = [m for m in config.eval.methods if m != "afp"]
    rows, afp = _eval_rows(config, others), _eval_rows(config, ["afp"])
    # what one of the agent's modules does changes (its digest, as a real edit would)
    digest = plan._code_digest
    monkeypatch.setattr(
        plan,
        "_code_digest",
        lambda p: digest(p) + ("-edited" if p.name == "particle_filter.py" else ""),
    )
    stale = {s: set(RECORDS[s].status(config)) for s in STAGES}
    assert stale["online"] == {t.name for t in RECORDS["online"].tasks(config)}
    assert not stale["baselines"] and not stale["demos"] and not stale["offline"]
    assert stale["eval"] == {
        t.name for t in RECORDS["eval"].tasks(config) if t.params["method"] in AFP_MODELS
    }
    for stage in STAGES:
        _run(config_file, stage, capsys)
    assert _files(config.run_dir / "baselines") == baselines
    assert RECORDS["baselines"].manifest_path(config).read_bytes() == manifest
    pd.testing.assert_frame_equal(_eval_rows(config, others), rows)
    # the module's code is the same: AFP plays the same episodes again
    pd.testing.assert_frame_equal(_eval_rows(config, ["afp"]), afp)
    assert all(RECORDS[s].up_to_date(config) for s in STAGES)


def test_a_change_to_one_baselines_key_reruns_that_baseline_only(pipeline, tmp_path, capsys):
    config_file, config = _recorded(pipeline, tmp_path)
    online = _files(config.run_dir / "online")
    irl = _files(config.run_dir / "baselines" / "irl")
    config_file.write_text(config_file.read_text() + "\n[baselines.qlearning]\nalpha = 0.2\n")
    config = load_config(config_file)
    stale = {s: set(RECORDS[s].status(config)) for s in STAGES}
    assert not stale["online"] and not stale["offline"]
    assert stale["baselines"] == {
        t.name for t in RECORDS["baselines"].tasks(config) if t.params["method"] == "qlearning"
    }
    assert {t.split("-")[0] for t in stale["eval"]} == {"qlearning"}
    assert main(["status", "--config", str(config_file)]) == 0  # what would run, and why
    said = capsys.readouterr().out
    assert "online: up to date" in said and "baselines: 4 of" in said
    assert "config [baselines.qlearning] changed" in said
    assert "task baselines/qlearning-000-single changed" in said
    for stage in STAGES:
        _run(config_file, stage, capsys)
    assert _files(config.run_dir / "online") == online
    assert _files(config.run_dir / "baselines" / "irl") == irl
    assert all(RECORDS[s].up_to_date(config) for s in STAGES)


def test_more_test_episodes_run_only_the_missing_ones(pipeline, tmp_path, capsys):
    config_file, config = _recorded(pipeline, tmp_path)
    before = _eval_rows(config, config.eval.methods)
    config_file.write_text(config_file.read_text().replace("episodes = 4", "episodes = 5"))
    config = load_config(config_file)
    assert "up to date" in _run(config_file, "online", capsys)
    journaled = []
    real = evaluate._run_chunk
    monkeypatch = pytest.MonkeyPatch()
    with monkeypatch.context() as m:
        m.setattr(evaluate, "_run_chunk", lambda *a: journaled.append(a[5]) or real(*a))
        _run(config_file, "eval", capsys)
    assert journaled and all(seeds == [9] for seeds in journaled)  # the fifth test seed alone
    after = _eval_rows(config, config.eval.methods)
    pd.testing.assert_frame_equal(after[after.seed != 9].reset_index(drop=True), before)


def test_code_edited_while_a_stage_runs_is_not_recorded_as_what_made_its_files(
    pipeline, tmp_path, capsys, monkeypatch
):
    config_file, config = _recorded(pipeline, tmp_path)
    (config.run_dir / "offline" / "model_single_left.npz").unlink()
    manifest = RECORDS["offline"].manifest_path(config).read_bytes()
    real, digest = RECORDS["offline"].run, plan._code_digest

    def edited_meanwhile(*args, **kwargs):
        summary = real(*args, **kwargs)
        monkeypatch.setattr(plan, "_code_digest", lambda p: digest(p) + "-edited")
        return summary

    monkeypatch.setattr(type(RECORDS["offline"]), "run", lambda self, *a: edited_meanwhile(*a))
    assert main(["offline", "--config", str(config_file), "--workers", "1"]) == 2
    assert "changed while it ran" in capsys.readouterr().err
    assert RECORDS["offline"].manifest_path(config).read_bytes() == manifest


def test_a_stage_is_refused_only_when_what_its_tasks_read_is_out_of_date(
    pipeline, tmp_path, capsys
):
    config_file, config = _recorded(pipeline, tmp_path)
    config_file.write_text(config_file.read_text() + "\n[baselines.qlearning]\nalpha = 0.2\n")
    # Q-learning's test episodes read its models, which are out of date: refused
    assert main(["eval", "--config", str(config_file), "--workers", "1"]) == 2
    assert "run `aif-sumo baselines" in capsys.readouterr().err
    # a validation run of AFP's models reads nothing of the baselines: it runs
    validate = tmp_path / "validate.toml"
    validate.write_text(
        f"[run]\nname = 'validate'\nseed = 7\ntraining_seeds = 2\n"
        f"results_dir = '{config.run.results_dir}'\nscenarios_dir = '{config.run.scenarios_dir}'\n"
        f"models_of = '{config_file}'\n\n[eval]\nmethods = ['afp']\nsplit = 'validation'\n"
        f"episodes = 1\nscenarios = ['single_left', 'multi_right']\n"
    )
    out = _run(validate, "eval", capsys)
    rows = pq.read_table(load_config(validate).run_dir / "eval" / "episodes.parquet")
    assert set(rows["seed"].to_pylist()) == {2}  # the first validation seed
    assert "episodes written" in out
    report = _run(validate, "report", capsys)
    assert "Validation — safe overtake %" in report
