"""Typed, validated pipeline configuration loaded from TOML.

Each TOML table maps to one frozen dataclass below; every field carries its allowed range in
its metadata, and `load_config` rejects an unknown key, a wrong type or an out-of-range value
with one line naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from aif_sumo.errors import InputError

# the methods the baselines stage can train, each of which may have its own settings; the
# last two need the optional extra aif_sumo[rl], and are default methods when it is there
LEARNERS = ("qlearning", "irl", "self_learning", "bc", "qlearning_masked")
RL_LEARNERS = ("dqn", "ppo")
BASELINES = (*LEARNERS, *RL_LEARNERS)
DEEP_RL = RL_LEARNERS if importlib.util.find_spec("stable_baselines3") else ()
FAMILIES = ("single_left", "single_right", "single_both", "multi_left", "multi_right", "multi_both")
ABLATIONS = ("none", "uniform_rows", "eq8_only", "uniform_exploration", "no_incremental")


def _range(lo=None, hi=None, *, choices=None, length=None, unset_ok=False):
    """A field's allowed values; `unset_ok`: a list may also be [] (the field is unset)."""
    return {"lo": lo, "hi": hi, "choices": choices, "length": length, "unset_ok": unset_ok}


@dataclass(frozen=True)
class RunConfig:
    # results go to <results_dir>/<name>/
    name: str = field(default="smoke", metadata=_range())
    # the run's one seed: every episode's generator derives from it and the episode's keys
    seed: int = field(default=0, metadata=_range(0, 2**31 - 1))
    # every learner is trained this many times, independently (seeds.training_seed), and
    # each run is tested on the same test paths: results are over seeds, not one run
    training_seeds: int = field(default=1, metadata=_range(1, 100))
    # a folder of scenarios, <name>/<name>.sumocfg each; "": the bundled ones
    scenarios_dir: str = field(default="", metadata=_range())
    # where results are written (a path from the folder the command runs in)
    results_dir: str = field(default="results", metadata=_range())
    # a pipeline config whose trained models this run plays as they are (no training here:
    # `eval` and `report` only, e.g. on held-out roads); its training tables are this run's
    models_of: str = field(default="", metadata=_range())
    # a pipeline config whose trained models this run's learners start from: they learn on,
    # on this run's scenarios and budget; the training tables are that run's but for the
    # keys set here (every learner whose agent `learns_on`: AFP, the tabular ones but IRL,
    # DQN and PPO)
    continue_from: str = field(default="", metadata=_range())
    # a pipeline config whose learners' settings ([sensor], [offline], [online], [baselines]
    # and the frozen AFP's [eval] afp_*) this run's learners train with, but for the keys set here:
    # the same learners, trained from scratch on other roads
    settings_of: str = field(default="", metadata=_range())


@dataclass(frozen=True)
class SensorConfig:
    # Eq. 1: v ~ N(0, R); R is diagonal over the road frame (s, d).
    R_m2: tuple[float, ...] = field(default=(0.001, 0.001), metadata=_range(0.0, 100.0, length=2))


@dataclass(frozen=True)
class DemosConfig:
    # names of folders in [run] scenarios_dir; the paper's expert overtakes on the left only
    scenarios: tuple[str, ...] = field(default=("single_left", "multi_left"), metadata=_range())
    per_scenario: int = field(default=5, metadata=_range(1, 100_000))
    min_overtake_share: float = field(default=0.95, metadata=_range(0.0, 1.0))


