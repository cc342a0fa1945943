import subprocess
import sys

from .conftest import ROOT


def _cli(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "aif_sumo.cli", *args], cwd=cwd, capture_output=True, text=True
    )


def test_bad_config_exits_2_with_one_line_and_no_output(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f"[run]\nresults_dir = '{tmp_path / 'results'}'\n[demos]\nper_scenario = -1\n")
    run = _cli("demos", "--config", str(bad))
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        f"aif-sumo: error: {bad}: [demos] per_scenario = -1: expected a value in [1, 100000]"
    ]
    assert not (tmp_path / "results").exists()


def test_unknown_scenario_exits_2_naming_it(tmp_path):
    (tmp_path / "empty").mkdir()  # a scenarios folder without that scenario
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        f"[run]\nresults_dir = '{tmp_path / 'results'}'\n"
        f"scenarios_dir = '{tmp_path / 'empty'}'\n"
        "[demos]\nscenarios = ['single_left']\n"
    )
    run = _cli("demos", "--config", str(cfg))
    assert run.returncode == 2
    assert "no scenario 'single_left'" in run.stderr and "Traceback" not in run.stderr
    assert not (tmp_path / "results").exists()


def test_missing_config_exits_2(tmp_path):
    run = _cli("demos", "--config", str(tmp_path / "nope.toml"))
    assert run.returncode == 2 and "config file not found" in run.stderr


def test_demos_command_prints_the_overtake_share(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        f"[run]\nname = 'cli'\nresults_dir = '{tmp_path}'\n"
        "[demos]\nscenarios = ['single_left']\nper_scenario = 2\n"
    )
    run = _cli("demos", "--config", str(cfg))
    assert run.returncode == 0, run.stderr
    assert "the expert overtook in 100.0% of 2 demonstrations" in run.stdout
    assert (tmp_path / "cli" / "demos" / "demos.parquet").is_file()


def _empty_run(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[run]\nresults_dir = '{tmp_path / 'results'}'\n")
    return cfg


def test_eval_before_training_names_the_stage_to_run(tmp_path):
    run = _cli("eval", "--config", str(_empty_run(tmp_path)))
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert "run `aif-sumo online` first" in run.stderr
    assert not (tmp_path / "results").exists()


def test_report_before_eval_names_the_stage_to_run(tmp_path):
    run = _cli("report", "--config", str(_empty_run(tmp_path)))
    assert run.returncode == 2 and "run `aif-sumo eval` first" in run.stderr
    assert not (tmp_path / "results").exists()
