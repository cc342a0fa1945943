"""The committed performance figures describe today's code."""

import json

import pytest

from bench import digest

from .conftest import ROOT


def test_the_committed_benchmark_timed_todays_code():
    timed = json.loads((ROOT / "results" / "bench.json").read_text()).get("code")
    assert timed == digest.package_digest(), (
        "results/bench.json was timed on other code: run `make bench` (and `make docs`)"
    )


def test_the_code_digest_reads_behaviour_not_layout(tmp_path, monkeypatch):
    package = tmp_path / "aif_sumo"
    package.mkdir()
    (package / "m.py").write_text('"""Doc."""\nx = 1  # one\n')
    monkeypatch.setattr(digest, "PACKAGE", package)
    before = digest.package_digest()
    (package / "m.py").write_text('"""Another doc."""\n\nx = (1)\n')
    assert digest.package_digest() == before
    (package / "m.py").write_text('"""Doc."""\nx = 2\n')
    assert digest.package_digest() != before


@pytest.mark.slow
def test_the_deep_rl_updates_are_timed_on_the_committed_models():
    pytest.importorskip("stable_baselines3", reason="the optional extra aif_sumo[rl] is needed")
    from bench import gradients

    out = gradients.floor(workers=2)
    for method in ("dqn", "ppo"):
        assert out[method]["updates"] > 0
        assert all(ms > 0 for ms in out[method]["update_ms"].values())
    assert out["floor_s"] == out["dqn"]["floor_s"] + out["ppo"]["floor_s"] > 0