@dataclass(frozen=True)
class OfflineConfig:
    # NFF process noise of the position [m^2]: large, since the filter assumes rest (Eq. 2)
    nff_Q_m2: tuple[float, ...] = field(default=(1.0, 1.0), metadata=_range(1e-9, 1e6, length=2))
    # what one unit of difference is in each clustering feature: s to the nearest object
    # (the expert only), d [m], speed_s, speed_d [m/s]
    cluster_scale: tuple[float, ...] = field(
        default=(8.0, 0.8, 1.0, 0.4), metadata=_range(1e-6, 1e6, length=4)
    )
    # GNG-U (Fritzke 1997), one vocabulary per agent; growth stops at gng_min_error (in
    # squared scaled units) or gng_max_units
    gng_max_units: int = field(default=12, metadata=_range(2, 200))
    gng_min_error: float = field(default=1.0, metadata=_range(0.0, 1e9))
    gng_lambda: int = field(default=100, metadata=_range(1, 1_000_000))
    gng_eps_b: float = field(default=0.05, metadata=_range(0.0, 1.0))
    gng_eps_n: float = field(default=0.006, metadata=_range(0.0, 1.0))
    gng_max_age: int = field(default=50, metadata=_range(1, 1_000_000_000))
    gng_alpha: float = field(default=0.5, metadata=_range(0.0, 1.0))
    gng_beta: float = field(default=0.005, metadata=_range(0.0, 1.0))
    gng_k: float = field(default=3.0, metadata=_range(0.0, 1e9))
    gng_epochs: int = field(default=3, metadata=_range(1, 10_000))


@dataclass(frozen=True)
class ProtocolConfig:
    # every learner's training: the scenarios (training seeds only), the start positions
    # cycling over them, each tried `attempts` times (an episode's time limit is its
    # scenario's aif.time_limit_s)
    scenarios: tuple[str, ...] = field(default=FAMILIES, metadata=_range())
    start_positions: int = field(default=500, metadata=_range(1, 10_000_000))
    attempts: int = field(default=10, metadata=_range(1, 10_000))
    # A^+, every learner's compass actions: forward / back change the speed by speed_step_mps,
    # left / right move across the road at lateral_mps
    speed_step_mps: float = field(default=1.0, metadata=_range(0.0, 100.0))
    lateral_mps: float = field(default=1.5, metadata=_range(0.0, 100.0))


