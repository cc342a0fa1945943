import pickle
from dataclasses import replace

import numpy as np
import pyarrow.parquet as pq
import pytest

from aif_sumo.agents.afp.agent import AFPAgent
from aif_sumo.agents.afp.incremental import Experience
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.agents.base import learning
from aif_sumo.agents.compass import COMPASS
from aif_sumo.rollout import run_episode
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng
from aif_sumo.sim import Simulation, VehicleState
from aif_sumo.stages import demos, offline

from ...stages.test_offline import _config


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    config = _config(tmp_path_factory.mktemp("afp"))
    demos.run(config)
    summary = offline.run(config)
    return config, summary.models["single_left"]


def _vehicle(vid, role, s, d, speed_s, speed_d=0.0):
    return VehicleState(vid, role, s, d - 6.4, s, d, speed_s, speed_d, 0, 4.5, 1.8, 6.4, 3.2)


def _driver(agent):
    """How the agent drives: learning as the training loop has it, unless it is frozen."""
    return agent.act if agent.frozen else learning(agent)


def _finish(agent, outcome):
    agent.finish(outcome)
    if not agent.frozen:
        agent.learn(outcome)


def _feed(agent, trajectory):
    """Run the agent over a list of (ego, object) state pairs; returns its step records."""
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive = _driver(agent)
    for ego, obj in trajectory:
        drive({"ego": ego, "obj0": obj})
    return agent.records


def test_expert_like_observation_is_exploited_and_a_right_side_pass_is_explored(smoke):
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    expert_like = _expert_like(config)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params, frozen=True)
    records = _feed(agent, expert_like)
    assert all(r.epsilon < params.rho for r in records[2:])
    # passing the object on its right: the learner in the right lane, the object in the left
    # lane alongside — never seen in the demonstrations
    novel = [
        (
            _vehicle("ego", "learner", 100 + 2.6 * k, 1.6, 13.0),
            _vehicle("obj0", "object", 98 + 1.4 * k, 4.8, 7.0),
        )
        for k in range(8)
    ]
    records = _feed(agent, novel)
    assert all(r.epsilon >= params.rho for r in records[2:])
    assert all(r.mode == "explore" for r in records[2:])


def test_a_lost_observation_is_a_prediction_step_that_learns_nothing(smoke):
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    rows = pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()
    demo = rows[(rows.scenario == "single_left") & (rows.demo == 0)]
    ego, obj = demo[demo.vehicle == "ego"], demo[demo.vehicle == "obj0"]
    steps = [
        {
            "ego": _vehicle("ego", "learner", e.s, e.d, e.speed_s, e.speed_d),
            "obj0": _vehicle("obj0", "object", o.s, o.d, o.speed_s),
        }
        for e, o in zip(ego.itertuples(), obj.itertuples(), strict=True)
    ][:10]
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive = learning(agent)
    for k, states in enumerate(steps):
        if k in (4, 5):  # the sensors deliver nothing
            q, particles = agent.q.P.copy(), agent.pf.x.copy()
            explored = len(agent.experience.explored)
            velocity = drive(None)
            assert np.array_equal(agent.q.P, q) and len(agent.experience.explored) == explored
            assert not np.array_equal(agent.pf.x, particles)  # the particles moved on
            assert np.isfinite(velocity).all()
        else:
            drive(states)
    lost = agent.records[4:6]
    assert all(r.free_energy is None and r.mode in ("exploit", "explore") for r in lost)
    assert all(r.free_energy is not None for r in agent.records[6:])
    # lost before the filter's first estimate: held as at the start, and the filter starts
    # at the next observation, not from the last episode's particles
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive(steps[0])
    assert drive(None) == agent.last_velocity and agent.records[1].mode == "start"
    drive(steps[2])
    assert agent.records[2].free_energy == 0.0  # the filter's first estimate


def test_a_lost_step_in_a_novel_situation_makes_no_new_novel_situation(smoke):
    # a D^+ made on a lost step would have no observation to learn a configuration from
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive = learning(agent)
    for k in range(8):  # passing on the right, never demonstrated: every step explores
        states = {
            "ego": _vehicle("ego", "learner", 100 + 2.6 * k, 1.6, 13.0),
            "obj0": _vehicle("obj0", "object", 98 + 1.4 * k, 4.8, 7.0),
        }
        before = len(agent.novel)
        drive(None if k in (4, 5, 6) else states)
        if k in (4, 5, 6):
            assert len(agent.novel) == before and agent.records[-1].mode == "explore"
    _finish(agent, "timeout")
    agent.learn_configurations()
    assert len(agent.novel) > 0 and np.isfinite(agent.model.mean).all()


