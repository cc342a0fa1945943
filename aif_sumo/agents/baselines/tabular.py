"""What the tabular baselines share: a discretised relative state, a Q-table over the 8
compass actions and every agent's contract (`agents.base.Agent`).

The state is what the AFP agent sees, in bins: per object its offset from the learner
along the road (Δs) and across it (Δd), then the learner's own room to the right and left
edges of the lanes a pass takes (`observation.passing_room`) in sublanes and its speed; on a
two-way road, the time until the nearest oncoming car it sees would meet it and how far
ahead it sees the opposite lane. Rewards are every learner's (`rollout.TERMINAL_REWARD`):
+1 for an overtake, −1 for a near miss, a collision or leaving the road, nothing for a
timeout, and a small cost per step (README, "The baselines").
"""

from __future__ import annotations

import dataclasses
from bisect import bisect_left
from dataclasses import dataclass, field

import numpy as np

from aif_sumo import observation, store
from aif_sumo.agents import compass
from aif_sumo.agents.afp.qtable import greedy
from aif_sumo.agents.base import LastDelivered
from aif_sumo.config import Config
from aif_sumo.rollout import TERMINAL_REWARD
from aif_sumo.sim import VehicleState, safety

# bin edges: Δs object − learner [m], Δd [m] (a lane is 3.2 m), the learner's room to each
# edge [m of a reference lane], its speed [m/s]
DS_EDGES = (-15.0, -8.0, -3.0, 3.0, 8.0, 15.0, 25.0, 40.0)
DD_EDGES = (-4.0, -2.4, -0.8, 0.8, 2.4, 4.0)
SUBLANE_M = 0.8
ROOM_BINS = int(observation.ROOM_LANES * observation.REFERENCE_LANE_M / SUBLANE_M) + 1
SPEED_EDGES = (6.0, 9.0, 12.0)
# on a two-way road: the time until the nearest oncoming car seen would meet the learner [s]
# (a pass takes about 5-10 s, and the return 1 s of clearance), how far it sees [m]
MEET_EDGES_S = (3.0, 6.0, 9.0, 12.0, 16.0)
SIGHT_EDGES_M = (100.0, 200.0, 300.0)
# 2: params hold IRL's and SL's settings too; 3: IRL's gamma, tolerance; 4: the state holds
# the room on both sides, not the sublane; 5: an npz, not JSON; 6: the room of the lanes a
# pass takes and, on a two-way road, the oncoming car's time to meet and the sight
SCHEMA_VERSION = 6


