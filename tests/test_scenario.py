import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from aif_sumo.config import FAMILIES
from aif_sumo.errors import InputError
from aif_sumo.scenario import bundled, find_scenario, load_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import sumo_binary

from .conftest import DATA, HELD_OUT, ROOT, SCENARIOS

SHIPPED = sorted(
    [*SCENARIOS.glob("*/*.sumocfg"), *DATA.glob("*/*.sumocfg"), *HELD_OUT.glob("*/*.sumocfg")]
)


@pytest.mark.parametrize("sumocfg", SHIPPED, ids=lambda p: p.stem)
def test_shipped_xml_validates_against_sumo_schemas(sumocfg):
    # --xml-validation always covers the config, its net and its route files.
    run = subprocess.run(
        [
            sumo_binary(),
            "-c",
            str(sumocfg),
            "--xml-validation",
            "always",
            "--xml-validation.net",
            "always",
            "--end",
            "1",
            "--no-step-log",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert "Error" not in run.stderr and "Warning" not in run.stderr, run.stderr


def test_every_family_is_bundled():
    assert sorted(p.stem for p in SCENARIOS.glob("*/*.sumocfg")) == sorted(FAMILIES)


def test_the_paper_families_sit_beside_the_held_out_suite():
    assert bundled() == SCENARIOS == HELD_OUT.parent / "paper"


def test_the_wheel_lists_every_package_of_the_source_tree():
    # the scenarios' mapped package rules out setuptools' find, so a new subpackage must be
    # added to pyproject.toml by hand; this is where forgetting it shows
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    inits = ROOT.glob("aif_sumo/**/__init__.py")
    found = [".".join(p.parent.relative_to(ROOT).parts) for p in inits]
    mapped = {
        "aif_sumo.scenarios": "sumo_scenarios/paper",
        "aif_sumo.scenarios_oncoming": "sumo_scenarios/oncoming",
    }
    assert sorted(setup["packages"]) == sorted([*found, *mapped])
    assert setup["package-dir"] == mapped


NETWORKS = [SCENARIOS / "networks", HELD_OUT / "networks"]


@pytest.mark.parametrize(
    "netccfg",
    sorted(n for folder in NETWORKS for n in folder.glob("*.netccfg")),
    ids=lambda p: f"{p.parent.parent.name}/{p.stem}",
)
def test_networks_are_what_netconvert_builds_from_the_plain_files(netccfg, tmp_path):
    for f in netccfg.parent.glob(f"{netccfg.stem}.*"):
        if f.suffix != ".xml" or not f.name.endswith(".net.xml"):
            shutil.copy(f, tmp_path)
    run = subprocess.run(
        [str(Path(sumo_binary()).with_name("netconvert")), "-c", netccfg.name],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    built = (tmp_path / f"{netccfg.stem}.net.xml").read_text()
    shipped = (netccfg.parent / f"{netccfg.stem}.net.xml").read_text()
    # The header comment carries the build date; the network itself must match.
    assert built.split("-->", 1)[1] == shipped.split("-->", 1)[1]


@pytest.mark.parametrize("family", FAMILIES)
def test_families_declare_roles_and_parameters(family):
    scenario = find_scenario(SCENARIOS, family)
    assert scenario.learner.id == "ego"
    assert len(scenario.objects) == (1 if family.startswith("single") else 2)
    assert scenario.expert_type == "expert"
    assert scenario.success_margin_m > 0 and scenario.time_limit_s > 0
    assert scenario.step_length_s == pytest.approx(0.2)


def test_both_side_families_draw_the_drift_side_per_seed():
    scenario = find_scenario(SCENARIOS, "single_both")
    sides = {
        scenario.sample_start(episode_rng(0, scenario.name, s))[1].lat_alignment
        for s in episode_seeds("train", 40)
    }
    assert sides == {"left", "right"}


def test_train_and_test_seeds_never_overlap():
    train, test = episode_seeds("train", 10_000), episode_seeds("test", 10_000)
    assert not set(train) & set(test)
    assert len(set(train)) == len(train)


def test_start_state_is_a_function_of_the_seed():
    scenario = find_scenario(SCENARIOS, "multi_left")
    draw = lambda run, seed: scenario.sample_start(episode_rng(run, scenario.name, seed))  # noqa: E731
    assert draw(1, 4) == draw(1, 4)
    assert draw(1, 4) != draw(1, 6)
    assert draw(1, 4) != draw(2, 4)
    ego, obj0, obj1 = draw(1, 4)
    assert 10 <= ego.pos_m <= 30 and 20 <= obj0.pos_m - ego.pos_m <= 40
    assert 15 <= obj1.pos_m - obj0.pos_m <= 30 and 5 <= obj1.speed_mps <= 8


# --- bad scenarios: one line naming the file (and line) -------------------------------------


def _copy_scenario(tmp_path, family="single_left"):
    src = SCENARIOS / family
    dst = tmp_path / family
    shutil.copytree(src, dst)
    shutil.copytree(SCENARIOS / "networks", tmp_path / "networks")
    return dst / f"{family}.sumocfg", dst / f"{family}.rou.xml"


def test_malformed_route_xml_names_file_and_line(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    lines = rou.read_text().splitlines()
    line = next(i for i, text in enumerate(lines) if "<route " in text)
    lines[line] = lines[line].replace("/>", " </>")
    rou.write_text("\n".join(lines))
    with pytest.raises(InputError, match=rf"{rou}:{line + 1}:\d+: malformed XML"):
        load_scenario(cfg)


@pytest.mark.parametrize("role", ["learner", "object", "expert"])
def test_missing_role_is_named(tmp_path, role):
    cfg, rou = _copy_scenario(tmp_path)
    rou.write_text(rou.read_text().replace(f'<param key="aif.role" value="{role}"/>', ""))
    with pytest.raises(InputError, match=rf"{rou}: expected .*{role}"):
        load_scenario(cfg)


def test_missing_route_file_is_named(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    rou.unlink()
    with pytest.raises(InputError, match=rf"{cfg}: <route-files> names .*does not exist"):
        load_scenario(cfg)


def _line_of(path, text):
    """The 1-based number of the first line of `path` containing `text`."""
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def _set_param(rou, key, old, new):
    text = rou.read_text()
    rou.write_text(text.replace(f'key="{key}" value="{old}"', f'key="{key}" value="{new}"'))


@pytest.mark.parametrize(
    "key, old, bad",
    [
        ("aif.start.gap_m", "20 40", "ten 20"),
        ("aif.start.gap_m", "20 40", "40 20"),  # lo > hi
        ("aif.start.gap_m", "20 40", "-5 20"),
        ("aif.start.gap_m", "20 40", "20"),
        ("aif.start.pos_m", "10 30", "10 20 30"),
        ("aif.start.speed_mps", "10 13", "fast"),
    ],
)
def test_a_malformed_start_range_names_its_route_file_line(tmp_path, key, old, bad):
    cfg, rou = _copy_scenario(tmp_path)
    _set_param(rou, key, old, bad)
    line = _line_of(rou, f'value="{bad}"')
    where, value = re.escape(f"{rou}:{line}"), re.escape(repr(bad))
    message = rf'^{where}: vehicle \S+ {key} = {value}: expected "LO HI"'
    with pytest.raises(InputError, match=message):
        load_scenario(cfg)


def test_a_missing_start_range_names_the_vehicle_line(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    rou.write_text(rou.read_text().replace('<param key="aif.start.gap_m" value="20 40"/>', ""))
    line = _line_of(rou, '<vehicle id="obj0"')
    with pytest.raises(
        InputError, match=rf"^{rou}:{line}: vehicle 'obj0' needs <param key=\"aif.start.gap_m\""
    ):
        load_scenario(cfg)


def test_a_start_range_on_the_vtype_is_named_there(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    text = rou.read_text().replace('<param key="aif.start.gap_m" value="20 40"/>', "")
    role = '<param key="aif.role" value="object"/>'
    rou.write_text(text.replace(role, role + '\n<param key="aif.start.gap_m" value="9 1"/>'))
    line = _line_of(rou, 'value="9 1"')
    with pytest.raises(InputError, match=rf"^{rou}:{line}: vehicle 'obj0' aif.start.gap_m = '9 1'"):
        load_scenario(cfg)


@pytest.mark.parametrize(
    "key, old, bad, expected",
    [
        ("aif.success_margin_m", "10", "ten", ">= 0"),
        ("aif.success_margin_m", "10", "-1", ">= 0"),
        ("aif.time_limit_s", "40", "0", "> 0"),
        ("aif.time_limit_s", "40", "", "> 0"),
    ],
)
def test_a_bad_learner_number_names_its_route_file_line(tmp_path, key, old, bad, expected):
    cfg, rou = _copy_scenario(tmp_path)
    _set_param(rou, key, old, bad)
    line = _line_of(rou, f'key="{key}"')
    message = rf"^{rou}:{line}: vehicle 'ego' {key} = {bad!r}: expected a number {expected}$"
    with pytest.raises(InputError, match=message):
        load_scenario(cfg)


def test_a_missing_learner_number_names_the_vehicle_line(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    rou.write_text(rou.read_text().replace('<param key="aif.time_limit_s" value="40"/>', ""))
    line = _line_of(rou, '<vehicle id="ego"')
    with pytest.raises(
        InputError, match=rf"^{rou}:{line}: vehicle 'ego' needs <param key=\"aif.time_limit_s\">"
    ):
        load_scenario(cfg)


def test_where_a_vehicle_and_its_params_are_written_is_kept(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    scenario = load_scenario(cfg)
    ego = scenario.learner
    vehicle, role = '<vehicle id="ego"', '<param key="aif.role" value="learner"/>'
    assert ego.source == f"{rou}:{_line_of(rou, vehicle)}"
    assert ego.where("aif.start.pos_m") == f"{rou}:{_line_of(rou, 'aif.start.pos_m')}"
    assert ego.where("aif.role") == f"{rou}:{_line_of(rou, role)}"  # on its vType
    assert ego.where("aif.nothing") == ego.source


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(InputError, match="no scenario 'single_middle'.*single_left"):
        find_scenario(SCENARIOS, "single_middle")