@dataclass(frozen=True)
class OnlineConfig:
    # the Active First-Person agent (AFPParams); the protocol it trains on is [protocol]'s
    particles: int = field(default=256, metadata=_range(1, 1_000_000))
    rho: float = field(default=0.7, metadata=_range(0.0, 1.0))  # Eq. 6 threshold on ε
    eta: float = field(default=0.1, metadata=_range(0.0, 1.0))  # Eq. 8 learning rate
    gamma: float = field(default=0.9, metadata=_range(0.0, 1.0))  # Eq. 8 discount
    fe_scale_nats: float = field(default=10.0, metadata=_range(1e-9, 1e9))  # F = 1 − e^(−KL/·)
    expert_prior: float = field(default=0.9, metadata=_range(0.0, 1.0))  # initial P(a^E_m | D_m)
    # imitating A^E_m also closes the learner's lateral offset from the expert's mean position
    # in D_m at this rate [1/s]: the expert's mean lateral speed alone is open loop
    position_gain_per_s: float = field(default=1.0, metadata=_range(0.0, 100.0))
    # and closes on the nearest object at the expert's relative speed in D_m, at this rate [1/s]
    closing_gain_per_s: float = field(default=0.0, metadata=_range(0.0, 100.0))
    # and aims at where the expert was across the road given the objects' distances along it
    # (E[d | Δs] under D_m's Gaussian), blended with its mean d by this share
    gap_conditioning: float = field(default=0.0, metadata=_range(0.0, 1.0))
    # spread of the objects' velocity within a configuration
    velocity_sigma_mps: float = field(default=1.0, metadata=_range(1e-6, 100.0))
    # share of particles re-drawn from the observation each step
    injection: float = field(default=0.05, metadata=_range(0.0, 1.0))
    # floor under a configuration's spread of relative s, and of d (relative and to the edges)
    position_floor_m: tuple[float, ...] = field(
        default=(1.0, 0.3), metadata=_range(0.0, 1e3, length=2)
    )
    # typicality counts distances in units of this many standard deviations, so that an
    # observation at a configuration's usual distance is close to 1, not a coin toss
    sigma_units: float = field(default=2.0, metadata=_range(1e-6, 1e3))
    # a novel situation within this distance (in units of each feature's spread over the
    # demonstrations) of one met before is the same D^+; with one object and with two: the
    # same distance covers less of a larger space
    novel_radius: tuple[float, ...] = field(
        default=(0.3, 0.6), metadata=_range(1e-6, 1e3, length=2)
    )
    # a D^+ row moves novel_eta towards its episode's outcome, discounted by novel_gamma per
    # step back
    novel_eta: float = field(default=0.5, metadata=_range(0.0, 1.0))
    novel_gamma: float = field(default=0.99, metadata=_range(0.0, 1.0))
    # every incremental_every training episodes the D^+ met so far become configurations the
    # particle filter runs over (0: only at the end of training)
    incremental_every: int = field(default=250, metadata=_range(0, 10_000_000))
    # our extension beyond the paper (`agents.afp.preference`): the agent prefers to see its
    # vType's margins kept to every car and its body on the road; it predicts what each
    # action would show it over the next preference_horizon_s [s] (0: no preference, the
    # paper's agent) and weighs each predicted broken step by preference_weight against the
    # log-probability of the action in its row
    preference_horizon_s: float = field(default=1.0, metadata=_range(0.0, 10.0))
    preference_weight: float = field(default=4.0, metadata=_range(0.0, 1e3))
    # a row's probability counts as at least this when the preference weighs actions: at 0
    # an action the row never takes (log 0) is never chosen, even where it alone keeps the
    # margins
    preference_floor: float = field(default=0.0, metadata=_range(0.0, 1.0))
    # the agent also prefers smooth controls (`agents.afp.comfort`): its acceleration along
    # the road changing from one step to the next by no more than one compass speed step
    # does; each speed step beyond weighs comfort_weight (0: no such preference)
    comfort_weight: float = field(default=0.0, metadata=_range(0.0, 1e3))
    # an expert action's target speed is kept within this many compass speed steps of the
    # learner's speed, and speeds up by no more than that beyond holding the last step's
    # acceleration (0: as far as the expert's acceleration and the closing gain take it)
    imitation_speed_steps: float = field(default=0.0, metadata=_range(0.0, 100.0))
    # one component taken out, to measure what it is worth (python -m bench.tune
    # online.ablation ...): "none", or "uniform_rows" (no imitation prior: every row starts
    # uniform), "eq8_only" (Eq. 8 for every row, D^+ and learned ones too, no outcome
    # learning), "uniform_exploration" (a^+ drawn uniformly from A^+, not from its D^+ row),
    # "no_incremental" (the particle filter runs over the expert's configurations alone,
    # learned ones acting only when ε ≥ ρ)
    ablation: str = field(default="none", metadata=_range(choices=ABLATIONS))
    # on a two-way road, the preference over the oncoming traffic (`preference.oncoming_risk`):
    # "none" (the slow cars alone), "seen" (the nearest oncoming car seen and not yet past),
    # "phantom" (that car, or, none seen, one just beyond what the learner sees of the
    # opposite lane, coming at phantom_speed_mps), "unseen" (that car, and the cars it
    # cannot see where it believes they may be: `agents.afp.occupancy`, as the
    # demonstrations' oncoming traffic is, or, without any, at unseen_density_per_km
    # before it sees the lane, coming at phantom_speed_mps)
    oncoming_risk: str = field(
        default="none", metadata=_range(choices=("none", "seen", "phantom", "unseen"))
    )
    phantom_speed_mps: float = field(default=20.0, metadata=_range(0.0, 100.0))
    unseen_density_per_km: float = field(default=5.6, metadata=_range(0.0, 1000.0))
    occupancy_cell_m: float = field(default=5.0, metadata=_range(0.5, 100.0))
    # the epistemic term of expected free energy (with oncoming_risk "unseen"): each nat of
    # information an action is expected to give over the unseen stretch of the opposite lane,
    # seeing it within epistemic_horizon_s [s], weighs epistemic_weight against the risk
    # (0: none); it is weighed when an action would inform epistemic_threshold_nats more
    # than the one drawn
    epistemic_weight: float = field(default=0.0, metadata=_range(0.0, 1e3))
    epistemic_horizon_s: float = field(default=1.0, metadata=_range(0.2, 10.0))
    epistemic_threshold_nats: float = field(default=0.5, metadata=_range(0.0, 1e3))
    # out over the centre line, the learner prefers to keep a way back: past the cars it is
    # beside and into its lane within escape_horizon_s [s], leaving the 1 s clearance (0: not
    # judged)
    escape_horizon_s: float = field(default=0.0, metadata=_range(0.0, 60.0))
    # the time it keeps in hand beyond the 1 s clearance, for what its prediction misses [s]
    clearance_spare_s: float = field(default=0.0, metadata=_range(0.0, 10.0))
    # what the preference predicts the objects from: "delivered" (their velocities as the
    # sensors deliver them, held), "belief" (the velocities of the configurations its
    # particles are in, each weighed by its share of them: its own model's prediction)
    risk_predictor: str = field(
        default="delivered", metadata=_range(choices=("delivered", "belief"))
    )
    # which rows learn from how their episode ended (novel_eta, novel_gamma): "novel" (the
    # D^+ and learned ones; the expert's configurations' by Eq. 8 alone) or "every" (the
    # expert's too, beside Eq. 8: where the expert never showed what an action leads to, as
    # half out behind a car against oncoming traffic)
    outcome_rows: str = field(default="novel", metadata=_range(choices=("novel", "every")))
    # on a two-way road, the preference and the epistemic term predict a move out towards
    # the opposite lane stopping first with the learner's side on the centre line, where it
    # sees past the car ahead without leaving its lane, and only then on to the opposite
    # lane's centre (false: straight to the opposite lane's centre)
    line_stop: bool = field(default=False, metadata=_range())


