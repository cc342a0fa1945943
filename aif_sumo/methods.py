"""Every method a run trains or tests, registered once by name.

A method is what eval plays on the test seeds, replay plays again and the report names: the
Active First-Person agent, the baselines and SUMO's own driver. Its registration says what
it is called in the report, which stage trains it (if any) and into which model file per
object count, how its frozen agent is loaded from that file, how a test episode of it is
played, and the paper's Table 1 figures for it. Adding a method is one `register` call and
its agent module.

Every agent keeps one contract (`agents.base.Agent`): its class loads the frozen agent from
the method's model file, and a learner's class makes a fresh one (`new`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from aif_sumo import expert
from aif_sumo.agents.afp.agent import AFPAgent, AFPWithoutLooking, AFPWithoutPreference
from aif_sumo.agents.base import Agent
from aif_sumo.agents.baselines.behaviour_cloning import BehaviourCloning
from aif_sumo.agents.baselines.irl import MaxEntIRL
from aif_sumo.agents.baselines.margin_mask import MarginMaskedQLearning
from aif_sumo.agents.baselines.qlearning import QLearning
from aif_sumo.agents.baselines.self_learning import SelfLearning
from aif_sumo.agents.baselines.tabular import TabularAgent
from aif_sumo.agents.rule import OvertakingRule
from aif_sumo.config import DEEP_RL, Config
from aif_sumo.errors import InputError
from aif_sumo.rollout import Episode, run_episode
from aif_sumo.seeds import derive_rng, episode_rng
from aif_sumo.sensing import episode_sensor
from aif_sumo.sim import Simulation

DIFFICULTY = {1: "single", 2: "multi"}  # Table 1's difficulty I and II, by object count


def difficulty(n_objects: int) -> str:
    return DIFFICULTY[n_objects]


def play_agent(method: Method, config: Config, sim: Simulation, agent, seed: int) -> Episode:
    """Test episode `seed` of a learner's frozen `agent` in the scenario `sim` runs: the same
    episode every time, wherever it runs (its start from the run seed, the scenario and the
    seed alone, so every method meets it; the agent's generator from those and its name)."""
    scenario = sim.scenario
    start = scenario.sample_start(episode_rng(config.run.seed, scenario.name, seed))
    agent_rng = derive_rng(config.run.seed, "eval", method.name, scenario.name, seed)
    agent.begin(scenario.learner.id, [o.id for o in scenario.objects], agent_rng)
    sensor = episode_sensor(config, scenario, True, config.run.seed, seed)
    return run_episode(sim, start, driver=agent.act, sensor=sensor)


def play_expert(method: Method, config: Config, sim: Simulation, agent, seed: int) -> Episode:
    """Test episode `seed` with SUMO's own driver in the learner's car (no agent)."""
    return expert.demonstrate(sim, episode_rng(config.run.seed, sim.scenario.name, seed))


@dataclass(frozen=True)
class Method:
    name: str
    label: str  # in the report
    # its agent's class: `load` gives the frozen agent from the model file (None: the method
    # has no agent, SUMO drives), `new` a fresh learner of a stage that trains several alike
    agent: type[Agent] | None
    trained_by: str | None = None  # the stage that trains it; None: nothing to train
    plays: str | None = None  # the method whose trained models it plays (None: its own)
    model_file: str | None = None  # under results/<run>/<trained_by>/; {difficulty}: single|multi
    play: Callable[..., Episode] = play_agent
    paper: dict[str, float] = field(default_factory=dict)  # Table 1's overtake % per scenario
    # trained by episodes in SUMO (False: fitted on the demonstrations, `new` takes them)
    in_sumo: bool = True
    # its own training loop, (config, method, n_objects, training run, parts folder, the
    # journal's schema, the agent's name, the model's path), for a learner that is not
    # driven episode by episode (deep RL); None: the stage's
    trainer: Callable | None = None
    # the modules that are the method (what `load`, `new`, `play` and `trainer` run, beyond
    # the stage's own code), and the [baselines] keys its training reads: what its tasks'
    # keys hold (`aif_sumo.plan`)
    code: tuple[str, ...] = ()
    settings: tuple[str, ...] = ()

    @property
    def trained(self) -> bool:
        return self.trained_by is not None

    def training_seeds(self, config: Config) -> list[int | None]:
        """The run's independent training runs of the method (None: it is not trained)."""
        return list(range(config.run.training_seeds)) if self.trained else [None]

    def model_path(self, config: Config, n_objects: int, training_seed: int | None = 0):
        """Its model file for `n_objects` objects from training run `training_seed`:
        results/<run>/<trained_by>/seed-<k>/<model_file>, of the run that trained it
        (`Config.models_dir`; None: it has none)."""
        if self.model_file is None:
            return None
        name = self.model_file.format(difficulty=difficulty(n_objects))
        return config.models_dir / self.trained_by / f"seed-{training_seed}" / name

    def frozen(self, config: Config, n_objects: int, training_seed: int | None = 0):
        """The method's frozen agent for `n_objects` objects, from training run
        `training_seed` (a missing or foreign model file is an InputError naming it and the
        stage to run); None for a method with no agent."""
        if self.agent is None:
            return None
        return self.agent.load(self.model_path(config, n_objects, training_seed), config, n_objects)

    def test_episode(self, config: Config, sim: Simulation, agent, seed: int) -> Episode:
        """Test episode `seed` in the scenario `sim` runs, played by the frozen `agent`."""
        return self.play(self, config, sim, agent, seed)


METHODS: dict[str, Method] = {}


def register(method: Method) -> Method:
    if method.name in METHODS:
        raise ValueError(f"a method {method.name!r} is registered already")
    METHODS[method.name] = method
    return method


def unregister(name: str) -> None:
    del METHODS[name]


def get(name: str, where: str = "method") -> Method:
    """The method registered as `name`; an InputError naming `where` it was asked for."""
    try:
        return METHODS[name]
    except KeyError:
        raise InputError(f"{where} = {name!r}: expected one of {', '.join(METHODS)}") from None


def trained_by(stage: str) -> list[str]:
    return [m.name for m in METHODS.values() if m.trained_by == stage]


# the [baselines] keys the tabular learners' training reads (ε's schedule among them)
TABULAR = ("alpha", "gamma", "step_cost", "explore_share", "epsilon_min")


def _tabular(cls: type[TabularAgent], settings: tuple[str, ...] = ()) -> dict:
    return {
        "agent": cls,
        "trained_by": "baselines",
        "model_file": f"{cls.method}_{{difficulty}}.npz",
        "code": (cls.__module__,),
        "settings": TABULAR + settings,
    }


# The paper's Table 1: overtake % per row (its collision % is 100 minus it).
register(
    Method(
        "afp",
        "AFP (ours)",
        AFPAgent,
        trained_by="online",
        model_file="afp_{difficulty}.npz",
        code=("aif_sumo.agents.afp.agent",),
        paper={
            "single_left": 97.42,
            "single_right": 96.81,
            "single_both": 94.86,
            "multi_left": 95.26,
            "multi_right": 93.13,
            "multi_both": 92.05,
        },
    )
)
# AFP's own models, tested with its preference over observations switched off
register(
    Method(
        "afp_no_preference",
        "AFP, no preference at test",
        AFPWithoutPreference,
        trained_by="online",
        model_file="afp_{difficulty}.npz",
        plays="afp",
        code=("aif_sumo.agents.afp.agent",),
    )
)
# and with its epistemic term switched off (on a two-way road: `agents.afp.occupancy`)
register(
    Method(
        "afp_no_looking",
        "AFP, no epistemic term at test",
        AFPWithoutLooking,
        trained_by="online",
        model_file="afp_{difficulty}.npz",
        plays="afp",
        code=("aif_sumo.agents.afp.agent",),
    )
)
register(
    Method(
        "qlearning",
        "Q-learning",
        **_tabular(QLearning),
        paper={
            "single_left": 88.13,
            "single_right": 84.01,
            "single_both": 81.35,
            "multi_left": 83.78,
            "multi_right": 80.28,
            "multi_both": 79.15,
        },
    )
)
register(
    Method(
        "irl",
        "IRL",
        **_tabular(
            MaxEntIRL,
            (
                "irl_demos",
                "irl_refit_every",
                "irl_gradient_steps",
                "irl_learning_rate",
                "irl_tolerance",
                "irl_gamma",
                "irl_horizon_steps",
            ),
        ),
        paper={
            "single_left": 90.28,
            "single_right": 89.04,
            "single_both": 86.99,
            "multi_left": 89.11,
            "multi_right": 85.33,
            "multi_both": 80.06,
        },
    )
)
register(
    Method(
        "self_learning",
        "SL",
        **_tabular(SelfLearning, ("sl_replays",)),
        paper={
            "single_left": 79.67,
            "single_right": 71.52,
            "single_both": 69.43,
            "multi_left": 73.51,
            "multi_right": 66.17,
            "multi_both": 64.09,
        },
    )
)
# the control: the best tabular learner with AFP's margin check bolted on
register(
    Method(
        "qlearning_masked",
        "Q-learning + margin mask",
        **_tabular(MarginMaskedQLearning, ("margin_horizon_s",)),
    )
)
register(
    Method(
        "bc",
        "BC",
        BehaviourCloning,
        trained_by="baselines",
        model_file="bc_{difficulty}.npz",
        in_sumo=False,
        code=(BehaviourCloning.__module__,),
        settings=("bc_hidden", "bc_l2", "bc_learning_rate", "bc_epochs"),
    )
)
if DEEP_RL:  # the optional extra aif_sumo[rl] is installed
    from aif_sumo.agents.baselines import deep_rl

    for _name in DEEP_RL:
        register(
            Method(
                _name,
                _name.upper(),
                deep_rl.AGENTS[_name],
                trained_by="baselines",
                model_file=f"{_name}_{{difficulty}}.zip",
                trainer=deep_rl.train,
                code=(deep_rl.__name__,),
                # DQN's ε follows the tabular learners' schedule
                settings=(
                    "gamma",
                    "step_cost",
                    "rl_hidden",
                    "rl_learning_rate",
                    *(("explore_share", "epsilon_min") if _name == "dqn" else ()),
                ),
            )
        )
# what a SUMO user would pick instead of a learned agent
register(Method("sumo", "SUMO's driver", None, play=play_expert, code=(expert.__name__,)))
# the floor: a hand-written rule (its step dt_s is the bundled scenarios' 0.2 s), moving
# across the road as fast as the learners' compass actions
register(Method("rule", "Rule", OvertakingRule, code=(OvertakingRule.__module__,)))