def _alongside(jitter_m: float, closing_mps: float) -> list[dict]:
    """An object alongside in the next lane at the learner's speed, seen at positions off by
    ±jitter_m across the road in turn, its delivered lateral speed `closing_mps` towards it."""
    return [
        {
            "ego": _vehicle("ego", "learner", 100 + 2.6 * k, 1.6, 13.0),
            "obj0": _vehicle(
                "obj0", "object", 100 + 2.6 * k, 4.8 + jitter_m * (-1) ** k, 13.0, -closing_mps
            ),
        }
        for k in range(6)
    ]


@pytest.mark.parametrize(
    ("jitter_m", "closing_mps", "broken"), [(0.3, 0.0, False), (0.0, 2.0, True)]
)
def test_the_preference_moves_the_objects_as_their_velocities_are_delivered(
    smoke, jitter_m, closing_mps, broken
):
    # noisy positions are not read as motion (a sensor noisier than the one the agent learned
    # with made its estimated velocities swing by metres per second), and a car moving in is
    # seen moving even where its positions have not shown it yet
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params, frozen=True)
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    for states in _alongside(jitter_m, closing_mps):
        agent.observe(states)
        if agent.now is not None:
            holding = (agent.now.me.speed_s, 0.0)
            assert (agent._risk(holding, agent.now) > 0) == broken


def test_a_frozen_agent_makes_no_update(smoke):
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params, frozen=True)
    with pytest.raises(ValueError, match="frozen"):  # no training loop takes it
        learning(agent)
    q, mean, TM = agent.q.P.copy(), agent.configs.mean.copy(), agent.configs.TM.copy()
    scenario = find_scenario("", "single_right")  # novel: it explores
    with Simulation(scenario) as sim:
        rng = episode_rng(0, scenario.name, 1)
        agent.begin("ego", ["obj0"], rng)
        run_episode(sim, scenario.sample_start(rng), driver=agent.act)
        _finish(agent, "collision")
    assert any(r.mode == "explore" for r in agent.records)
    assert np.array_equal(agent.q.P, q)
    assert np.array_equal(agent.configs.mean, mean) and np.array_equal(agent.configs.TM, TM)
    assert len(agent.novel) == 0 and not agent.experience.episode


def test_learning_agent_records_outcome_pairs_and_updates_by_eq8(smoke):
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    rows_before = len(agent.q)
    scenario = find_scenario("", "single_right")
    with Simulation(scenario) as sim:
        rng = episode_rng(0, scenario.name, 1)
        agent.begin("ego", ["obj0"], rng)
        run_episode(sim, scenario.sample_start(rng), driver=learning(agent))
        _finish(agent, "collision")
    assert len(agent.q) > rows_before == len(agent.configs)
    assert agent.q.P.sum(axis=1) == pytest.approx(np.ones(len(agent.q)))
    assert agent.experience.explored.count(True) > 0


def _right_side_pass():
    """Passing the object on its right: never seen in the demonstrations, so it explores."""
    return [
        (
            _vehicle("ego", "learner", 100 + 2.6 * k, 1.6, 13.0),
            _vehicle("obj0", "object", 98 + 1.4 * k, 4.8, 7.0),
        )
        for k in range(12)
    ]


def test_novel_rows_learn_from_how_the_episode_ended(smoke):
    import copy

    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    _feed(agent, _right_side_pass())
    assert agent.outcome_pairs  # it explored in D^+
    won, lost = copy.deepcopy(agent), copy.deepcopy(agent)
    _finish(won, "overtake")
    _finish(lost, "collision")
    for _, row, a in agent.outcome_pairs:
        assert won.q.P[row, a] > lost.q.P[row, a]
    # the expert's rows learn by Eq. 8 only: the outcome trace leaves them alone
    M = situation.first_person.count.size
    assert np.array_equal(won.q.P[:M], lost.q.P[:M])