@dataclass(frozen=True)
class BaselinesConfig:
    # trained on the [protocol] (its scenarios, budget and actions) like the AFP agent;
    # methods: any registered method the baselines stage trains (aif_sumo.methods)
    methods: tuple[str, ...] = field(default=(*LEARNERS, *DEEP_RL), metadata=_range())
    alpha: float = field(default=0.1, metadata=_range(0.0, 1.0))  # the tabular learning rate
    gamma: float = field(default=0.95, metadata=_range(0.0, 1.0))  # every learner's discount
    # every reward learner's reward: +1 overtake, -1 near miss, collision or off road, 0 timeout,
    # minus step_cost every step
    step_cost: float = field(default=0.01, metadata=_range(0.0, 1.0))
    # ε falls from 1 to epsilon_min over the first explore_share of training
    explore_share: float = field(default=0.5, metadata=_range(0.0, 1.0))
    epsilon_min: float = field(default=0.05, metadata=_range(0.0, 1.0))
    # SUMO's driver demonstrates each training scenario this many times for IRL
    irl_demos: int = field(default=20, metadata=_range(1, 100_000))
    # every irl_refit_every training episodes IRL's θ is fitted again: Adam steps of
    # irl_learning_rate, at most irl_gradient_steps, until the MaxEnt gradient's largest
    # component is below irl_tolerance; the soft values and visitation discounted by
    # irl_gamma over irl_horizon_steps (a 40 s episode at 0.2 s)
    irl_refit_every: int = field(default=500, metadata=_range(1, 10_000_000))
    irl_gradient_steps: int = field(default=50, metadata=_range(1, 100_000))
    irl_learning_rate: float = field(default=0.1, metadata=_range(0.0, 100.0))
    irl_tolerance: float = field(default=0.01, metadata=_range(0.0, 100.0))
    irl_gamma: float = field(default=1.0, metadata=_range(0.0, 1.0))
    irl_horizon_steps: int = field(default=200, metadata=_range(1, 100_000))
    # behaviour cloning's network: two ReLU layers of bc_hidden units, L2 penalty bc_l2,
    # fitted by Adam steps of bc_learning_rate over at most bc_epochs passes
    bc_hidden: int = field(default=16, metadata=_range(1, 10_000))
    bc_l2: float = field(default=1e-4, metadata=_range(0.0, 1e3))
    bc_learning_rate: float = field(default=1e-3, metadata=_range(0.0, 1.0))
    bc_epochs: int = field(default=500, metadata=_range(1, 100_000))
    # SL replays this many of its own overtakes after every episode
    sl_replays: int = field(default=4, metadata=_range(0, 10_000))
    # the margin-masked Q-learning's horizon [s] (`agents.baselines.margin_mask`): the AFP
    # agent's [online] preference_horizon_s, so that the check is the same
    margin_horizon_s: float = field(default=1.0, metadata=_range(0.0, 10.0))
    # DQN's and PPO's networks (two ReLU layers of rl_hidden units each) and Adam's step
    rl_hidden: int = field(default=64, metadata=_range(1, 10_000))
    rl_learning_rate: float = field(default=3e-4, metadata=_range(0.0, 1.0))
    # a method's own settings, from its table [baselines.<method>] (any key above but
    # methods): ((method, ((key, value), ...)), ...); `of(method)` applies them
    per_method: tuple = field(default=(), metadata=_range())

    def of(self, method: str) -> BaselinesConfig:
        """The settings `method` trains with: these, with its own table's in their place."""
        return dataclasses.replace(self, **dict(dict(self.per_method).get(method, ())))


