"""One stage at a time in a run folder: a second invocation is one line, exit 2, and touches
nothing; a lock left by a process that is gone is taken over; other runs go side by side."""

import json
import multiprocessing
import os

import pytest

from aif_sumo import lock
from aif_sumo.cli import main
from aif_sumo.errors import InputError

from .conftest import smoke_config_file


def _tree(root):
    """Every path under `root`, with each file's bytes and time of change."""
    return sorted(
        (str(p.relative_to(root)), p.is_file() and (p.read_bytes(), p.stat().st_mtime_ns))
        for p in root.rglob("*")
    )


def test_a_second_stage_on_a_locked_run_is_one_line_exit_2_and_touches_nothing(tmp_path, capsys):
    results = tmp_path / "results"
    config = smoke_config_file(tmp_path, results)
    with lock.held(results / "smoke", "online"):
        before = _tree(results)
        status = main(["eval", "--config", str(config), "--workers", "1"])
        err = capsys.readouterr().err
        assert _tree(results) == before
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert f"{results / 'smoke'}: in use by `aif-sumo online` (pid {os.getpid()} on " in err
    assert not (results / "smoke").exists()  # the holder made the folder, and left it empty


def test_status_reads_a_locked_run_and_names_its_holder(tmp_path, capsys):
    results = tmp_path / "results"
    config = smoke_config_file(tmp_path, results)
    with lock.held(results / "smoke", "baselines"):
        assert main(["status", "--config", str(config)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{results / 'smoke'}: in use by `aif-sumo baselines`")
    assert "demos: 1 of 1 tasks to run" in out


def _hold_and_die(run_dir):
    with lock.held(run_dir, "eval"):
        os._exit(0)  # killed, say: no clean-up runs, the lock file stays


def test_a_lock_whose_process_is_gone_is_taken_over_and_says_so(tmp_path):
    child = multiprocessing.get_context("spawn").Process(target=_hold_and_die, args=(tmp_path,))
    child.start()
    child.join()
    left = json.loads((tmp_path / lock.NAME).read_text())
    assert left["pid"] == child.pid and left["stage"] == "eval"
    with lock.held(tmp_path, "report") as gone:
        assert gone == lock.Holder(**left)
        assert lock.holder(tmp_path).stage == "report"
    assert not (tmp_path / lock.NAME).exists()  # released: nothing left behind
    with lock.held(tmp_path, "report") as gone:
        assert gone is None


def test_two_runs_are_locked_apart_and_one_run_once(tmp_path):
    with lock.held(tmp_path / "a", "eval"), lock.held(tmp_path / "b", "eval"):
        with pytest.raises(InputError, match=r"/a: in use by `aif-sumo eval`"):
            with lock.held(tmp_path / "a", "report"):
                pass