def _expert_like(config, steps=8):
    """The first steps of a demonstration of single_left: normal for the expert's rows."""
    rows = pq.read_table(config.run_dir / "demos" / "demos.parquet").to_pandas()
    demo = rows[(rows.scenario == "single_left") & (rows.demo == 0)]
    ego, obj = demo[demo.vehicle == "ego"], demo[demo.vehicle == "obj0"]
    return [
        (
            _vehicle("ego", "learner", e.s, e.d, e.speed_s, e.speed_d),
            _vehicle("obj0", "object", o.s, o.d, o.speed_s),
        )
        for e, o in zip(ego.itertuples(), obj.itertuples(), strict=True)
    ][:steps]


def test_with_outcome_rows_every_the_experts_rows_learn_the_outcome_too(smoke):
    import copy

    config, situation = smoke
    M = situation.first_person.count.size
    for outcome_rows in ("novel", "every"):
        agent = _ablated(config, situation, "none", outcome_rows=outcome_rows)
        _feed(agent, _expert_like(config))
        won, lost = copy.deepcopy(agent), copy.deepcopy(agent)
        _finish(won, "overtake")
        _finish(lost, "collision")
        # the last pair learns by Eq. 8 alone by default (its F differs with the outcome)
        others = [r for r in range(M) if r != agent.last[0]]
        learned = [(row, a) for _, row, a in agent.outcome_pairs if row in others]
        if outcome_rows == "novel":
            assert not learned and np.array_equal(won.q.P[others], lost.q.P[others])
        else:
            assert learned
            for row, a in learned:
                assert won.q.P[row, a] > lost.q.P[row, a]


def test_each_novel_situation_becomes_a_configuration_and_is_then_normal(smoke):
    from aif_sumo.agents.afp.incremental import incremental_learning

    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    before = _feed(agent, _right_side_pass())
    _finish(agent, "overtake")
    model = incremental_learning(agent)
    M = model.n_offline
    assert len(model.mean) == M + len(agent.novel) and len(agent.novel) > 0
    assert np.array_equal(model.q, agent.q.P)
    assert model.TM.shape == (len(model.mean),) * 2
    assert model.TM.sum(axis=1) == pytest.approx(np.ones(len(model.mean)))
    frozen = AFPAgent(model, params, frozen=True)
    assert len(frozen.configs) == len(model.mean)  # the learned ones join the filter's
    after = _feed(frozen, _right_side_pass())
    # the pass it learned is no longer abnormal: ε falls, and it acts from the learned rows
    mean_epsilon = [np.mean([r.epsilon for r in rs[1:]]) for rs in (before, after)]
    assert mean_epsilon[1] < mean_epsilon[0]
    learned = [r for r in after if r.configuration >= M]
    assert any(r.mode == "exploit" for r in learned)
    for r in learned:
        assert model.q[r.configuration, M + COMPASS.index(r.action)] > 0
    assert len(frozen.novel) == len(agent.novel)  # no D^+ added at test time


def test_incremental_learning_runs_during_training_every_few_episodes(smoke):
    import dataclasses

    config, situation = smoke
    params = dataclasses.replace(AFPParams.from_config(config, 1), incremental_every=2)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    M = len(agent.configs)
    _feed(agent, _right_side_pass())
    _finish(agent, "collision")
    assert len(agent.configs) == M  # one episode: not yet
    _feed(agent, _right_side_pass())
    _finish(agent, "overtake")
    assert len(agent.configs) == M + len(agent.novel) > M
    assert agent.model.n_offline == M and len(agent.offline.mean) == M


def _ablated(config, situation, ablation, **changes):
    import dataclasses

    params = dataclasses.replace(AFPParams.from_config(config, 1), ablation=ablation, **changes)
    return AFPAgent(AFPModel.from_situation(situation, params.imitation_prior), params)


def test_each_ablation_takes_out_its_component_alone(smoke):
    config, situation = smoke
    assert np.allclose(_ablated(config, situation, "uniform_rows").q.P, 1 / _n_actions(situation))
    # Eq. 8 for every row: the outcome no longer reaches a D^+ row, only the last step's F
    eq8 = _ablated(config, situation, "eq8_only")
    _feed(eq8, _right_side_pass())
    kept = eq8.q.P.copy()
    _finish(eq8, "overtake")
    changed = np.flatnonzero((eq8.q.P != kept).any(axis=1))
    assert list(changed) == [eq8.last[0]]
    # uniform exploration: a^+ ignores what its D^+ row learned
    uniform = _ablated(config, situation, "uniform_exploration")
    _feed(uniform, _right_side_pass())
    row = uniform.outcome_pairs[0][1]
    uniform.q._rows[row] = np.eye(uniform.n_actions)[uniform.n_actions - 1]  # all on one action
    draws = {uniform.sample_action(row, explore=True) for _ in range(50)}
    assert len(draws) > 1
    # without incremental learning the filter keeps the expert's configurations alone
    frozen = _ablated(config, situation, "no_incremental", incremental_every=1)
    M = len(frozen.configs)
    _feed(frozen, _right_side_pass())
    _finish(frozen, "overtake")
    assert len(frozen.model.mean) > M == len(frozen.configs)


