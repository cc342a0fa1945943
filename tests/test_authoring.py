"""`aif-sumo scenario new` on a network the test builds with netconvert: a short straight,
a junction and a curved edge, then a lane that ends."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from aif_sumo import expert
from aif_sumo.agents.afp.agent import AFPAgent
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.cli import main
from aif_sumo.config import Config
from aif_sumo.rollout import OUTCOMES, run_episode
from aif_sumo.scenario import load_scenario
from aif_sumo.seeds import episode_rng
from aif_sumo.sim import Simulation
from aif_sumo.sim.adapter import sumo_binary

from .conftest import DATA, ROOT, SCENARIOS


@pytest.fixture(scope="module")
def net(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("curvy") / "curvy.net.xml"
    netconvert = Path(sumo_binary()).with_name("netconvert")
    subprocess.run(
        [
            str(netconvert),
            "--node-files",
            str(DATA / "curvy" / "curvy.nod.xml"),
            "--edge-files",
            str(DATA / "curvy" / "curvy.edg.xml"),
            "--no-turnarounds",
            "--output-file",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    return out


def _new(net, out, route="straight,bend", objects=1, side="left") -> int:
    return main(
        [
            "scenario",
            "new",
            "--net",
            str(net),
            "--route",
            route,
            "--objects",
            str(objects),
            "--side",
            side,
            "--out",
            str(out),
        ]
    )


def _s_rises_smoothly(episode, vid, dt_s):
    """Through the junction and along the bend, s never steps back or jumps."""
    s = np.array([states[vid].s for _, states in episode.steps if vid in states])
    steps = np.diff(s)
    assert steps.min() >= 0 and steps.max() <= 16 * dt_s + 0.5  # at most 16 m/s


@pytest.mark.parametrize("objects", [1, 2])
def test_the_expert_overtakes_through_the_junction_and_the_bend(net, tmp_path, objects):
    out = tmp_path / "scenarios" / "curvy_left"
    assert _new(net, out, objects=objects) == 0
    scenario = load_scenario(out / "curvy_left.sumocfg")
    assert len(scenario.objects) == objects
    with Simulation(scenario) as sim:
        for seed in range(3):
            episode = expert.demonstrate(sim, episode_rng(0, scenario.name, seed))
            assert episode.outcome == "overtake", episode.error
            me = episode.steps[-1][1]["ego"]
            assert me.s > 80 + 5  # the overtake ends on the bend, past the junction
            _s_rises_smoothly(episode, "ego", scenario.step_length_s)


@pytest.mark.parametrize("side", ["left", "right", "both"])
def test_a_trained_agent_completes_episodes_there(net, tmp_path, side):
    out = tmp_path / f"curvy_{side}"
    assert _new(net, out, side=side) == 0
    scenario = load_scenario(out / f"curvy_{side}.sumocfg")
    model = AFPModel.load(ROOT / "results" / "paper" / "online" / "seed-0" / "afp_single.npz")
    agent = AFPAgent(model, AFPParams.from_config(Config(), 1), frozen=True)
    with Simulation(scenario) as sim:
        for seed in range(3):
            rng = episode_rng(0, scenario.name, seed)
            agent.begin("ego", ["obj0"], rng)
            episode = run_episode(sim, scenario.sample_start(rng), driver=agent.act)
            assert episode.outcome in OUTCOMES and episode.outcome != "error", episode.error
            _s_rises_smoothly(episode, "obj0", scenario.step_length_s)


@pytest.mark.parametrize(
    "route, side, message",
    [
        (
            "bend,narrow",
            "left",
            "edge 'narrow' has 2 lanes, fewer than the 3 the route starts with",
        ),
        ("bend,straight", "left", "edge 'bend' does not lead to 'straight'"),
        ("straight,ramp", "left", "no edge 'ramp'"),
        ("straight,bend", "sideways", "--side sideways: expected one of left, right, both"),
    ],
)
def test_what_cannot_work_is_refused_and_nothing_is_written(
    net, tmp_path, capsys, route, side, message
):
    out = tmp_path / "bad"
    assert _new(net, out, route=route, side=side) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_two_lane_road_cannot_be_passed_on_either_side(tmp_path, capsys):
    two_lane = SCENARIOS / "networks" / "two_lane.net.xml"
    assert _new(two_lane, tmp_path / "bad", route="road", side="both") == 2
    assert "has 2 lanes; passing on both needs 3" in capsys.readouterr().err


def test_the_written_files_validate_against_sumos_schemas(net, tmp_path):
    out = tmp_path / "curvy_left"
    assert _new(net, out) == 0
    sumo = sumo_binary()
    cmd = [sumo, "-c", str(out / "curvy_left.sumocfg"), "--end", "1", "--xml-validation", "always"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


ONCOMING_NETS = ROOT / "sumo_scenarios" / "oncoming" / "networks"


@pytest.mark.parametrize("objects", [1, 2])
def test_a_two_way_route_gets_its_oncoming_flow_on_the_opposite_edges(tmp_path, objects):
    out = tmp_path / "mine"
    assert _new(ONCOMING_NETS / "winding.net.xml", out, "road", objects, "opposite") == 0
    scenario = load_scenario(out / "mine.sumocfg")
    assert len(scenario.objects) == objects and scenario.oncoming
    assert scenario.route_edges["back"] == ("-road",)
    with Simulation(scenario) as sim:
        episode = run_episode(sim, scenario.sample_start(episode_rng(0, 0, 0)))
    assert episode.outcome in OUTCOMES and episode.outcome != "error"


def test_a_route_without_an_opposite_lane_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "a.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="500" y="0"/></nodes>'
    )
    (tmp_path / "a.edg.xml").write_text(
        '<edges><edge id="road" from="a" to="b" numLanes="1" speed="20"/></edges>'
    )
    net = tmp_path / "one_way.net.xml"
    netconvert = Path(sumo_binary()).with_name("netconvert")
    subprocess.run(
        [
            str(netconvert),
            "-n",
            str(tmp_path / "a.nod.xml"),
            "-e",
            str(tmp_path / "a.edg.xml"),
            "-o",
            str(net),
        ],
        check=True,
        capture_output=True,
    )
    assert _new(net, tmp_path / "bad", "road", 1, "opposite") == 2
    err = capsys.readouterr().err
    assert "edge 'road' has no opposite lane" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "bad").exists()
    assert (
        _new(SCENARIOS / "networks" / "two_lane.net.xml", tmp_path / "bad", "road", 1, "opposite")
        == 2
    )
    assert "passing through the opposite lane needs one lane each way" in capsys.readouterr().err
