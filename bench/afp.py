"""The AFP agent's cost per step against the SUMO step it drives, and its test success.

(a) the bare loop: SUMO, the adapter and the rollout replaying the controls the AFP agent
    chose in the same episodes (so both loops run the same steps and resets);
(b) the same loop with the AFP agent (256 particles) choosing the control.
Both on single_left, in one process, in turn (`paired`).
"""

from __future__ import annotations

import collections
import dataclasses
import time
from pathlib import Path

from aif_sumo import methods, metrics, replay
from aif_sumo.agents.afp.agent import AFPAgent
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.config import Config, load_config
from aif_sumo.rollout import run_episode
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_rng, episode_seeds
from aif_sumo.sensing import episode_sensor
from aif_sumo.sim import Simulation
from bench.paired import Spread, paired

LOOKING = Path("pipelines") / "oncoming_looking.toml"
# AFP's settings against oncoming traffic (`config.OnlineConfig`): none of them on, or all
ONCOMING_KEYS = (
    "oncoming_risk",
    "phantom_speed_mps",
    "unseen_density_per_km",
    "occupancy_cell_m",
    "epistemic_weight",
    "epistemic_horizon_s",
    "epistemic_threshold_nats",
    "escape_horizon_s",
    "clearance_spare_s",
    "line_stop",
)
FROZEN_KEYS = ("expert_weight", "expert_units", "remember_seen")  # the frozen agent's ([eval])


def _loop(sim, scenario, driver, episodes: int, begin=None) -> tuple[int, float]:
    steps, start = 0, time.perf_counter()
    for seed in episode_seeds("test", episodes):
        rng = episode_rng(0, scenario.name, seed)
        if begin:
            begin(rng)
        steps += len(run_episode(sim, scenario.sample_start(rng), driver=driver).steps)
    return steps, time.perf_counter() - start


def _hold(scenario):
    def hold(states):  # the same getters and one set call, no decision
        return states[scenario.learner.id].speed_s, 0.0

    return hold


class _Tape:
    """The controls a driver chose, episode by episode (`record`), played back (`play`):
    the loop without the driver's decisions."""

    def __init__(self):
        self.episodes: list[list] = []

    def record(self, driver, begin):
        def recording(states):
            self.episodes[-1].append(driver(states))
            return self.episodes[-1][-1]

        def start(rng):
            begin(rng)
            self.episodes.append([])

        return recording, start

    def rewind(self) -> None:
        self._episodes = iter(self.episodes)

    def begin(self, rng) -> None:
        self._controls = iter(next(self._episodes))

    def play(self, states):
        return next(self._controls)


def backends(episodes: int = 30) -> dict[str, float]:
    """(c) the bare loop over traci against libsumo, one after the other in this process."""
    scenario = find_scenario("", "single_left")  # the bundled one
    rates = {}
    for backend in ("libsumo", "traci"):
        with Simulation(scenario, backend=backend) as sim:
            _loop(sim, scenario, _hold(scenario), 2)  # warm-up
            steps, seconds = _loop(sim, scenario, _hold(scenario), episodes)
        rates[f"{backend}_steps_per_s"] = steps / seconds
    rates["traci_over_libsumo"] = rates["traci_steps_per_s"] / rates["libsumo_steps_per_s"]
    return rates


def step_cost(run_dir: Path, episodes: int = 30, pairs: int = 5) -> dict:
    """(a, b) on single_left with the run's frozen AFP agent of training run 0 (its model as
    training left it, learned configurations included): blocks of `episodes` episodes of the
    replayed loop and of the AFP loop in turn, in one process."""
    config = replay.run_config(run_dir)
    scenario = find_scenario(config.run.scenarios_dir, "single_left")
    agent = methods.get("afp").frozen(config, len(scenario.objects), 0)
    per_step: dict[str, list[float]] = {"bare": [], "afp": []}
    tape = _Tape()
    with Simulation(scenario) as sim:

        def begin(rng):
            agent.begin("ego", ["obj0"], rng)

        def rate(kind: str, driver, begin, rewind=lambda: None):
            def run() -> float:
                rewind()
                steps, seconds = _loop(sim, scenario, driver, episodes, begin=begin)
                per_step[kind].append(seconds / steps)
                return steps / seconds

            return run

        # untimed: compiled kernels load, the shared gains fill, the controls are recorded
        recording, start = tape.record(agent.act, begin)
        _loop(sim, scenario, recording, episodes, begin=start)
        p = paired(
            rate("bare", tape.play, tape.begin, tape.rewind), rate("afp", agent.act, begin), pairs
        )
    agent_ms = [1000 * (b - a) for a, b in zip(per_step["bare"], per_step["afp"], strict=True)]
    return {
        "bare_steps_per_s": p.a.as_dict(),
        "afp_steps_per_s": p.b.as_dict(),
        "afp_over_bare": p.ratio.as_dict(),
        "pairs": pairs,
        # per step: what the agent adds, against what SUMO, the adapter and the rollout cost
        "agent_ms_per_step": Spread.of(agent_ms).as_dict(),
        "sumo_ms_per_step": Spread.of([1000 * a for a in per_step["bare"]]).as_dict(),
    }