def discretise(
    me: VehicleState, objects: list[VehicleState], oncoming: list[VehicleState] | None = None
) -> tuple[int, ...]:
    """The state key: (Δs bin, Δd bin) per object, then the learner's room to the right and
    left edges of the lanes a pass takes (`observation.passing_room`) in sublanes (the two
    tell its sublane in those lanes) and its speed bin; `oncoming`, the oncoming cars seen
    on a two-way road (None: a one-way road), adds the bins of the time to meet the one the
    observation vector shows (`observation.nearest_oncoming`) and of the sight."""
    key = []
    for o in objects:
        key += [
            bisect_left(DS_EDGES, o.s - me.s),
            bisect_left(DD_EDGES, o.d - me.d),
        ]
    right, left = observation.passing_room(me, objects)
    key += [int(right // SUBLANE_M), int(left // SUBLANE_M), bisect_left(SPEED_EDGES, me.speed_s)]
    if oncoming is not None:
        meet_s = meeting_s(me, observation.nearest_oncoming(me, oncoming))
        key += [
            bisect_left(MEET_EDGES_S, meet_s),
            bisect_left(SIGHT_EDGES_M, observation.sight_m(me)),
        ]
    return tuple(key)


def meeting_s(me: VehicleState, o: VehicleState | None) -> float:
    """The time until oncoming car `o` meets `me` (`safety.oncoming_time_gap_s`): 0 once it
    is alongside, inf for none."""
    if o is None:
        return float("inf")
    return safety.oncoming_time_gap_s(me, [o]) if o.s > me.s else 0.0


def bins(n_objects: int, two_way: bool = False) -> list[int]:
    """How many bins each part of `discretise`'s key has."""
    own = [ROOM_BINS, ROOM_BINS, len(SPEED_EDGES) + 1]
    oncoming = [len(MEET_EDGES_S) + 1, len(SIGHT_EDGES_M) + 1] if two_way else []
    return [len(DS_EDGES) + 1, len(DD_EDGES) + 1] * n_objects + own + oncoming


def state_of(states: dict[str, VehicleState], learner: str, objects: list[str]) -> tuple:
    """`discretise` of the learner in `states` with the objects named in `objects` and, on
    a two-way road, the oncoming cars in `states`."""
    me = states[learner]
    two_way = observation.two_way(me)
    oncoming = [v for v in states.values() if v.role == "oncoming"] if two_way else None
    return discretise(me, [states[o] for o in objects], oncoming)


@dataclass(frozen=True)
class TabularParams:
    """The baselines' settings, as [baselines] sets them (the compass actions as [protocol]
    sets them for every learner): what each one means and its default are in
    `config.BaselinesConfig`."""

    alpha: float  # learning rate
    gamma: float  # discount
    step_cost: float
    speed_step_mps: float
    lateral_mps: float
    irl_refit_every: int
    irl_gradient_steps: int
    irl_learning_rate: float
    irl_tolerance: float
    irl_gamma: float
    irl_horizon_steps: int
    sl_replays: int
    # the margin mask's horizon [s] (`margin_mask`; 0 elsewhere): a field with a default, so
    # a model file made before it loads as it was
    margin_horizon_s: float = 0.0

    @classmethod
    def from_config(cls, config: Config) -> TabularParams:
        b, o = config.baselines, config.protocol
        names = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in dataclasses.asdict(b).items() if k in names}
        return cls(**values, speed_step_mps=o.speed_step_mps, lateral_mps=o.lateral_mps)


@dataclass
class EpisodeLog:
    """One episode as the learner saw it: its state keys, actions and whether each explored."""

    states: list[tuple[int, ...]] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    explored: list[bool] = field(default_factory=list)


class TabularAgent(LastDelivered):
    """A Q-table over discretised states and the 8 compass directions, acting ε-greedily.

    Subclasses say how it learns (`_learn`, `_learn_episode`); a frozen agent (test time)
    acts greedily. States never met at training time act as an all-zero row: ties broken at
    random."""

    method = "tabular"
    demonstrated = False  # True: it watches SUMO's driver before training (`add_demonstration`)
    learns_on = True  # its table is all it learned

    def __init__(self, n_objects: int, params: TabularParams, frozen: bool = False):
        self.n_objects = n_objects
        self.params = params
        self.frozen = frozen
        self.epsilon = 0.0  # set per episode by the trainer
        self.Q: dict[tuple[int, ...], np.ndarray] = {}

    @classmethod
    def new(cls, config: Config, n_objects: int) -> TabularAgent:
        """A fresh learner, as [baselines] sets it."""
        return cls(n_objects, TabularParams.from_config(config))

    @classmethod
    def continued(cls, path, config: Config, n_objects: int) -> TabularAgent:
        """A learner as [baselines] sets it, starting from the table saved at `path`."""
        agent = cls.new(config, n_objects)
        agent.Q = cls.load(path).Q
        return agent

    def row(self, state: tuple[int, ...]) -> np.ndarray:
        if state not in self.Q:
            if self.frozen:
                return np.zeros(len(compass.COMPASS))
            self.Q[state] = np.zeros(len(compass.COMPASS))
        return self.Q[state]

    # --- an episode ----------------------------------------------------------------------

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        super().begin(learner, objects, rng)
        self.log = EpisodeLog()

    def observe(self, states: dict[str, VehicleState] | None) -> None:
        super().observe(states)
        self.state = state_of(self.seen, self.learner, self.objects)

    def learn(self, outcome: str | None = None) -> None:
        """The step's update on the last (state, action), with the step cost; at the end,
        the terminal one and the episode's (a SUMO failure, "error", is not learned)."""
        if not self.log.states:
            return
        if outcome is None:
            self._learn(
                self.log.states[-1], self.log.actions[-1], -self.params.step_cost, self.state
            )
        elif outcome != "error":
            reward = TERMINAL_REWARD[outcome] - self.params.step_cost
            self._learn(self.log.states[-1], self.log.actions[-1], reward, None)
            self._learn_episode(outcome)

    def allowed(self) -> np.ndarray | None:
        """The actions it may take this step (`margin_mask`); None: every one."""
        return None

    def decide(self) -> tuple[float, float]:
        explore = not self.frozen and self.rng.random() < self.epsilon
        q = self.row(self.state)
        allowed = self.allowed()
        if allowed is not None:  # explore among the allowed, or the best of them
            a = (
                int(allowed[self.rng.integers(len(allowed))])
                if explore
                else int(allowed[greedy(q[allowed], self.rng)])
            )
        elif explore:
            a = int(self.rng.integers(len(q)))
        else:
            a = greedy(q, self.rng)
        self.log.states.append(self.state)
        self.log.actions.append(a)
        self.log.explored.append(explore)
        p = self.params
        return compass.velocity(a, self.seen[self.learner].speed_s, p.speed_step_mps, p.lateral_mps)

    # --- learning: Q-learning by default -------------------------------------------------

    def _learn(self, state, action: int, reward: float, next_state) -> None:
        """One Q-learning update; next_state None ends the episode."""
        p = self.params
        target = reward if next_state is None else reward + p.gamma * self.row(next_state).max()
        q = self.row(state)
        q[action] += p.alpha * (target - q[action])

    def _learn_episode(self, outcome: str) -> None:
        """After the episode's last update; nothing by default."""

    def end_training(self) -> None:
        """After the last training episode, before the agent is saved; nothing by default."""

    # --- files ---------------------------------------------------------------------------

    def save(self, path) -> None:
        keys = sorted(self.Q)
        store.write_model(
            path,
            self.method,
            SCHEMA_VERSION,
            {
                "n_objects": self.n_objects,
                "params": self.params.__dict__,
                "states": np.array(keys, dtype=np.int64),
                "q": np.array([self.Q[k] for k in keys]),
            },
        )

    @classmethod
    def load(cls, path, config: Config | None = None, n_objects: int | None = None):
        """The saved agent, frozen (it holds its own settings)."""
        data = store.read_model(path, cls.method, SCHEMA_VERSION, stage="baselines")
        agent = cls(data["n_objects"], TabularParams(**data["params"]), frozen=True)
        agent.Q = dict(zip(map(tuple, data["states"].tolist()), data["q"], strict=True))
        return agent