@dataclass(frozen=True)
class EvalConfig:
    # any registered method (aif_sumo.methods)
    methods: tuple[str, ...] = field(
        default=("afp", "afp_no_preference", *LEARNERS, *DEEP_RL, "rule", "sumo"),
        metadata=_range(),
    )
    scenarios: tuple[str, ...] = field(default=FAMILIES, metadata=_range())
    episodes: int = field(default=500, metadata=_range(1, 10_000_000))  # seeds each
    # the seeds a method that trains nothing (the rule, SUMO's driver) plays, so that its row
    # has as many episodes as a trained method's over its training runs; 0: `episodes`
    untrained_episodes: int = field(default=0, metadata=_range(0, 10_000_000))
    # the seeds played (`seeds.SPLITS`): "test" to report; "validation" to choose on
    split: str = field(default="test", metadata=_range(choices=("test", "validation")))
    # the frozen AFP agent draws from a learned D^+ row as P(a | D^+)^afp_precision: 1 is the
    # training's draw (it collides), the greedy choice gets stuck behind the objects (it
    # times out); chosen on held-out training seeds (`python -m bench.precision`)
    afp_precision: float = field(default=4.0, metadata=_range(0.0, 1e3))
    # the frozen AFP agent's own preferences and belief, beyond those it trained with: it
    # prefers to see what the expert saw (`AFPAgent.unlike_expert`: where what an action is
    # predicted to show at the preference horizon lies beyond afp_expert_units standard
    # deviations of every expert configuration, each action weighs half its squared
    # distance beyond them, times afp_expert_weight [nats]; 0: no such preference), and,
    # with [online] oncoming_risk "unseen", it remembers an oncoming car it has seen where
    # it would be at the speed it was seen at, once a vehicle hides it again
    # (`Lookout.remembered`; false: forgotten, its stretch back at the traffic's density)
    afp_expert_weight: float = field(default=0.0, metadata=_range(0.0, 1e3))
    afp_expert_units: float = field(default=3.0, metadata=_range(0.5, 100.0))
    afp_remember_seen: bool = field(default=False, metadata=_range())
    # the world's sensor at test (`sensing`): noise variances along s and d [m^2], and the
    # share of steps that deliver nothing; unset ([]), each scenario's own (aif.sensor.*,
    # else [sensor] R_m2). What a learner assumes of its sensor stays in its model.
    sensor_R_m2: tuple[float, ...] = field(
        default=(), metadata=_range(0.0, 100.0, length=2, unset_ok=True)
    )
    sensor_drop: float = field(default=0.0, metadata=_range(0.0, 0.99))


