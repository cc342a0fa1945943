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


def test_an_error_nobody_foresaw_is_one_line_exit_1_and_a_log(tmp_path, monkeypatch, capsys):
    from aif_sumo.cli import main
    from aif_sumo.stages import demos

    def broken(*args, **kwargs):
        raise RuntimeError("something deep down\nand its second line")

    monkeypatch.setattr(demos, "run", broken)
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[run]\nname = 'cli'\nresults_dir = '{tmp_path}'\n")
    assert main(["demos", "--config", str(cfg), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    [line] = err.strip().splitlines()
    assert line.startswith("aif-sumo: demos failed: RuntimeError: something deep down (")
    [log] = (tmp_path / "cli" / "logs").glob("demos-*.log")
    assert str(log) in line
    assert "Traceback" in log.read_text() and "in broken" in log.read_text()


def _inputs(tmp_path):
    """Inputs, good and bad, for every command: (name, argv)."""
    (tmp_path / "folder.toml").mkdir()
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)))
    (tmp_path / "types.toml").write_text("[run]\nname = 3\nseed = 'x'\n[eval]\nmethods = 5\n")
    (tmp_path / "garbage.net.xml").write_text("<net><edge id='e'><lane></net>")
    (tmp_path / "empty.net.xml").write_text("")
    configs = ["folder.toml", "binary.toml", "types.toml", "missing.toml"]
    rows = [
        (
            f"{stage} {c}",
            [stage, "--config", str(tmp_path / c)]
            + (["--workers", "1"] if stage != "status" else []),
        )
        for stage in (
            "demos",
            "offline",
            "online",
            "baselines",
            "eval",
            "adapt",
            "report",
            "status",
        )
        for c in configs
    ]
    for net in ("garbage.net.xml", "empty.net.xml", "missing.net.xml"):
        rows.append(
            (
                f"scenario {net}",
                [
                    "scenario",
                    "new",
                    "--net",
                    str(tmp_path / net),
                    "--route",
                    "e",
                    "--out",
                    str(tmp_path / "out"),
                ],
            )
        )
    rows += [
        (
            "scenario bad route",
            [
                "scenario",
                "new",
                "--net",
                str(ROOT / "sumo_scenarios" / "paper" / "networks" / "two_lane.net.xml"),
                "--route",
                ",,nope",
                "--objects",
                "7",
                "--out",
                str(tmp_path / "out2"),
            ],
        ),
        (
            "replay missing run",
            [
                "replay",
                "--run",
                str(tmp_path / "nope"),
                "--method",
                "afp",
                "--scenario",
                "single_left",
                "--seed",
                "1",
            ],
        ),
        (
            "replay a file as run",
            [
                "replay",
                "--run",
                str(tmp_path / "binary.toml"),
                "--method",
                "afp",
                "--scenario",
                "x",
                "--seed",
                "-3",
            ],
        ),
    ]
    return rows


def test_no_input_to_any_command_ends_in_a_traceback(tmp_path, capsys):
    # each of these is foreseen: its own line and exit 2 (the test above: the unforeseen)
    from aif_sumo.cli import main

    for name, argv in _inputs(tmp_path):
        status = main(argv)
        err = capsys.readouterr().err
        assert status == 2 and "Traceback" not in err, (name, err)
        assert len(err.strip().splitlines()) == 1, (name, err)


def test_a_command_leaves_the_signal_handlers_as_they_were(tmp_path):
    import signal

    from aif_sumo.cli import main

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    main(["status", "--config", str(tmp_path / "missing.toml")])
    assert {s: signal.getsignal(s) for s in before} == before