def _n_actions(situation):
    return situation.first_person.count.size + len(COMPASS)


def test_imitating_the_expert_closes_the_offset_from_where_the_expert_was(smoke):
    config, situation = smoke
    params = AFPParams.from_config(config, 1)
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    m = int(np.argmax(agent.model.expert_actions[:, 1]))  # the expert pulling out fastest
    right, left = agent.model.mean[m, 4:]  # the first person's room to the road's edges
    _, on_line = agent.velocity(m, 10.0, (right, left))
    _, further_left = agent.velocity(m, 10.0, (right + 1.0, left - 1.0))
    # room beyond the cap on the left: the room on the right alone tells the offset, half
    _, capped = agent.velocity(m, 10.0, (right + 1.0, left))
    assert on_line == pytest.approx(agent.model.expert_actions[m, 1])
    assert further_left == pytest.approx(on_line - params.position_gain_per_s * 1.0)
    assert capped == pytest.approx(on_line - params.position_gain_per_s * 0.5)


def test_an_expert_action_stays_within_its_speed_steps_of_the_learners_speed(smoke):
    config, situation = smoke
    params = replace(AFPParams.from_config(config, 1), closing_gain_per_s=2.0)
    free = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    bounded = AFPAgent(free.model, replace(params, imitation_speed_steps=1.0))
    room = tuple(free.model.mean[0, 4:])
    # closing fast on an object just ahead: the expert's gain would brake harder than a step
    z_tilde = np.array([8.0, 0.0, -12.0, 0.0, *room])
    for m in range(free.model.n_offline):
        speed, _ = free.velocity(m, 15.0, room, z_tilde)
        kept, _ = bounded.velocity(m, 15.0, room, z_tilde)
        assert kept == pytest.approx(
            min(max(speed, 15.0 - params.speed_step_mps), 15.0 + params.speed_step_mps)
        )
    assert any(
        abs(free.velocity(m, 15.0, room, z_tilde)[0] - 15.0) > params.speed_step_mps
        for m in range(free.model.n_offline)
    )


@pytest.mark.parametrize(
    ("closing_mps", "last_steps", "kept_steps"),
    [
        (+12.0, -1.0, 0.0),  # pulling away, a step after slowing down: it holds its speed first
        (+12.0, 0.0, +1.0),  # from holding its speed: a whole step faster
        (-12.0, +1.0, -1.0),  # closing fast, a step after speeding up: the brake is not put off
    ],
)
def test_an_expert_action_speeds_up_no_sharper_than_smooth_controls_allow(
    smoke, closing_mps, last_steps, kept_steps
):
    config, situation = smoke
    params = replace(
        AFPParams.from_config(config, 1), closing_gain_per_s=2.0, imitation_speed_steps=1.0
    )
    agent = AFPAgent(AFPModel.from_situation(situation, params.expert_prior), params)
    room = tuple(agent.model.mean[0, 4:])
    z_tilde = np.array([8.0, 0.0, closing_mps, 0.0, *room])
    last_accel = last_steps * params.speed_step_mps / agent.model.dt_s
    for m in range(agent.model.n_offline):
        speed, _ = agent.velocity(m, 15.0, room, z_tilde, last_accel_s=last_accel)
        assert speed == pytest.approx(15.0 + kept_steps * params.speed_step_mps)