def growth_cost(run_dir: Path, episodes: int = 30, pairs: int = 5) -> dict:
    """What the learned configurations cost per decision: the run's frozen AFP agent of
    training run 0 with its whole dictionary (expert's and learned configurations) against
    the same model with the particle filter over the expert's alone (the ablation
    "no_incremental"), each deciding on the same recorded single_left states, in turn."""
    config = replay.run_config(run_dir)
    scenario = find_scenario(config.run.scenarios_dir, "single_left")
    learned = methods.get("afp").frozen(config, len(scenario.objects), 0)
    expert = AFPAgent(
        learned.model, dataclasses.replace(learned.params, ablation="no_incremental"), frozen=True
    )
    p = _decision_rates(config, scenario, learned, expert, episodes, pairs)
    return {
        "configurations": {"expert": len(expert.configs), "learned": len(learned.configs)},
        "learned_decisions_per_s": p.a.as_dict(),
        "expert_decisions_per_s": p.b.as_dict(),
        # the rate of the expert's over the learned: the cost per decision, learned over expert
        "cost_learned_over_expert": p.ratio.as_dict(),
        "pairs": pairs,
    }


def looking_cost(
    run_dir: Path,
    looking: Path = LOOKING,
    family: str = "truck",
    episodes: int = 10,
    pairs: int = 5,
) -> dict:
    """What looking before it leaps costs per decision: the oncoming tier run's frozen AFP
    model of training run 0 deciding as `looking` sets it (its [online] settings against
    oncoming traffic: the belief over the cars it cannot see, the way back and the epistemic
    term; its [eval] afp_*: the car remembered, the preference for what the expert saw)
    against the same model with none of them (at their defaults), on the same states of
    `family` as its sensor delivered them to the looking agent, in turn."""
    config = replay.run_config(run_dir)
    scenario = find_scenario(config.run.scenarios_dir, family)
    n = len(scenario.objects)
    plain = methods.get("afp").frozen(config, n, 0)
    keys = (*ONCOMING_KEYS, *FROZEN_KEYS)
    seen = load_config(looking)
    sets = AFPParams.from_config(seen, n).frozen(seen)
    defaults = AFPParams.from_config(Config(), n).frozen(Config())
    plain.params = dataclasses.replace(plain.params, **{k: getattr(defaults, k) for k in keys})
    seer = AFPAgent(
        plain.model,
        dataclasses.replace(plain.params, **{k: getattr(sets, k) for k in keys}),
        frozen=True,
    )
    p = _decision_rates(config, scenario, seer, plain, episodes, pairs)
    return {
        "family": family,
        "looking_decisions_per_s": p.a.as_dict(),
        "plain_decisions_per_s": p.b.as_dict(),
        "cost_looking_over_plain": p.ratio.as_dict(),
        "pairs": pairs,
    }


def _decision_rates(config, scenario, a: AFPAgent, b: AFPAgent, episodes: int, pairs: int):
    """Agents `a` and `b` deciding in turn on the same states: those `a`'s sensor delivered
    to it over `episodes` test episodes of `scenario` (`paired`: b's rate over a's is the
    cost per decision, a's over b's)."""
    tape: list[list] = []

    def recording(states):
        tape[-1].append(states if states is None else dict(states))
        return a.act(states)

    learner, objects = scenario.learner.id, [o.id for o in scenario.objects]
    with Simulation(scenario, seed=config.run.seed) as sim:
        for seed in episode_seeds("test", episodes):
            rng = episode_rng(config.run.seed, scenario.name, seed)
            a.begin(learner, objects, rng)
            tape.append([])
            sensor = episode_sensor(config, scenario, True, config.run.seed, seed)
            run_episode(sim, scenario.sample_start(rng), driver=recording, sensor=sensor)

    def decide(agent):
        def run() -> float:
            start, steps = time.perf_counter(), 0
            for k, states in enumerate(tape):
                agent.begin(learner, objects, episode_rng(0, scenario.name, k))
                for s in states:
                    agent.act(s)
                steps += len(states)
            return steps / (time.perf_counter() - start)

        return run

    decide(b)()  # untimed: compiled kernels load, the shared gains fill
    return paired(decide(a), decide(b), pairs)


def frozen_episodes(
    config,
    family: str,
    seeds: list[int],
    training_seed: int = 0,
    method: str = "afp",
    jerk: bool = False,
) -> list[tuple[str, float | None]]:
    """How the run's agent of `method` (of training run `training_seed`), frozen, ends
    episodes `seeds` of one family, played as eval plays them: (outcome, the max |jerk|
    along the road [m/s³] if `jerk` is asked for, else None) per episode."""
    scenario = find_scenario(config.run.scenarios_dir, family)
    played = methods.get(method)
    agent = played.frozen(config, len(scenario.objects), training_seed)
    ended = []
    with Simulation(scenario, seed=config.run.seed) as sim:
        for seed in seeds:
            episode = played.test_episode(config, sim, agent, seed)
            comfort = (
                metrics.episode_metrics(episode, scenario.learner.id, 1)["max_abs_jerk_mps3"]
                if jerk
                else None
            )
            ended.append((episode.outcome, comfort))
    return ended


def frozen_outcomes(
    config, family: str, seeds: list[int], training_seed: int = 0, method: str = "afp"
) -> collections.Counter:
    """How the run's agent of `method` (of training run `training_seed`), frozen, ends
    episodes `seeds` of one family (`frozen_episodes`)."""
    ended = frozen_episodes(config, family, seeds, training_seed, method)
    return collections.Counter(outcome for outcome, _ in ended)


def test_success(run_dir: Path, family: str = "single_left") -> dict:
    """The run's AFP agent (training run 0) on its test paths of one family: the figure
    should be eval's own."""
    config = replay.run_config(run_dir)
    outcomes = frozen_outcomes(config, family, episode_seeds("test", config.eval.episodes))
    return {
        "family": family,
        "episodes": config.eval.episodes,
        "overtake_pct": 100 * outcomes["overtake"] / config.eval.episodes,
        "outcomes": dict(outcomes),
    }
