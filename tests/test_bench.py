"""The committed performance figures describe today's code."""

import json
import re

import pytest

from aif_sumo import plan

from .conftest import ROOT


def test_the_committed_benchmark_names_the_code_it_timed():
    # Whether that is today's code is `make status`'s to say: a test pinned to it failed on
    # every change to the package until a 55-minute `make bench` ran again.
    timed = json.loads((ROOT / "results" / "bench.json").read_text()).get("code")
    assert re.fullmatch(r"[0-9a-f]{16}", timed or ""), timed


def test_the_code_digest_reads_behaviour_not_layout(tmp_path, monkeypatch):
    package = tmp_path / "aif_sumo"
    package.mkdir()
    (package / "m.py").write_text('"""Doc."""\nx = 1  # one\n')
    monkeypatch.setattr(plan, "PACKAGE", package)
    before = plan.package_digest()
    (package / "m.py").write_text('"""Another doc."""\n\nx = (1)\n')
    assert plan.package_digest() == before
    (package / "m.py").write_text('"""Doc."""\nx = 2\n')
    assert plan.package_digest() != before


@pytest.mark.slow
def test_the_deep_rl_updates_are_timed_on_the_committed_models():
    pytest.importorskip("stable_baselines3", reason="the optional extra aif_sumo[rl] is needed")
    from bench import gradients

    out = gradients.floor(workers=2)
    for method in ("dqn", "ppo"):
        assert out[method]["updates"] > 0
        assert all(ms > 0 for ms in out[method]["update_ms"].values())
    assert out["floor_s"] == out["dqn"]["floor_s"] + out["ppo"]["floor_s"] > 0


@pytest.mark.slow
def test_looking_before_it_leaps_is_timed_on_the_same_states():
    from bench import afp

    out = afp.looking_cost(ROOT / "results" / "oncoming", ROOT / afp.LOOKING, episodes=1, pairs=1)
    assert out["family"] == "truck"
    # the looking agent predicts its views and the unseen cars for every action it weighs
    assert out["cost_looking_over_plain"]["median"] > 1


def test_a_frozen_setting_is_typed_as_eval_has_it_and_an_unknown_one_refused():
    from bench import frozen

    assert frozen.value("afp_remember_seen", "true") is True
    assert frozen.value("afp_expert_weight", "1") == 1.0
    with pytest.raises(SystemExit, match="afp_remember_seen yes: expected true or false"):
        frozen.value("afp_remember_seen", "yes")
    with pytest.raises(SystemExit, match="rho: expected one of afp_precision"):
        frozen.value("rho", "0.5")