@dataclass(frozen=True)
class AdaptConfig:
    # the held-out families (in [run] scenarios_dir) each training run of the run continued
    # from ([run] continue_from) learns on, a new adaptation from its models per family;
    # each is also learned from scratch with the same budget, the reference
    families: tuple[str, ...] = field(default=(), metadata=_range(unset_ok=True))
    # learners whose agent `learns_on` in the training loop (AFP, the tabular ones but IRL)
    methods: tuple[str, ...] = field(
        default=("afp", "qlearning", "self_learning", "qlearning_masked"), metadata=_range()
    )
    # adaptation episodes at which a frozen copy is tested, rising from 0; the last is the
    # budget (the training draws from the family's training seeds)
    checkpoints: tuple[int, ...] = field(
        default=(0, 25, 50, 100, 250), metadata=_range(0, 1_000_000)
    )
    episodes: int = field(default=50, metadata=_range(1, 100_000))  # seeds per checkpoint
    # after the last checkpoint, the seeds played on each row of the run continued from
    # ([eval] scenarios of its object count), as before any adaptation: forgetting
    forgetting_episodes: int = field(default=50, metadata=_range(1, 100_000))
    split: str = field(default="test", metadata=_range(choices=("test", "validation")))


@dataclass(frozen=True)
class Config:
    run: RunConfig = RunConfig()
    sensor: SensorConfig = SensorConfig()
    demos: DemosConfig = DemosConfig()
    protocol: ProtocolConfig = ProtocolConfig()
    offline: OfflineConfig = OfflineConfig()
    online: OnlineConfig = OnlineConfig()
    baselines: BaselinesConfig = BaselinesConfig()
    eval: EvalConfig = EvalConfig()
    adapt: AdaptConfig = AdaptConfig()
    path: str = ""

    def for_method(self, method: str) -> Config:
        """This config as the baselines stage trains `method` with: its [baselines.<method>]
        settings in place of the shared ones."""
        return dataclasses.replace(self, baselines=self.baselines.of(method))

    @property
    def run_dir(self) -> Path:
        return Path(self.run.results_dir) / self.run.name

    @property
    def models_dir(self) -> Path:
        """The run folder the trained models are in: this run's, or that of `models_of`."""
        return _loaded(self.run.models_of).run_dir if self.run.models_of else self.run_dir

    @property
    def continued(self) -> Config | None:
        """The config of the run whose models this one learns on from (`continue_from`)."""
        return _loaded(self.run.continue_from) if self.run.continue_from else None

    def to_toml(self) -> str:
        """Every table of the config as TOML, defaults included (`load_config` reads it back
        as this config)."""
        lines = []
        for section in dataclasses.fields(self):
            if section.name == "path":
                continue
            table = dataclasses.asdict(getattr(self, section.name))
            own = [(f"{section.name}.{m}", pairs) for m, pairs in table.pop("per_method", ())]
            for name, values in [(section.name, table.items()), *own]:
                lines.append(f"[{name}]")
                for key, value in values:
                    value = list(value) if isinstance(value, tuple) else value
                    lines.append(f"{key} = {json.dumps(value)}")  # JSON's scalars, lists: TOML's
                lines.append("")
        return "\n".join(lines)

    def section_hash(self, *sections: str) -> str:
        """A stable hash of the named tables, for manifests and Parquet metadata."""
        data = {s: dataclasses.asdict(getattr(self, s)) for s in sections}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def load_config(path: str | Path) -> Config:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: config file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: a folder, expected a TOML config file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file, expected a TOML config file") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})") from None
    sections = {f.name: type(f.default) for f in dataclasses.fields(Config) if f.name != "path"}
    built = {}
    for name, table in raw.items():
        if name not in sections:
            raise InputError(
                f"{path}: unknown table [{name}] (expected one of: {', '.join(sections)})"
            )
        if not isinstance(table, dict):
            raise InputError(f"{path}: [{name}] must be a table")
        built[name] = _build(path, name, sections[name], table)
    if raw.get("eval", {}).get("sensor_drop") and not raw["eval"].get("sensor_R_m2"):
        raise InputError(
            f"{path}: [eval] sensor_drop needs [eval] sensor_R_m2 beside it "
            "(the world's sensor at test is set whole, or left to the scenarios)"
        )
    online = built.get("online")
    if online and online.oncoming_risk == "unseen" and not online.escape_horizon_s:
        raise InputError(
            f"{path}: [online] oncoming_risk = 'unseen' judges the cars it cannot see by the "
            "way back: expected escape_horizon_s > 0"
        )
    models_of = built["run"].models_of if "run" in built else ""
    settings_of = built["run"].settings_of if "run" in built else ""
    if settings_of and (models_of or built["run"].continue_from):
        raise InputError(
            f"{path}: [run] settings_of = {settings_of!r}, and models_of or continue_from: "
            "those bring their run's settings already"
        )
    if models_of:  # the trained run's tables stand for its models: none may be set here
        for name in TRAINED_TABLES:
            if name in built:
                raise InputError(
                    f"{path}: [{name}] is set, but [run] models_of = {models_of!r} "
                    f"plays that run's models: [{name}] is its config's"
                )
        for key in FROZEN_AFP_KEYS:
            if key in raw.get("eval", {}):
                raise InputError(
                    f"{path}: [eval] {key} is set, but [run] models_of = "
                    f"{models_of!r} plays that run's models: it is its config's"
                )
        trained = _trained_run(path, "models_of", models_of, built["run"].training_seeds)
        built.update({name: getattr(trained, name) for name in TRAINED_TABLES})
        # the frozen AFP agent's settings were chosen with its models
        built["eval"] = dataclasses.replace(
            built.get("eval", EvalConfig()),
            **{key: getattr(trained.eval, key) for key in FROZEN_AFP_KEYS},
        )
    if settings_of:
        source = _config_of(path, "settings_of", settings_of)
        for name in SETTINGS_TABLES:
            built[name] = _over(getattr(source, name), built.get(name), raw.get(name, {}))
        taken = {
            k: getattr(source.eval, k) for k in FROZEN_AFP_KEYS if k not in raw.get("eval", {})
        }
        built["eval"] = dataclasses.replace(built.get("eval", EvalConfig()), **taken)
    continue_from = built["run"].continue_from if "run" in built else ""
    if continue_from:
        if models_of:
            raise InputError(
                f"{path}: [run] continue_from = {continue_from!r}, and models_of = "
                f"{models_of!r}: a run learns on from another's models or plays "
                "them as they are, not both"
            )
        trained = _trained_run(path, "continue_from", continue_from, built["run"].training_seeds)
        for name in TRAINED_TABLES:
            built[name] = _over(getattr(trained, name), built.get(name), raw.get(name, {}))
        # the frozen agent's settings were chosen with the models learned on
        taken = {
            k: getattr(trained.eval, k) for k in FROZEN_AFP_KEYS if k not in raw.get("eval", {})
        }
        built["eval"] = dataclasses.replace(built.get("eval", EvalConfig()), **taken)
    checkpoints = built["adapt"].checkpoints if "adapt" in built else (0,)
    if checkpoints[0] != 0 or list(checkpoints) != sorted(set(checkpoints)):
        raise InputError(
            f"{path}: [adapt] checkpoints = {list(checkpoints)}: expected "
            "episode counts rising from 0"
        )
    return Config(**built, path=str(path))


