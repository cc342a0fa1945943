"""Make-style stages: an up-to-date stage does nothing; a changed config reruns the stages
that read it and those after them only."""

import shutil

from aif_sumo import manifest
from aif_sumo.cli import main
from aif_sumo.config import load_config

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
        manifest.record(config, stage)
    for stage in STAGES:
        out = _run(config_file, stage, capsys)
        assert "up to date" in out, stage
    assert "Table 1" in out  # `make run` ends with it, up to date or not
    assert not (config.run_dir / "timings.json").exists()  # nothing ran

    # more test episodes: only eval and the report are out of date
    config_file.write_text(config_file.read_text().replace("episodes = 4", "episodes = 3"))
    config = load_config(config_file)
    assert config.eval.episodes == 3
    stale = [s for s in STAGES if not manifest.up_to_date(config, s)]
    assert stale == ["eval", "report"]
    assert "episodes written" in _run(config_file, "eval", capsys)
    assert "up to date" not in _run(config_file, "report", capsys)
    assert all(manifest.up_to_date(config, s) for s in STAGES)

    # an output edited or removed by hand: that stage and those after it rerun
    (config.run_dir / "offline" / "fig2_single_left.png").unlink()
    stale = [s for s in STAGES if not manifest.up_to_date(config, s)]
    assert stale == ["offline"]  # until offline has run again, which changes its manifest
    _run(config_file, "offline", capsys)
    stale = [s for s in STAGES if not manifest.up_to_date(config, s)]
    assert stale == ["online", "report"]  # and eval, once online has written its new manifest