def test_experience_pickles_as_arrays_and_comes_back_the_same():
    rng = np.random.default_rng(0)
    e = Experience()
    for k in range(50):
        e.episode.append(k // 10)
        e.z_tilde.append(rng.standard_normal(6))
        e.object_velocity.append(rng.standard_normal((1, 2)))
        e.row.append(k)
        e.explored.append(bool(k % 2))
    back = pickle.loads(pickle.dumps(e))
    assert back.episode == e.episode and back.row == e.row and back.explored == e.explored
    for name in ("z_tilde", "object_velocity"):
        assert len(getattr(back, name)) == 50
        assert all(
            np.array_equal(a, b) for a, b in zip(getattr(back, name), getattr(e, name), strict=True)
        )
    assert pickle.loads(pickle.dumps(Experience())).z_tilde == []


def test_behind_a_car_on_a_two_way_road_looking_out_informs(smoke):
    # the epistemic term: 15 m behind a car in its own lane of a two-way road the agent sees
    # 50 m of the opposite lane; moving out, within a second its eye is past the car's edge
    # and sees what it believes of the next 450 m, each 5 m cell at the traffic's density
    from dataclasses import replace as with_

    config, situation = smoke
    looks = {"oncoming_risk": "unseen", "escape_horizon_s": 8.0, "epistemic_weight": 5.0}
    agent = _ablated(config, situation, "none", **looks)
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive = _driver(agent)
    for k in range(3):
        me = with_(_vehicle("ego", "learner", 10 * k, 1.6, 10.0), centre_line_m=3.2)
        drive(
            {
                "ego": with_(me, clear_ahead_m=50.0),
                "obj0": _vehicle("obj0", "object", 15 + 10 * k, 1.6, 10.0),
            }
        )
    now, M = agent.now, agent.model.n_offline
    out, on = (agent._velocity(M + COMPASS.index(c), now) for c in ("W", "N"))
    look = agent.lookout
    p0 = look.occupancy.prior
    h = -(p0 * np.log(p0) + (1 - p0) * np.log(1 - p0))
    assert look.information(out) == pytest.approx(90 * h, rel=0.05)
    assert look.information(on) < 0.1 * look.information(out)
    assert np.all(look.occupancy.p[:10] < 1e-3) and look.occupancy.p[20] == pytest.approx(p0)
    # by default it weighs no oncoming car: today's agent
    plain = _ablated(config, situation, "none")
    assert plain.params.oncoming_risk == "none" and plain.params.epistemic_weight == 0


def test_played_without_looking_it_keeps_all_but_the_epistemic_term(smoke, tmp_path):
    from dataclasses import replace as with_

    from aif_sumo.agents.afp.agent import AFPWithoutLooking

    config, _ = smoke
    looks = {"oncoming_risk": "unseen", "escape_horizon_s": 8.0, "epistemic_weight": 5.0}
    config = with_(config, online=with_(config.online, **looks))
    AFPAgent.new(config, 1).save(tmp_path / "afp.npz")
    played = AFPWithoutLooking.load(tmp_path / "afp.npz", config, 1)
    assert played.frozen and played.params.epistemic_weight == 0
    assert played.params == with_(
        AFPAgent.load(tmp_path / "afp.npz", config, 1).params, epistemic_weight=0
    )


def test_the_belief_predicts_the_objects_as_the_configurations_its_particles_are_in(smoke):
    # risk_predictor "belief": half its particles in configuration 0, half in 1: the risk is
    # the mean of the two predictions, each object moving at that configuration's velocity
    config, situation = smoke
    agent = _ablated(config, situation, "none", risk_predictor="belief")
    _feed(
        agent,
        [
            (
                _vehicle("ego", "learner", 10 * k, 1.6, 10.0),
                _vehicle("obj0", "object", 30 + 9 * k, 1.6, 9.0),
            )
            for k in range(4)
        ],
    )
    agent.pf.m[:] = np.arange(agent.pf.N) % 2
    now = agent.now
    believed = agent.believed(now.me, now.z_tilde)
    assert [w for w, _ in believed] == [0.5, 0.5]
    for (_, z), m in zip(believed, (0, 1), strict=True):
        assert z[2:4] == pytest.approx(agent.configs.object_velocity[m][0] - [10.0, 0.0])
    now = replace(now, believed=believed)
    delivered = agent._risk((14.0, 0.0), replace(now, believed=()))
    each = [agent._risk((14.0, 0.0), replace(now, believed=((1.0, z),))) for _, z in believed]
    assert agent._risk((14.0, 0.0), now) == pytest.approx(sum(each) / 2)
    assert isinstance(delivered, int | np.integer)  # today's count, as delivered


def test_on_a_one_way_road_the_oncoming_keys_change_nothing(smoke):
    # every key of the preference over oncoming traffic, and of looking, is about the
    # opposite lane: on a one-way road the agent learns and acts as by default
    config, situation = smoke
    oncoming = {
        "oncoming_risk": "unseen",
        "escape_horizon_s": 8.0,
        "epistemic_weight": 5.0,
        "epistemic_threshold_nats": 0.1,
        "clearance_spare_s": 0.5,
        "occupancy_cell_m": 10.0,
        "phantom_speed_mps": 25.0,
        "unseen_density_per_km": 9.0,
        "line_stop": True,
        "remember_seen": True,
    }
    scenario = find_scenario("", "single_right")  # novel: it explores and learns
    records = []
    for changes in ({}, oncoming):
        agent = _ablated(config, situation, "none", **changes)
        drive = learning(agent)
        with Simulation(scenario) as sim:
            rng = episode_rng(0, scenario.name, 1)
            agent.begin("ego", ["obj0"], rng)
            outcome = run_episode(sim, scenario.sample_start(rng), driver=drive).outcome
            _finish(agent, outcome)
        records.append((agent.records, agent.q.P.copy()))
    (plain, q_plain), (looking, q_looking) = records
    assert len(plain) > 20 and any(r.mode == "explore" for r in plain)
    assert looking == plain and np.array_equal(q_looking, q_plain)


def test_the_expert_preference_weighs_what_the_expert_never_saw(smoke):
    # expert_weight: an action is weighed by how far what it is predicted to show lies
    # beyond what the expert saw: not at all where the expert drove, more the further off
    config, situation = smoke
    agent = _ablated(config, situation, "none", expert_weight=1.0)
    _feed(agent, _expert_like(config))
    now, M = agent.now, agent.model.n_offline
    faster, slower = (agent._velocity(M + COMPASS.index(c), now) for c in ("N", "S"))
    as_expert = (now.me.speed_s, now.me.speed_d)
    assert agent.unlike_expert([as_expert], now)[0] == 0.0
    # 150 m behind the car at its speed: nowhere the expert was, closing in the least unlike
    far = [
        (
            _vehicle("ego", "learner", 10 + 2 * k, 1.6, 10.0),
            _vehicle("obj0", "object", 160 + 2 * k, 1.6, 10.0),
        )
        for k in range(6)
    ]
    _feed(agent, far)
    now = agent.now
    faster, hold, slower = agent.unlike_expert([(11.0, 0.0), (10.0, 0.0), (9.0, 0.0)], now)
    assert 0 < faster < hold < slower
    assert agent._dispreferred((9.0, 0.0), now)
    plain = _ablated(config, situation, "none")  # by default it prefers no such thing
    _feed(plain, far)
    assert not plain._dispreferred((9.0, 0.0), plain.now)


def test_a_car_seen_is_remembered_at_its_speed_once_hidden_and_forgotten_where_seen_gone(smoke):
    # remember_seen: back behind the car, the oncoming car it saw from out over the line is
    # where it would be at the speed it was seen at, and the preference weighs it as a car
    # it sees; once its eye sees the lane clear where the car would be, it is gone
    config, situation = smoke
    looks = {"oncoming_risk": "unseen", "escape_horizon_s": 8.0, "remember_seen": True}
    agent = _ablated(config, situation, "none", **looks)
    agent.begin("ego", ["obj0"], np.random.default_rng(0))
    drive = _driver(agent)

    def step(k, sight_m, seen):
        me = replace(_vehicle("ego", "learner", 2 * k, 1.6, 10.0), centre_line_m=3.2)
        states = {
            "ego": replace(me, clear_ahead_m=sight_m),
            "obj0": _vehicle("obj0", "object", 15 + 2 * k, 1.6, 10.0),
        }
        if seen:
            states["onc0"] = _vehicle("onc0", "oncoming", 200 - 4 * k, 4.8, -20.0)
        drive(states)
        return me

    for k in range(2):
        step(k, 300.0, seen=True)
    for k in range(2, 4):
        me = step(k, 50.0, seen=False)  # the car ahead hides it
    (car,) = agent.lookout.remembered
    assert car.s == pytest.approx(200 - 4 * 3)  # two steps on at −20 m/s
    assert agent.now.oncoming[0][0] == pytest.approx(car.s - me.s)
    assert agent.lookout.seen_front_m < 200  # and hides the lane behind it
    step(4, 400.0, seen=False)  # the lane seen clear where it would be: gone
    assert agent.lookout.remembered == []
    assert agent.now.oncoming[0][0] == 1e9  # none seen: the occupancy holds them all
