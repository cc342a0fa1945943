import shutil
import subprocess
from pathlib import Path

import pytest

from aif_sumo.config import FAMILIES
from aif_sumo.errors import InputError
from aif_sumo.scenario import find_scenario, load_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sim import sumo_binary

from .conftest import DATA, SCENARIOS

SHIPPED = sorted(SCENARIOS.glob("*/*.sumocfg")) + sorted(DATA.glob("*/*.sumocfg"))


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


@pytest.mark.parametrize(
    "netccfg", sorted((SCENARIOS / "networks").glob("*.netccfg")), ids=lambda p: p.stem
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


def test_missing_start_range_is_named(tmp_path):
    cfg, rou = _copy_scenario(tmp_path)
    rou.write_text(
        rou.read_text().replace(
            'key="aif.start.gap_m" value="20 40"', 'key="aif.start.gap_m" value="twenty"'
        )
    )
    with pytest.raises(InputError, match=r"vehicle 'obj0' needs <param key=\"aif.start.gap_m\""):
        load_scenario(cfg)


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(InputError, match="no scenario 'single_middle'.*single_left"):
        find_scenario(SCENARIOS, "single_middle")
