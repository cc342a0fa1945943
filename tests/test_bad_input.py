"""The README's bad-input table, one test per row: one line on stderr naming the file, key or
value and what was expected, exit status 2, and no output left behind."""

import re
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aif_sumo import store
from aif_sumo.cli import main

from .conftest import ROOT, SCENARIOS

ROUTES = "single_left/single_left.rou.xml"
# the line of single_left's <param key="aif.start.gap_m"> (the edits below keep it there)
GAP_LINE = next(
    i
    for i, line in enumerate((SCENARIOS / ROUTES).read_text().splitlines(), 1)
    if 'key="aif.start.gap_m"' in line
)


def _scenarios(tmp_path, edit=None):
    """A copy of the bundled scenarios, with `edit(text) -> text` applied to single_left's
    route file."""
    out = tmp_path / "scenarios"
    shutil.copytree(SCENARIOS, out)
    if edit:
        path = out / ROUTES
        path.write_text(edit(path.read_text()))
    return out


def _config(tmp_path, extra="", scenarios=SCENARIOS):
    path = tmp_path / "c.toml"
    path.write_text(
        f"[run]\nname = 'bad'\nresults_dir = '{tmp_path / 'results'}'\n"
        f"scenarios_dir = '{scenarios}'\n{extra}"
    )
    return path


def _after_limit(params: str):
    """An edit of single_left's routes: `params` on the learner, after its time limit."""
    limit = '<param key="aif.time_limit_s" value="40"/>'
    return lambda text: text.replace(limit, limit + params)


def _no_role(role):
    return lambda text: text.replace(f'<param key="aif.role" value="{role}"/>', "")


def _route_edges(text):
    return text.replace('<route id="ahead" edges="road"/>', '<route id="ahead" edges="road ramp"/>')


def _disconnected(text):
    return text.replace('<route id="ahead" edges="road"/>', '<route id="ahead" edges="road road"/>')


def _lane(text):
    ego = 'id="ego" type="learner" route="ahead" depart="0" departLane='
    return text.replace(ego + '"0"', ego + '"5"')


def _far_start(text):
    return text.replace(
        'key="aif.start.gap_m" value="20 40"', 'key="aif.start.gap_m" value="20 4000"'
    )


def _gap(value):
    return lambda text: text.replace(
        'key="aif.start.gap_m" value="20 40"', f'key="aif.start.gap_m" value="{value}"'
    )


def _margin(attr, value):
    learner = '<vType id="learner" '
    return lambda text: text.replace(learner, f'{learner}{attr}="{value}" ')


def _results_in_a_file(tmp_path):
    (tmp_path / "results").write_text("not a folder")


