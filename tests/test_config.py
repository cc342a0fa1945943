import pytest

from aif_sumo.config import load_config
from aif_sumo.errors import InputError

from .conftest import ROOT


@pytest.mark.parametrize("name", ["smoke", "paper"])
def test_bundled_configs_load(name):
    config = load_config(ROOT / "pipelines" / f"{name}.toml")
    assert config.run.name == name
    assert set(config.demos.scenarios) <= {"single_left", "multi_left"}


@pytest.mark.parametrize(
    "text, message",
    [
        ("[demos]\nper_scenaro = 3\n", r"unknown key \[demos\] per_scenaro \(expected one of: "),
        ("[demo]\n", r"unknown table \[demo\]"),
        ("[demos]\nper_scenario = 0\n", r"\[demos\] per_scenario = 0: expected a value in \[1, "),
        ("[demos]\nper_scenario = 'five'\n", r"\[demos\] per_scenario = 'five': expected int"),
        ("[demos]\nper_scenario = 2.5\n", r"\[demos\] per_scenario = 2.5: expected int"),
        ("[demos]\nscenarios = []\n", r"scenarios = \[\]: expected at least one value"),
        ("[sensor]\nR_m2 = [0.1]\n", r"\[sensor\] R_m2 = \[0.1\]: expected 2 values"),
        ("[sensor]\nR_m2 = [-0.1, 0.1]\n", r"R_m2 = -0.1: expected a value in \[0.0, 100.0\]"),
        ("[run]\nseed = true\n", r"\[run\] seed = True: expected int"),
        ("[run\n", r"not valid TOML"),
    ],
)
def test_bad_config_is_one_line_naming_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as e:
        load_config(path)
    assert str(e.value).startswith(str(path))
    assert "\n" not in str(e.value)


def test_defaults_fill_missing_tables(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text("[run]\nname = 'tiny'\n")
    config = load_config(path)
    assert config.demos.per_scenario == 5
    assert config.run_dir.as_posix() == "results/tiny"


def test_integer_is_accepted_where_a_float_is_expected(tmp_path):
    path = tmp_path / "int.toml"
    path.write_text("[sensor]\nR_m2 = [1, 0]\n")
    assert load_config(path).sensor.R_m2 == (1.0, 0.0)


def test_online_defaults_are_the_agents_defaults():
    # [online] maps onto AFPParams field by field; their defaults must not drift apart
    import dataclasses

    from aif_sumo.agents.afp import AFPParams
    from aif_sumo.config import OnlineConfig

    agent, config = AFPParams(), OnlineConfig()
    shared = {f.name for f in dataclasses.fields(AFPParams)} & {
        f.name for f in dataclasses.fields(OnlineConfig)
    }
    assert len(shared) >= 10
    for name in shared - {"novel_radius"}:
        assert getattr(config, name) == getattr(agent, name), name
    assert config.novel_radius[0] == agent.novel_radius  # one radius per object count
