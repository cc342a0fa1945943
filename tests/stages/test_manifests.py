"""Make-style stages: an up-to-date stage does nothing; a changed config reruns the stages
that read it and those after them only; a stage reads the outputs of those before it."""

import shutil

from aif_sumo.cli import main
from aif_sumo.config import load_config
from aif_sumo.stages import STAGES as RECORDS

from ..conftest import smoke_config_file

STAGES = ["demos", "offline", "online", "baselines", "eval", "report"]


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

    # an output removed by hand: that stage and those that read it rerun
    (config.run_dir / "offline" / "model_single_left.json").unlink()
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    assert stale == ["offline", "online", "report"]
    _run(config_file, "offline", capsys)
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    # offline's files are new (their metadata names this config file, not the copied run's)
    assert stale == ["online", "report"]

    # a table that offline reads: it and the stages after it, not demos or the baselines
    config_file.write_text(config_file.read_text() + "\n[offline]\ngng_max_units = 8\n")
    config = load_config(config_file)
    stale = [s for s in STAGES if not RECORDS[s].up_to_date(config)]
    assert stale == ["offline", "online", "eval", "report"]
