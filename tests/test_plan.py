"""The plan: what each task reads is what it runs, and its key moves with it alone."""

import dataclasses
import sys
import types

import pytest

from aif_sumo import methods, plan
from aif_sumo.config import DEEP_RL, BaselinesConfig, Config, load_config
from aif_sumo.errors import InputError
from aif_sumo.executor import Executor

from .conftest import ROOT

SMOKE = load_config(ROOT / "pipelines" / "smoke.toml")


def _keys(config: Config, stage: str) -> dict[str, str]:
    return {t.name: t.key for t in plan.tasks(config, stage)}


def test_every_method_declares_the_code_of_the_agent_it_plays():
    from aif_sumo import expert

    for name, method in methods.METHODS.items():
        played = method.agent or expert.demonstrate  # SUMO's driver: the function it plays
        path = plan._path(played.__module__).relative_to(plan._ROOT)
        assert str(path) in plan.closure(*methods.get(name).code), name


def test_every_baselines_key_is_read_by_some_method():
    read = {k for m in methods.METHODS.values() for k in m.settings}
    keys = {f.name for f in dataclasses.fields(BaselinesConfig)} - {"methods", "per_method"}
    if not DEEP_RL:  # without the rl extra nobody reads DQN's and PPO's own keys
        keys -= {"rl_hidden", "rl_learning_rate"}
    assert read == keys, sorted(keys - read)


def test_the_closure_follows_imports_but_not_into_the_registry():
    online = plan.closure("aif_sumo.stages.online")
    assert "aif_sumo/agents/afp/particle_filter.py" in online  # through the agent's imports
    assert "aif_sumo/methods.py" in online
    baselines = plan.closure("aif_sumo.stages.baselines")
    assert "aif_sumo/agents/afp/agent.py" not in baselines  # methods.py imports it: not followed
    assert "aif_sumo/stages/baselines.py" in baselines


def test_the_config_module_counts_through_the_values_it_gives_not_its_bytes():
    # a key added to one table (its field in config.py) moves no task that does not read it
    for stage in (
        "aif_sumo.stages.online",
        "aif_sumo.stages.baselines",
        "aif_sumo.stages.evaluate",
        *(c for m in methods.METHODS.values() for c in m.code),
    ):
        assert "aif_sumo/config.py" not in plan.closure(stage), stage


def test_an_afp_key_moves_afps_tasks_alone():
    tuned = dataclasses.replace(SMOKE, online=dataclasses.replace(SMOKE.online, rho=0.6))
    before, after = _keys(SMOKE, "online"), _keys(tuned, "online")
    assert all(before[t] != after[t] for t in before)
    assert _keys(SMOKE, "baselines") == _keys(tuned, "baselines")
    moved = {t for t, k in _keys(SMOKE, "eval").items() if _keys(tuned, "eval")[t] != k}
    assert moved and {t.split("-")[0] for t in moved} == {"afp", "afp_no_preference"}


def test_one_baselines_key_moves_the_methods_that_read_it():
    own = dataclasses.replace(SMOKE.baselines, per_method=(("irl", (("irl_gamma", 0.5),)),))
    tuned = dataclasses.replace(SMOKE, baselines=own)
    moved = {t for t, k in _keys(SMOKE, "baselines").items() if _keys(tuned, "baselines")[t] != k}
    assert moved and {t.split("-")[0] for t in moved} == {"irl"}
    shared = dataclasses.replace(
        SMOKE, baselines=dataclasses.replace(SMOKE.baselines, sl_replays=2)
    )
    moved = {t for t, k in _keys(SMOKE, "baselines").items() if _keys(shared, "baselines")[t] != k}
    assert {t.split("-")[0] for t in moved} == {"self_learning"}


def test_more_episodes_change_no_eval_key_but_the_stages():
    more = dataclasses.replace(SMOKE, eval=dataclasses.replace(SMOKE.eval, episodes=9))
    assert _keys(SMOKE, "eval") == _keys(more, "eval")
    assert plan.stage_key(SMOKE, "eval") != plan.stage_key(more, "eval")


def test_a_protocol_key_moves_every_learner():
    longer = dataclasses.replace(SMOKE, protocol=dataclasses.replace(SMOKE.protocol, attempts=3))
    for stage in ("online", "baselines"):
        before, after = _keys(SMOKE, stage), _keys(longer, stage)
        assert all(before[t] != after[t] for t in before), stage


def test_a_ray_outside_the_tested_range_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", types.SimpleNamespace(__version__="2.30.0"))
    with pytest.raises(InputError, match=r"Ray 2\.30\.0 is not one this project is tested with"):
        Executor("ray").map(print, [(1,), (2,)])


AGENT = ROOT / "aif_sumo" / "agents" / "afp" / "agent.py"


def test_a_docstring_comment_or_layout_edit_moves_no_code_digest():
    source = AGENT.read_text()
    doc = source.split('"""')[1]
    edits = [
        source.replace(doc, doc + "\nA sentence added to the module's docstring.\n", 1),
        source.replace("\n", "  # a comment at the end of every line\n").replace(
            '"""  # a comment at the end of every line\n', '"""\n'
        ),
        "\n\n" + source.replace("    ", "        "),  # every block indented further
    ]
    assert all(plan.code_digest(e) == plan.code_digest(source) for e in edits)


@pytest.mark.parametrize("edit", [("+ 1", "+ 2"), ("== 0", "!= 0"), ("def ", "def _")])
def test_any_change_of_behaviour_moves_the_code_digest(edit):
    source = "def f(x):\n    '''Doc.'''\n    return (x + 1) if x == 0 else x\n"
    changed = source.replace(*edit)
    assert changed != source and plan.code_digest(changed) != plan.code_digest(source)