def _config_of(path, key: str, source: str) -> Config:
    """The config `[run] key = source` names."""
    if not Path(source).is_file():
        raise InputError(
            f"{path}: [run] {key} = {source!r}: no such config file (a path from the folder "
            "the command runs in)"
        )
    return load_config(source)


def _trained_run(path, key: str, source: str, runs: int) -> Config:
    """The config `[run] key = source` names: a run that trains `runs` runs or more."""
    where = f"{path}: [run] {key} = {source!r}"
    trained = _config_of(path, key, source)
    if trained.run.models_of:
        raise InputError(
            f"{where}, which plays the models of {trained.run.models_of!r} itself: name that one"
        )
    if runs > trained.run.training_seeds:
        raise InputError(
            f"{path}: [run] training_seeds = {runs}, but {source} trains "
            f"{trained.run.training_seeds} run(s)"
        )
    return trained


def _over(trained, here, raw: dict):
    """A table of the run this one builds on (continue_from, settings_of), with the keys
    this config sets (`raw`, built as `here`) over it; a method's own table
    [baselines.<method>] key by key too."""
    if here is None:
        return trained
    changes = {k: getattr(here, k) for k, v in raw.items() if not isinstance(v, dict)}
    if any(isinstance(v, dict) for v in raw.values()):
        own = {m: dict(kv) for m, kv in trained.per_method}
        for m, kv in here.per_method:
            own.setdefault(m, {}).update(kv)
        changes["per_method"] = tuple((m, tuple(kv.items())) for m, kv in own.items())
    return dataclasses.replace(trained, **changes)