def _truncate(text):
    return text[: len(text) // 2]


def _write_demos(tmp_path, table):
    path = tmp_path / "results" / "bad" / "demos" / "demos.parquet"
    path.parent.mkdir(parents=True)
    pq.write_table(table, path)
    return path


def _truncated_demos(tmp_path):
    path = _write_demos(tmp_path, pa.table({"scenario": ["single_left"] * 100}))
    path.write_bytes(path.read_bytes()[:-20])


def _foreign_demos(tmp_path):
    _write_demos(tmp_path, pa.table({"x": [1, 2, 3]}))


def _old_model(tmp_path):
    path = tmp_path / "results" / "bad" / "offline" / "model_single_left.npz"
    store.write_model(path, "situation_model", 0, {})


# (stage, scenario edit, config lines, files made beforehand, what stderr must say)
ROWS = {
    "malformed scenario XML": (
        "demos",
        _truncate,
        "",
        None,
        rf"{ROUTES}:\d+:\d+: malformed XML",
    ),
    "no learner": (
        "demos",
        _no_role("learner"),
        "",
        None,
        r"expected one vehicle with role 'learner'",
    ),
    "no object": (
        "demos",
        _no_role("object"),
        "",
        None,
        r"expected at least one vehicle with role 'object'",
    ),
    "unknown scenario": (
        "demos",
        None,
        "[demos]\nscenarios = ['single_lefty']\n",
        None,
        r"no scenario 'single_lefty'",
    ),
    "route not in the network": (
        "demos",
        _route_edges,
        "",
        None,
        r"route 'ahead' uses edge 'ramp', which .*two_lane.net.xml does not have",
    ),
    "route edges that do not connect": (
        "demos",
        _disconnected,
        "",
        None,
        r"route 'ahead' goes from edge 'road' to 'road', which are not connected in .*two_lane",
    ),
    "lane not in the network": (
        "demos",
        _lane,
        "",
        None,
        r"vehicle 'ego' departLane=5, but edge 'road' of .*two_lane.net.xml has 2 lanes",
    ),
    "start beyond the route's end": (
        "demos",
        _far_start,
        "",
        None,
        r"start ranges place vehicles up to 4030 m along the learner's route, which is \d+ m",
    ),
    "malformed start range": (
        "demos",
        _gap("ten 20"),
        "",
        None,
        rf"{ROUTES}:{GAP_LINE}: vehicle 'obj0' aif.start.gap_m = 'ten 20': expected \"LO HI\"",
    ),
    "start range with lo > hi": (
        "demos",
        _gap("40 20"),
        "",
        None,
        rf"{ROUTES}:{GAP_LINE}: vehicle 'obj0' aif.start.gap_m = '40 20': expected \"LO HI\", "
        r"two numbers with 0 <= LO <= HI",
    ),
    "negative minGapLat on the learner's vType": (
        "demos",
        _margin("minGapLat", "-1"),
        "",
        None,
        rf"{ROUTES}:\d+: vType 'learner' minGapLat='-1': expected a number >= 0",
    ),
    "non-numeric minGap on the learner's vType": (
        "demos",
        _margin("minGap", "wide"),
        "",
        None,
        rf"{ROUTES}:\d+: vType 'learner' minGap='wide': expected a number >= 0",
    ),
    "no training runs": (
        "demos",
        None,
        "training_seeds = 0\n",
        None,
        r"\[run\] training_seeds = 0: expected a value in \[1, 100\]",
    ),
    "unwritable results folder": (
        "demos",
        None,
        "",
        _results_in_a_file,
        r"results/bad: cannot write results there .* not a folder",
    ),
    "unknown config key": (
        "demos",
        None,
        "[online]\nparticle = 10\n",
        None,
        r"unknown key \[online\] particle",
    ),
    "wrong type": (
        "demos",
        None,
        "[online]\nparticles = 'many'\n",
        None,
        r"\[online\] particles = 'many': expected int",
    ),
    "negative particle count": (
        "demos",
        None,
        "[online]\nparticles = -5\n",
        None,
        r"\[online\] particles = -5: expected a value in \[1, ",
    ),
    "rho outside [0, 1]": (
        "demos",
        None,
        "[online]\nrho = 1.5\n",
        None,
        r"\[online\] rho = 1.5: expected a value in \[0.0, 1.0\]",
    ),
    "zero episodes": (
        "demos",
        None,
        "[eval]\nepisodes = 0\n",
        None,
        r"\[eval\] episodes = 0: expected a value",
    ),
    "unknown method to evaluate": (
        "eval",
        None,
        "[eval]\nmethods = ['hold']\n",
        None,
        r"\[eval\] methods = 'hold': expected one of afp, afp_no_preference, afp_no_looking, "
        r"qlearning, irl, self_learning, qlearning_masked, bc",
    ),
    "a baseline the baselines stage does not train": (
        "baselines",
        None,
        "[baselines]\nmethods = ['afp']\n",
        None,
        r"\[baselines\] methods = 'afp': expected one of qlearning, irl, self_learning, "
        r"qlearning_masked, bc",
    ),
    "missing input": (
        "offline",
        None,
        "",
        None,
        r"demos.parquet: not found; run `aif-sumo demos` first",
    ),
    "truncated Parquet": (
        "offline",
        None,
        "",
        _truncated_demos,
        r"demos.parquet: not a readable Parquet file .*; rerun `aif-sumo demos`",
    ),
    "foreign Parquet": (
        "offline",
        None,
        "",
        _foreign_demos,
        r"demos.parquet: missing columns .*rerun `aif-sumo demos`",
    ),
    "a world's sensor of one value": (
        "demos",
        _after_limit('<param key="aif.sensor.R_m2" value="0.09"/>'),
        "",
        None,
        rf"{ROUTES}:\d+: vehicle 'ego' aif.sensor.R_m2 = '0.09': expected \"VAR_S VAR_D\"",
    ),
    "a share of lost steps of 1": (
        "demos",
        _after_limit(
            '<param key="aif.sensor.R_m2" value="0.09 0.09"/>'
            '<param key="aif.sensor.drop" value="1"/>'
        ),
        "",
        None,
        rf"{ROUTES}:\d+: vehicle 'ego' aif.sensor.drop = 1: expected a share of steps",
    ),
    "a lane change without its lane": (
        "demos",
        lambda text: text.replace(
            '<param key="aif.start.gap_m" value="20 40"/>',
            '<param key="aif.start.gap_m" value="20 40"/><param key="aif.lane_change.time_s" '
            'value="1 2"/>',
        ),
        "",
        None,
        r"vehicle 'obj0' has aif.lane_change.time_s: expected <param key=\"aif.lane_change.lane\"",
    ),
    "a training stage of a run that plays another's models": (
        "online",
        None,
        f"models_of = '{ROOT / 'pipelines' / 'smoke.toml'}'\n",
        None,
        r"c.toml: \[run\] models_of = .*smoke.toml': this run plays those models; run "
        r"`aif-sumo online` with that config",
    ),
    "a trained table beside models_of": (
        "eval",
        None,
        f"models_of = '{ROOT / 'pipelines' / 'smoke.toml'}'\n[online]\nrho = 0.5\n",
        None,
        r"c.toml: \[online\] is set, but \[run\] models_of = .* plays that run's models",
    ),
    "a frozen AFP's setting beside models_of": (
        "eval",
        None,
        f"models_of = '{ROOT / 'pipelines' / 'smoke.toml'}'\n[eval]\nafp_expert_weight = 1.0\n",
        None,
        r"c.toml: \[eval\] afp_expert_weight is set, but \[run\] models_of = .* plays that run's",
    ),
    "a continue_from file that does not exist": (
        "online",
        None,
        "continue_from = 'nowhere.toml'\n",
        None,
        r"c.toml: \[run\] continue_from = 'nowhere.toml': no such config file",
    ),
    "a learner that cannot learn on from a trained model": (
        "baselines",
        None,
        f"continue_from = '{ROOT / 'pipelines' / 'smoke.toml'}'\n[baselines]\nmethods = ['irl']\n",
        None,
        r"c.toml: \[baselines\] methods = 'irl', which cannot learn on from a trained model",
    ),
    "an adaptation without a run to learn on from": (
        "adapt",
        None,
        "[adapt]\nfamilies = ['single_right']\n",
        None,
        r"c.toml: \[adapt\] families is set but \[run\] continue_from is not",
    ),
    "a learner that cannot adapt in the training loop": (
        "adapt",
        None,
        f"continue_from = '{ROOT / 'pipelines' / 'smoke.toml'}'\n[adapt]\n"
        "families = ['single_right']\nmethods = ['irl']\n",
        None,
        r"c.toml: \[adapt\] methods = 'irl', which does not learn on in the training loop",
    ),
    "adaptation checkpoints that do not rise from 0": (
        "adapt",
        None,
        "[adapt]\ncheckpoints = [5, 10]\n",
        None,
        r"c.toml: \[adapt\] checkpoints = \[5, 10\]: expected episode counts rising from 0",
    ),
    "lost steps at eval without the noise beside them": (
        "eval",
        None,
        "[eval]\nsensor_drop = 0.1\n",
        None,
        r"c.toml: \[eval\] sensor_drop needs \[eval\] sensor_R_m2 beside it",
    ),
    "an aif.pass that is neither yes nor no": (
        "demos",
        lambda text: text.replace(
            '<param key="aif.start.gap_m" value="20 40"/>',
            '<param key="aif.start.gap_m" value="20 40"/><param key="aif.pass" value="maybe"/>',
        ),
        "",
        None,
        r"vehicle 'obj0' aif.pass = 'maybe': expected \"yes\" or \"no\"",
    ),
    "model of another schema version": (
        "online",
        None,
        "",
        _old_model,
        r"model_single_left.npz: situation_model schema version 0, expected 3; "
        r"rerun `aif-sumo offline`",
    ),
}


def _files(root):
    return sorted(p.relative_to(root) for p in root.rglob("*")) if root.is_dir() else []


@pytest.mark.parametrize("row", ROWS, ids=list(ROWS))
def test_bad_input_is_one_line_exit_2_and_no_output(row, tmp_path, capsys):
    stage, edit, extra, before, message = ROWS[row]
    scenarios = _scenarios(tmp_path, edit) if edit else SCENARIOS
    config = _config(tmp_path, extra, scenarios)
    if before:
        before(tmp_path)
    existing = _files(tmp_path / "results")
    status = main([stage, "--config", str(config), "--workers", "1"])
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("aif-sumo: error: ") and "Traceback" not in err
    assert re.search(message, err), err
    assert _files(tmp_path / "results") == existing  # nothing half-written


def test_a_results_folder_that_cannot_be_made_is_one_line_exit_2(tmp_path, capsys):
    # os.access says /proc is writable for root, yet no folder can be made in it
    config = tmp_path / "c.toml"
    config.write_text('[run]\nresults_dir = "/proc/forbidden"\n')
    status = main(["report", "--config", str(config), "--workers", "1"])
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("aif-sumo: error: ") and "Traceback" not in err
    assert re.search(r"/proc/forbidden\S*: cannot write results there", err), err
    assert not Path("/proc/forbidden").exists()


def test_the_writable_check_leaves_nothing_behind(tmp_path):
    store.check_writable(tmp_path / "results" / "run")
    assert _files(tmp_path) == []
