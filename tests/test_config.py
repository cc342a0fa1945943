import dataclasses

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
        ("[online]\nline_stop = 'yes'\n", r"\[online\] line_stop = 'yes': expected bool"),
        ("[run\n", r"not valid TOML"),
        ("[baselines.qlerning]\nalpha = 0.5\n", r"unknown table \[baselines.qlerning\] \("),
        ("[baselines.irl]\nmethods = ['irl']\n", r"unknown key \[baselines.irl\] methods \("),
        ("[baselines.irl]\nalpha = 2\n", r"\[baselines.irl\] alpha = 2.0: expected a value in"),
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


def test_the_agents_settings_are_built_from_the_config(tmp_path):
    # one home for every default: the agents read theirs from the config, not a copy
    from aif_sumo.agents.afp.params import AFPParams
    from aif_sumo.agents.baselines.tabular import TabularParams

    path = tmp_path / "c.toml"
    path.write_text(
        "[offline]\nnff_Q_m2 = [2, 3]\n"
        "[protocol]\nlateral_mps = 2\n"
        "[online]\nrho = 0.5\nnovel_radius = [0.2, 0.7]\n"
        "[baselines]\nirl_refit_every = 7\nsl_replays = 1\nstep_cost = 0.5\n"
    )
    config = load_config(path)
    one, two = AFPParams.from_config(config, 1), AFPParams.from_config(config, 2)
    assert (one.rho, one.lateral_mps, one.nff_Q_m2) == (0.5, 2.0, (2.0, 3.0))
    assert (one.novel_radius, two.novel_radius) == (0.2, 0.7)  # one per object count
    assert one.particles == config.online.particles and one.action_precision == 1.0
    tabular = TabularParams.from_config(config)
    assert (tabular.irl_refit_every, tabular.sl_replays, tabular.step_cost) == (7, 1, 0.5)
    assert tabular.lateral_mps == 2.0  # the compass actions are every learner's


def test_a_config_written_as_toml_reads_back_the_same(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[run]\nname = 'x'\ntraining_seeds = 3\n[online]\nnovel_radius = [0.2, 0.7]\n")
    config = load_config(path)
    again = tmp_path / "again.toml"
    again.write_text(config.to_toml())
    assert dataclasses.replace(load_config(again), path=config.path) == config


def test_a_baselines_own_table_sets_its_settings_alone(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(
        "[baselines]\nalpha = 0.3\ngamma = 0.9\n"
        "[baselines.self_learning]\nalpha = 0.1\n[baselines.dqn]\ngamma = 0.99\n"
    )
    config = load_config(path)
    sl, q = config.for_method("self_learning").baselines, config.for_method("qlearning").baselines
    assert (sl.alpha, sl.gamma, q.alpha, q.gamma) == (0.1, 0.9, 0.3, 0.9)
    assert config.for_method("dqn").baselines.gamma == 0.99
    again = tmp_path / "again.toml"
    again.write_text(config.to_toml())
    assert "[baselines.self_learning]\nalpha = 0.1\n" in again.read_text()
    assert dataclasses.replace(load_config(again), path=config.path) == config


def test_a_key_that_moved_to_the_protocol_says_where(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[online]\nstart_positions = 10\n")
    with pytest.raises(InputError, match=r"\[online\] start_positions has moved to \[protocol\]"):
        load_config(path)


def test_a_run_takes_another_runs_learner_settings_with_its_own_keys_over_them(tmp_path):
    # the oncoming tier's learners train as the paper run's do (settings_of), but for AFP's
    # settings against oncoming traffic, chosen on the tier's validation seeds
    paper, tier = (load_config(ROOT / "pipelines" / f"{n}.toml") for n in ("paper", "oncoming"))
    for table in ("sensor", "offline", "baselines"):
        assert getattr(tier, table) == getattr(paper, table), table
    looking = {"oncoming_risk", "escape_horizon_s", "epistemic_weight", "outcome_rows"}
    own = {k: getattr(tier.online, k) for k in looking}
    assert tier.online == dataclasses.replace(paper.online, **own)
    assert tier.eval.afp_precision == paper.eval.afp_precision
    assert tier.protocol.scenarios != paper.protocol.scenarios  # its own roads and budget
    path = tmp_path / "c.toml"
    path.write_text(
        f'[run]\nsettings_of = "{ROOT}/pipelines/paper.toml"\n[online]\nparticles = 64\n'
        "[baselines.qlearning]\nalpha = 0.5\n"
    )
    config = load_config(path)
    assert config.online == dataclasses.replace(paper.online, particles=64)
    assert config.for_method("qlearning").baselines.alpha == 0.5
    irl, paper_irl = config.for_method("irl").baselines, paper.for_method("irl").baselines
    assert (irl.alpha, irl.epsilon_min) == (paper_irl.alpha, paper_irl.epsilon_min)
    path.write_text(f'[run]\nsettings_of = "{ROOT}/pipelines/paper.toml"\nmodels_of = "x"\n')
    with pytest.raises(InputError, match=r"settings_of = .*, and models_of or continue_from"):
        load_config(path)
    path.write_text('[run]\nsettings_of = "nowhere.toml"\n')
    with pytest.raises(InputError, match=r"settings_of = 'nowhere.toml': no such config file"):
        load_config(path)


def test_the_frozen_afps_settings_are_its_runs_and_the_agent_plays_with_them():
    # [eval] afp_*: a run playing the tier's models plays them as the tier chose
    from aif_sumo.agents.afp.params import AFPParams

    tier, validate = (
        load_config(ROOT / "pipelines" / f"{n}.toml") for n in ("oncoming", "oncoming_validate")
    )
    keys = ("afp_precision", "afp_expert_weight", "afp_expert_units", "afp_remember_seen")
    assert [getattr(validate.eval, k) for k in keys] == [getattr(tier.eval, k) for k in keys]
    assert tier.eval.afp_expert_weight > 0 and tier.eval.afp_remember_seen
    training = AFPParams.from_config(tier, 1)
    assert (training.expert_weight, training.remember_seen, training.action_precision) == (
        0.0,
        False,
        1.0,
    )
    played = training.frozen(tier)
    assert (played.expert_weight, played.remember_seen, played.action_precision) == (
        tier.eval.afp_expert_weight,
        True,
        tier.eval.afp_precision,
    )