# what a run's trained models were made with, which a run playing them (models_of) takes over
# the frozen AFP agent's [eval] settings: its run's, as its trained tables are
FROZEN_AFP_KEYS = ("afp_precision", "afp_expert_weight", "afp_expert_units", "afp_remember_seen")
TRAINED_TABLES = ("sensor", "demos", "protocol", "offline", "online", "baselines")
# the learners' settings, which a run training the same learners on other roads (settings_of)
# takes over
SETTINGS_TABLES = ("sensor", "offline", "online", "baselines")


# keys that an earlier config set in another table: where each one is now
MOVED = {
    "online": {
        k: "protocol"
        for k in ("scenarios", "start_positions", "attempts", "speed_step_mps", "lateral_mps")
    }
}


@functools.cache
def _loaded(path: str) -> Config:
    """The config another names (`models_of`, `continue_from`), read once."""
    return load_config(path)


def _build(path: Path, section: str, cls: type, table: dict, own: bool = False):
    """The table's dataclass; a method's own table ([baselines.<method>]: `own`) may set
    every key but `methods` and holds no tables itself."""
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name != "per_method"}
    if own:
        del fields["methods"]
    hints = typing.get_type_hints(cls)
    values, per_method = {}, []
    for key, value in table.items():
        if isinstance(value, dict) and not own and cls is BaselinesConfig:
            if key not in BASELINES:
                raise InputError(
                    f"{path}: unknown table [{section}.{key}] (expected one of: "
                    f"{', '.join(f'{section}.{m}' for m in BASELINES)})"
                )
            mine = _build(path, f"{section}.{key}", cls, value, own=True)
            per_method.append((key, tuple((k, getattr(mine, k)) for k in value)))
            continue
        if key in MOVED.get(section, ()):
            raise InputError(
                f"{path}: [{section}] {key} has moved to [{MOVED[section][key]}] "
                f"(the protocol every learner trains on): set it there"
            )
        if key not in fields:
            raise InputError(
                f"{path}: unknown key [{section}] {key} (expected one of: {', '.join(fields)})"
            )
        values[key] = _check(f"{path}: [{section}] {key}", value, hints[key], fields[key].metadata)
    if per_method:
        values["per_method"] = tuple(per_method)
    return cls(**values)


def _check(where: str, value, hint, rules):
    origin = typing.get_origin(hint)
    if origin is tuple:
        (item,) = {a for a in typing.get_args(hint) if a is not Ellipsis}
        if not isinstance(value, list):
            raise InputError(f"{where} = {value!r}: expected a list of {item.__name__}")
        if not value and rules["unset_ok"]:
            return ()
        if rules["length"] is not None and len(value) != rules["length"]:
            raise InputError(f"{where} = {value!r}: expected {rules['length']} values")
        if not value:
            raise InputError(f"{where} = []: expected at least one value")
        return tuple(_check(where, v, item, rules) for v in value)
    if isinstance(hint, types.UnionType):
        raise TypeError(f"unsupported config type {hint}")
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, hint) or isinstance(value, bool) and hint is not bool:
        raise InputError(f"{where} = {value!r}: expected {hint.__name__}")
    lo, hi, choices = rules["lo"], rules["hi"], rules["choices"]
    if choices is not None and value not in choices:
        raise InputError(f"{where} = {value!r}: expected one of {', '.join(choices)}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise InputError(f"{where} = {value!r}: expected a value in [{lo}, {hi}]")
    return value
