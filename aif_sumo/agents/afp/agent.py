"""The Active First-Person agent (paper §2.2) driving the learner car.

Each decision step:
1. observe the objects relative to itself as its sensors deliver them (`sensing`: the
   noise is the world's, R the agent's belief of it), through one NFF per object (the
   generalized observation Z̃: relative positions and velocities) and its room to both road
   edges (`observation.room`); a step the sensors deliver nothing, the filters predict
   (`act_on_prediction`);
2. run the particle filter over configurations (`particle_filter`) and measure the
   abnormality (Eq. 5, `abnormality`): α_k, ε_k = 1 − α_k and the active configuration D̊_k;
3. measure the free energy F_k of the last action (Eq. 7, `free_energy`) and update the
   Q-table entry of the last (configuration, action) by Eq. 8 (`qtable`);
4. act by Eq. 6: if ε_k < ρ exploit argmax_a P(a | D̊_k) over A = A^E ∪ A^+, else explore a
   compass direction of A^+ and record the novel pair (D^+, a^+) — D^+ the novel situation
   the observation falls in, or a new one.

Our reading where Eq. 8 alone does not learn (see the README): Eq. 8 rewards how well an
action predicted, not where it led, and bootstraps on max P, which is 1/8 in any fresh D^+
row whatever it is worth. So Eq. 8 updates the expert's configurations' rows, and a D^+ row
learns from how its episode ended: at the end, every pair (D^+_k, a_k) of the episode moves
P(a_k | D^+_k) a share `novel_eta` towards (1 − F_T) γ⁺^(T−1−k), F_T the prior preference's
score of the outcome. Exploring in a D^+ draws a^+ from its row, so what was learned there
guides the next visit. Every `incremental_every` episodes, and at the end of training, every
D^+ becomes a configuration (`incremental`) and joins the dictionary the particle filter runs
over: a learned situation is then normal, exploited from its row (which goes on learning from
outcomes), and only what neither the expert nor the agent has met is explored. A frozen
agent acts on a situation abnormal for every configuration in the nearest learned one, its
row drawn from with the test's action precision (`AFPParams.action_precision`).

The agent keeps every agent's contract (`agents.base.Agent`): `observe` perceives (1) and
infers (2, and which row to act from), `learn` is step 3 and the episode's end, `decide` is
step 4; the training loop calls `learn` between them. A frozen agent (test time, `load`) is
one nobody calls `learn` on: no Q-table change, no new or moved configuration, no
transition counted.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from aif_sumo import observation
from aif_sumo.agents import compass
from aif_sumo.agents.afp import abnormality, comfort, free_energy, perception, preference
from aif_sumo.agents.afp.imitation import Imitation
from aif_sumo.agents.afp.incremental import Experience, incremental_learning, learned_model
from aif_sumo.agents.afp.lookout import Lookout
from aif_sumo.agents.afp.model import AFPModel
from aif_sumo.agents.afp.novel import NovelSituations
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.agents.afp.particle_filter import ParticleFilter, observation_indices
from aif_sumo.agents.afp.qtable import QTable
from aif_sumo.agents.base import Agent
from aif_sumo.agents.compass import COMPASS
from aif_sumo.config import Config
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS
from aif_sumo.models.nff import NullForceFilter
from aif_sumo.models.situation import offline_models
from aif_sumo.sim import VehicleState, safety


@dataclass(frozen=True)
class Belief:
    """What one step infers: the active configuration D̊_k, α_k and ε_k = 1 − α_k (Eq. 5),
    and the free energy F_k of the last action (Eq. 7; 0 at the first estimate)."""

    active: int
    alpha: float
    epsilon: float
    free_energy: float


@dataclass(frozen=True)
class Inference:
    """What `observe` inferred, for `learn` and `decide`: the belief, the Q-table row to act
    from and whether it explores (Eq. 6's test), at the generalized observation z̃ (the
    particles' mean when the sensors delivered nothing: `observed` False)."""

    me: VehicleState  # the learner as the sensors last delivered it
    z_tilde: np.ndarray
    # z̃ with the objects moving at the velocities the sensors last delivered: what the
    # preference predicts from (`preference.moving_as_delivered`)
    seen: np.ndarray
    stops: np.ndarray  # how far across the learner's move can go each way (`lane_stops`)
    belief: Belief
    row: int
    explore: bool
    observed: bool
    # on a two-way road, the oncoming car the preference weighs (`AFPAgent.slot`): (its Δs,
    # Δd and velocity, the sums of the cars' half lengths and half widths); None: none
    oncoming: tuple | None = None
    # risk_predictor "belief": (share, z̃ with the objects moving as in that configuration)
    # per configuration its particles are in, in place of `seen` for the slow cars' risk
    believed: tuple = ()


@dataclass(frozen=True)
class StepRecord:
    """One decision; the first step of an episode ("start") has no estimates (None)."""

    configuration: int
    action: str
    mode: str  # "explore" | "exploit" | "start"
    alpha: float | None
    epsilon: float | None
    free_energy: float | None
    reward: float | None


HOLD = StepRecord(-1, "hold", "start", None, None, None, None)
# a predicted risk this small breaks no preference (the unseen cars' probabilities are never
# quite 0; the count of broken steps is a whole number)
NO_RISK = 0.05


@njit(cache=True)
def _assess(z, z_tilde, predicted, configuration, log_weight, pi_mean, pi_cov, R_obs, scale):
    """(D̊_k, the KL of Eq. 7, Eq. 5's cosine) from a filter step, in one compiled call: the
    active configuration is that of the particle of highest weight (the first of equals)."""
    best = np.argmax(log_weight)
    kl = free_energy.kl_from_observation(z, R_obs, pi_mean, pi_cov)
    cos = abnormality.cosine_similarity(z_tilde, predicted[best : best + 1], scale)[0]
    return configuration[best], kl, cos


class AFPAgent(Agent):
    learns_on = True  # from its model: configurations, counts and rows (`stages.online`)

    def __init__(self, model: AFPModel, params: AFPParams, frozen: bool = False):
        self.model = model
        self.offline = model  # what incremental learning adds to: the model it started from
        self.params = params
        self.frozen = frozen
        self.configs = model.configurations(params)
        self.q = QTable(model.q)
        self.R_m2 = np.asarray(model.R_m2, dtype=float)  # what the agent assumes of its sensor
        M, n = model.n_offline, model.n_objects
        self.imitation = Imitation(
            model.expert_actions, model.mean[:M], model.cov[:M], n, model.dt_s, params
        )
        # relative positions carry the noise of two sensors, the edges that of one
        self.R_obs = np.concatenate([np.tile(2 * self.R_m2, n), [self.R_m2[1]] * EDGE_DIMS])
        self.novel = NovelSituations(
            observation_indices(n), model.scale, params.novel_radius, model.mean[model.n_offline :]
        )
        self.experience = Experience()
        # what the expert saw (expert_weight): its configurations over positions and speeds
        self._expert = preference.expert_prior(
            model.mean[:M], model.cov[:M], n, params.floor(n), params.speed_step_mps
        )
        self.episodes = 0
        self._nff_gains: list[np.ndarray] = []  # shared by every episode's NFFs
        p = params
        self.pf = ParticleFilter(
            p.particles,
            n,
            model.dt_s,
            self.R_obs,
            p.velocity_sigma_mps,
            p.injection,
            np.random.default_rng(0),
        )  # rng: set per episode

    @classmethod
    def load(cls, path, config: Config, n_objects: int) -> AFPAgent:
        """The trained agent, frozen, as [eval] afp_* set it (`AFPParams.frozen`): acting on
        a situation new to it with the test's action precision."""
        params = AFPParams.from_config(config, n_objects).frozen(config)
        return cls(AFPModel.load(path), params, frozen=True)

    @classmethod
    def new(cls, config: Config, n_objects: int) -> AFPAgent:
        """A fresh learner as [online] sets it, from the offline model of its run (of the run
        it continues from, whose demonstrations it has: `[run] continue_from`)."""
        params = AFPParams.from_config(config, n_objects)
        situation = offline_models((config.continued or config).run_dir)[n_objects]
        return cls(AFPModel.from_situation(situation, params.imitation_prior), params)

    def save(self, path) -> None:
        """Its model as its training has made it so far: incremental learning over what it
        has met (`AFPModel.load` reads it; training goes on unchanged)."""
        incremental_learning(self).save(path)

    @classmethod
    def continued(cls, path, config: Config, n_objects: int) -> AFPAgent:
        """A learner set as [online] says, starting from the model file `path`: its
        configurations, transition counts and rows; what it meets anew becomes D^+ and then
        configurations past those it learned before (`incremental.learned_model`)."""
        return cls(AFPModel.load(path), AFPParams.from_config(config, n_objects))

    # --- actions ---------------------------------------------------------------------------

    @property
    def preferring(self) -> bool:
        """Whether it weighs actions by its preferences over observations (`prefer`)."""
        return self.params.preference_horizon_s > 0 or self.params.comfort_weight > 0

    @property
    def n_actions(self) -> int:
        return self.model.n_offline + len(COMPASS)

    def action_name(self, a: int) -> str:
        return f"E{a}" if a < self.model.n_offline else COMPASS[a - self.model.n_offline]

    def velocity(
        self,
        a: int,
        speed_mps: float,
        room: tuple[float, float],
        z_tilde: np.ndarray | None = None,
        lane_width_m: float = observation.REFERENCE_LANE_M,
        last_accel_s: float = 0.0,
    ):
        """The target road-frame velocity (speed_s, speed_d) [m/s] of action a at the current
        speed and room to the road's edges, the last step's acceleration along the road
        `last_accel_s`: the expert's (`Imitation.velocity`) or a compass direction."""
        if a < self.model.n_offline:
            return self.imitation.velocity(a, speed_mps, room, z_tilde, lane_width_m, last_accel_s)
        p = self.params
        return compass.velocity(
            a - self.model.n_offline, speed_mps, p.speed_step_mps, p.lateral_mps
        )

    # --- an episode --------------------------------------------------------------------------

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        """Start an episode; `rng` drives the particles and exploration."""
        super().begin(learner, objects, rng)
        self.pf.rng = rng
        self.nff: NullForceFilter | None = None
        self.last: tuple[int, int] | None = None  # (D̊_{k−1}, a_{k−1})
        self.last_velocity = (0.0, 0.0)
        self.records: list[StepRecord] = []
        # (decision, row, action) of the pairs that learn the episode's outcome
        self.outcome_pairs: list[tuple[int, int, int]] = []
        self.terminal_free_energy: float | None = None
        self._unseen = 0  # steps since the sensors last delivered
        self._filtering = False  # the particle filter has its first estimate of the episode
        self._me: VehicleState | None = None  # the learner as the sensors last delivered it
        self._closing: np.ndarray | None = None  # and the objects' relative velocities
        self._stops: np.ndarray | None = None  # and its `preference.lane_stops`
        self._oncoming: tuple | None = None  # and the oncoming car it weighs (`slot`)
        self._ahead: list[VehicleState] = []  # and the objects, as delivered
        # what it believes of the opposite lane and the oncoming cars it cannot see there
        self.lookout = Lookout(self.params, self.model.oncoming, self.model.dt_s)
        self.now: Inference | None = None  # None: nothing to act on yet (hold)
        self._bodies: tuple | None = None  # the cars' sizes and margins (`preference.risk`)
        self._accel_s = 0.0  # the last step's acceleration along the road (`comfort`)

    def observe(self, states: dict[str, VehicleState] | None) -> None:
        """Steps 1 and 2: perceive, infer the situation and choose the Q-table row to act
        from. `states` None: the sensors delivered nothing (`predict`). The first step has
        no velocity estimate yet: the agent holds its speed and lane."""
        if states is None:
            self.now = self.predict()
            return
        self._me = me = states[self.learner]
        self._closing = preference.relative_velocities(me, [states[o] for o in self.objects])
        self._stops = preference.lane_stops(me, self.params.line_stop)
        self._ahead = [states[o] for o in self.objects]
        if self.params.oncoming_risk == "unseen" and observation.two_way(me):
            since_s = self.model.dt_s * (1 + self._unseen)  # the steps since the last delivered
            self.lookout.look(me, states, self._ahead, self._stops, since_s)
        self._oncoming = self.slot(me, states)
        first = self.nff is None
        if first:
            self._bodies = preference.bodies(me, [states[o] for o in self.objects])
        z, z_tilde = self.perceive(states)
        self._unseen = 0
        if first:
            self.now, self.last_velocity = None, (me.speed_s, 0.0)
            return
        belief = self.infer_states(z, z_tilde)
        row, explore = self.infer_policy(belief, z_tilde)
        self.now = self._inference(z_tilde, belief, row, explore, observed=True)

    def predict(self) -> Inference | None:
        """A step the sensors delivered nothing: the filters predict and the agent acts on
        the prediction, from the configuration its particles are in. Nothing is learned
        (Eq. 7 and 8 need an observation), and abnormality is the prediction's typicality
        alone (there is no observation to differ from it). Lost before the filter's first
        estimate: None (hold as at the start)."""
        if not self._filtering:
            return None
        self._unseen += 1
        fs = self.pf.predict(self.last_velocity, self.configs)
        z_tilde = self.pf.x.mean(axis=0)
        active = int(fs.configuration[np.argmax(fs.log_weight)])
        alpha = abnormality.alpha(1.0, self.configs.typicality(z_tilde)[active])
        belief = Belief(active, alpha, 1.0 - alpha, 0.0)
        # no new D^+: one made here would have no observation to learn a configuration from
        row, explore = self.infer_policy(belief, z_tilde, grow=False)
        # its speed, lane and the objects' velocities as last delivered, the room as the
        # particles predict it
        return self._inference(z_tilde, belief, row, explore, observed=False)

    def _inference(
        self, z_tilde: np.ndarray, belief: Belief, row: int, explore: bool, observed: bool
    ) -> Inference:
        """What a step inferred, with what the preference predicts from: the learner and the
        objects' velocities as last delivered."""
        seen = preference.moving_as_delivered(z_tilde, self._closing)
        return Inference(
            self._me,
            z_tilde,
            seen,
            self._stops,
            belief,
            row,
            explore,
            observed,
            self._oncoming,
            self.believed(self._me, z_tilde),
        )

    def perceive(self, states: dict[str, VehicleState]) -> tuple[np.ndarray, np.ndarray]:
        """(z, z̃): the objects' positions relative to the learner and its room to the road's
        edges, as the sensors delivered them (Eq. 1), and the generalized observation."""
        me = states[self.learner]
        seen = np.array([(v.s, v.d) for v in (me, *(states[o] for o in self.objects))])
        road = np.array([me.road_width_m, me.lane_width_m])
        if self.nff is None:  # one NFF per object, side by side
            z, rel = perception.relative(seen, road)
            self.nff = NullForceFilter(rel, 2 * self.R_m2, self.params.nff_Q_m2, self._nff_gains)
            return z, perception.generalized(z, rel, np.zeros_like(rel), self.model.dt_s)
        since_s = self.model.dt_s * (1 + self._unseen)
        z, z_tilde, self.nff.x = perception.sense(seen, road, self.nff.x, self.nff.gain(), since_s)
        return z, z_tilde

    def infer_states(self, z: np.ndarray, z_tilde: np.ndarray) -> Belief:
        """The particle filter over every configuration, the free energy of the last
        action (Eq. 7) and the abnormality of the observation (Eq. 5)."""
        typical = self.configs.typicality(z_tilde)
        if not self._filtering:  # the first estimate: the filter starts here
            self._filtering = True
            self.pf.reset(z_tilde, self.configs, typical)
            active, F = int(typical.argmax()), 0.0
            cos = abnormality.cosine_similarity(z_tilde, z_tilde[None], self.model.scale)[0]
        else:
            fs = self.pf.step(z, z_tilde, self.last_velocity, self.configs, typical)
            active, kl, cos = _assess(
                z,
                z_tilde,
                fs.predicted,
                fs.configuration,
                fs.log_weight,
                fs.pi_mean,
                fs.pi_cov,
                self.R_obs,
                self.model.scale,
            )
            F = free_energy.normalised(kl, self.params.fe_scale_nats)
        alpha = abnormality.alpha(cos, typical[active])
        return Belief(active, alpha, 1.0 - alpha, F)

    def infer_policy(
        self, belief: Belief, z_tilde: np.ndarray, grow: bool = True
    ) -> tuple[int, bool]:
        """(row, explore): Eq. 6's test. A normal situation is acted on from the active
        configuration's row; an abnormal one (ε ≥ ρ) from the row of its D^+ (a new one only
        if `grow` and learning)."""
        explore = belief.epsilon >= self.params.rho
        if explore:  # the pair (D^+, a^+) goes into the Q-table
            return self._novel_row(z_tilde, belief.active, grow and not self.frozen), True
        return belief.active, False

    def decide(self) -> tuple[float, float]:
        """Step 4 (Eq. 6): act from the row `observe` chose."""
        now = self.now
        if now is None:
            self.records.append(HOLD)
            self._accel_s = 0.0
            return self.last_velocity
        a = self.sample_action(now.row, now.explore)
        velocity = self._velocity(a, now)
        if self.preferring and (self._dispreferred(velocity, now) or self._curious(velocity, now)):
            a, velocity = self.prefer(now)
        if self._by_outcome(now.row):
            self.outcome_pairs.append((len(self.records), now.row, a))
        b, mode = now.belief, "explore" if now.explore else "exploit"
        F = b.free_energy if now.observed else None
        self.records.append(
            StepRecord(
                now.row,
                self.action_name(a),
                mode,
                b.alpha,
                b.epsilon,
                F,
                None if F is None else 1.0 - F,
            )
        )
        self.last = (now.row, a)
        self.last_velocity = velocity
        self._accel_s = (velocity[0] - now.me.speed_s) / self.model.dt_s
        return velocity

    def sample_action(self, row: int, explore: bool) -> int:
        """Eq. 6: exploit the row's best action, or explore: a^+ drawn from a D^+ row with the
        action precision, or at random from A^+ if there is no D^+ row (a frozen agent that
        learned none)."""
        M = self.model.n_offline
        if not explore:
            return self.q.best(row, self.rng)
        if row >= M and self.params.ablation != "uniform_exploration":
            return self.q.sample(row, self.rng, self.params.action_precision)
        return M + int(self.rng.integers(len(COMPASS)))

    def _velocity(self, a: int, now: Inference) -> tuple[float, float]:
        room = tuple(now.z_tilde[OBJECT_DIMS * self.model.n_objects :])
        return self.velocity(
            a, now.me.speed_s, room, now.z_tilde, now.me.lane_width_m, self._accel_s
        )

    def believed(self, me: VehicleState, z_tilde: np.ndarray) -> tuple:
        """risk_predictor "belief": per configuration its particles are in, (its share of
        them, z̃ with the objects moving at that configuration's velocities relative to the
        learner's); () otherwise."""
        if self.params.risk_predictor != "belief":
            return ()
        shares = np.bincount(self.pf.m, minlength=len(self.configs.mean)) / self.pf.N
        own = np.array([me.speed_s, me.speed_d])
        return tuple(
            (w, preference.moving_as_delivered(z_tilde, self.configs.object_velocity[m] - own))
            for m, w in enumerate(shares)
            if w > 0
        )

    def _risk(self, velocity: tuple[float, float], now: Inference) -> float:
        """The predicted broken steps of holding `velocity` (`preference.risk`): the objects
        where its filters put them, moving as the sensors delivered their velocities (or,
        risk_predictor "belief", the expected count over the configurations it believes it
        is in, each moving the objects as it does)."""
        me = now.me
        steps = round(self.params.preference_horizon_s / self.model.dt_s)
        against = 0 if now.oncoming is None else self._oncoming_risk(velocity, now)

        def broken(z):
            return preference.risk(
                z,
                np.array([me.speed_s, me.speed_d]),
                np.asarray(velocity, dtype=float),
                *self._bodies,
                now.stops,
                observation.REFERENCE_LANE_M / me.lane_width_m,
                self.model.dt_s,
                steps,
            )

        if now.believed:
            return against + sum(w * broken(z) for w, z in now.believed)
        return against + broken(now.seen)

    def slot(self, me: VehicleState, states: dict[str, VehicleState]) -> tuple | None:
        """The oncoming car the preference weighs ([online] oncoming_risk): the nearest seen
        and not yet past (`observation.nearest_oncoming`; remember_seen, the nearest seen or
        remembered where a vehicle now hides it: `Lookout.remembered`), or, "phantom", none
        seen, one just
        beyond what the learner sees of the opposite lane (its front `clear_ahead_m` ahead of
        the learner's), the learner's size, coming at phantom_speed_mps; None on a one-way
        road or when it weighs none."""
        p = self.params
        if p.oncoming_risk == "none" or not observation.two_way(me):
            return None
        cars = [v for v in states.values() if v.role == "oncoming"]
        if p.remember_seen and p.oncoming_risk == "unseen":
            cars = self.lookout.remembered
        o = observation.nearest_oncoming(me, cars)
        if o is not None:
            on = (o.s - me.s, o.d - me.d, o.speed_s, o.speed_d)
            length, width = o.length, o.width
        elif p.oncoming_risk == "unseen":  # none seen: the occupancy holds them all
            on, length, width = (1e9, 0.0, 0.0, 0.0), me.length, me.width
        elif p.oncoming_risk == "phantom":
            ahead = me.length / 2 + observation.sight_m(me) + me.length / 2
            d = me.centre_line_m + me.lane_width_m / 2 - me.d
            on, length, width = (ahead, d, -p.phantom_speed_mps, 0.0), me.length, me.width
        else:
            return None
        return np.array(on), (me.length + length) / 2, (me.width + width) / 2

    def _oncoming_risk(self, velocity: tuple[float, float], now: Inference) -> float:
        """The predicted broken steps of holding `velocity` against the oncoming car
        (`preference.oncoming_risk`), the objects where its filters put them, moving as the
        sensors delivered their velocities."""
        me, p = now.me, self.params
        on, half_length, half_width = now.oncoming
        n = len(self.objects)
        rel = now.seen[: OBJECT_DIMS * n].reshape(n, OBJECT_DIMS)
        objects = np.stack([rel[:, 0], rel[:, 2] + me.speed_s, self._bodies[0]], axis=1)
        steps = round(p.preference_horizon_s / self.model.dt_s)
        return preference.oncoming_risk(
            on,
            np.asarray(velocity, dtype=float),
            now.stops,
            me.d,
            me.centre_line_m,
            me.width / 2,
            half_length,
            half_width,
            me.min_gap_lat_m,
            objects,
            self._bodies[3],
            p.lateral_mps,
            safety.CLEARANCE_S + p.clearance_spare_s,
            p.escape_horizon_s,
            self.model.dt_s,
            steps,
            self.lookout.unseen_log,
            p.occupancy_cell_m,
            self.lookout.unseen_mps,
            self.lookout.seen_before(velocity, steps),
        )

    def _roughness(self, speeds_s, now: Inference) -> np.ndarray:
        """How far each target speed breaks the preference for smooth controls."""
        return comfort.roughness(
            speeds_s, now.me.speed_s, self._accel_s, self.model.dt_s, self.params.speed_step_mps
        )

    def _dispreferred(self, velocity: tuple[float, float], now: Inference) -> bool:
        if self.params.comfort_weight and self._roughness([velocity[0]], now)[0] > 0:
            return True
        if self.params.expert_weight and self.unlike_expert([velocity], now)[0] > 0:
            return True
        return self._risk(velocity, now) > NO_RISK

    def unlike_expert(self, velocities, now: Inference) -> np.ndarray:
        """(V,): how far what each velocity is predicted to show at the preference horizon
        (the objects moving as delivered, its move across ending at `now.stops`) lies outside
        what the expert saw (`preference.expert_prior`): half the squared distance beyond
        expert_units standard deviations to the nearest of the expert's configurations, 0
        within [nats]."""
        me, p = now.me, self.params
        scale = observation.REFERENCE_LANE_M / me.lane_width_m
        cost: dict[tuple[float, float], float] = {}  # many actions share a velocity
        for velocity in map(tuple, velocities):
            if velocity not in cost:
                z = preference.predicted(
                    now.seen,
                    me,
                    velocity,
                    now.stops,
                    p.preference_horizon_s,
                    self.model.dt_s,
                    scale,
                )
                d2 = abnormality.mahalanobis2(z, *self._expert).min()
                cost[velocity] = max(d2 - p.expert_units**2, 0.0) / 2
        return np.array([cost[tuple(v)] for v in velocities])

    def _epistemic(self, now: Inference) -> bool:
        """Whether the epistemic term is weighed this step."""
        return self.params.epistemic_weight > 0 and self.lookout.looking and now.observed

    def _curious(self, velocity: tuple[float, float], now: Inference) -> bool:
        """Whether a compass direction would inform epistemic_threshold_nats more than
        `velocity`."""
        if not self._epistemic(now):
            return False
        p = self.params
        here = self.lookout.information(velocity)
        best = max(
            self.lookout.information(self._velocity(self.model.n_offline + c, now))
            for c in range(len(COMPASS))
        )
        return best - here > p.epistemic_threshold_nats

    def prefer(self, now: Inference) -> tuple[int, tuple[float, float]]:
        """The action sampled would break a preference: the one of least expected free
        energy over every action instead (`preference.choose`), exploring or not. Each
        predicted broken step of a margin weighs preference_weight, each speed step a
        control is rougher than the preference allows comfort_weight, and log P(a | row)
        counts P as at least preference_floor."""
        p = self.params
        velocities = [self._velocity(a, now) for a in range(self.n_actions)]
        risks = np.array([self._risk(v, now) for v in velocities], dtype=float)
        cost = p.preference_weight * risks
        if p.comfort_weight:
            cost += p.comfort_weight * self._roughness([v[0] for v in velocities], now)
        if p.expert_weight:
            cost += p.expert_weight * self.unlike_expert(velocities, now)
        if self._epistemic(now):  # G = risk − epistemic value − log P(a | row)
            info = {}
            for v in {(round(v[0], 1), round(v[1], 2)) for v in velocities}:
                info[v] = self.lookout.information(v)
            cost -= p.epistemic_weight * np.array(
                [info[(round(v[0], 1), round(v[1], 2))] for v in velocities]
            )
        with np.errstate(divide="ignore"):  # an action the row never takes: log 0
            log_p = np.log(np.maximum(self.q.row(now.row), p.preference_floor))
        a = preference.choose(log_p, cost)
        return a, velocities[a]

    def _novel_row(self, z_tilde: np.ndarray, active: int, grow: bool) -> int:
        """The Q-table row of the D^+ the observation falls in (new if `grow`, else the
        nearest one met), or the active configuration's if there is none."""
        j, new = self.novel.assign(z_tilde, grow=grow)
        if j is None:
            return active
        if new:
            prior = np.zeros(self.n_actions)
            prior[self.model.n_offline :] = 1.0  # a novel situation starts from A^+ alone
            self.q.add_row(prior)
        return self.model.n_offline + j

    # --- learning (the training loop's) ----------------------------------------------------

    def learn(self, outcome: str | None = None) -> None:
        """Step 3 on an observed step: Eq. 8 on the last (configuration, action) pair and the
        observation kept for incremental learning. At the episode's end (`outcome`), see
        `learn_outcome`."""
        if outcome is not None:
            self.learn_outcome()
            return
        now = self.now
        if now is None or not now.observed:
            return
        if self.last is not None and self._by_eq8(self.last[0]):
            F = now.belief.free_energy
            self.q.update(*self.last, F, now.row, self.params.eta, self.params.gamma)
        self._remember(now.z_tilde, now.me, now.row, now.explore)

    def _by_eq8(self, row: int) -> bool:
        return row < self.model.n_offline or self.params.ablation == "eq8_only"

    def _by_outcome(self, row: int) -> bool:
        """Whether the row learns from how its episode ended: a D^+ or learned row, or, with
        outcome_rows "every", the expert's too."""
        if self.params.ablation == "eq8_only":
            return False
        return row >= self.model.n_offline or self.params.outcome_rows == "every"

    def _remember(self, z_tilde: np.ndarray, me: VehicleState, row: int, explored: bool) -> None:
        e = self.experience
        own = np.array([me.speed_s, me.speed_d])
        e.episode.append(self.episodes)
        e.z_tilde.append(z_tilde)
        e.object_velocity.append(
            np.stack(
                [
                    z_tilde[OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] + own
                    for i in range(len(self.objects))
                ]
            )
        )
        e.row.append(row)
        e.explored.append(explored)

    def finish(self, outcome: str) -> None:
        """End the episode: the prior preference scores it (F = 0 overtake, 1 otherwise;
        None when SUMO failed, which is not the agent's to learn from)."""
        self.episodes += 1
        if outcome == "error":
            self.terminal_free_energy = None
        else:
            self.terminal_free_energy = 0.0 if outcome == "overtake" else 1.0

    def learn_outcome(self) -> None:
        """The episode's end: Eq. 8 updates the last pair with nothing after it if it was the
        expert's, and every pair of the episode in a row that learns outcomes (`_by_outcome`)
        learns it, discounted by how far back it was. Every `incremental_every` episodes,
        incremental learning."""
        p = self.params
        F = self.terminal_free_energy
        if F is not None and self.last is not None:
            if self._by_eq8(self.last[0]):
                self.q.update(*self.last, F, None, p.eta, p.gamma)
            T = len(self.records)
            for k, row, a in self.outcome_pairs:  # each one in a row `_by_outcome`
                self.q.reinforce(row, a, (1 - F) * p.novel_gamma ** (T - 1 - k), p.novel_eta)
        if p.incremental_every and self.episodes % p.incremental_every == 0:
            self.learn_configurations()

    def learn_configurations(self) -> None:
        """Incremental learning: every D^+ met so far becomes a configuration the particle
        filter runs over, with the TM re-estimated (`incremental`)."""
        self.model = learned_model(self.offline, self.experience, self.q.P, len(self.novel))
        self.configs = self.model.configurations(self.params)


class AFPWithoutPreference(AFPAgent):
    """The trained agent with its preference over observations switched off at test: what
    its policy is worth without the check (a preference that only hid an unsafe policy
    would show here)."""

    @classmethod
    def load(cls, path, config: Config, n_objects: int) -> AFPWithoutPreference:
        agent = super().load(path, config, n_objects)
        agent.params = replace(agent.params, preference_horizon_s=0.0, comfort_weight=0.0)
        return agent


class AFPWithoutLooking(AFPAgent):
    """The trained agent with its epistemic term switched off at test: what looking is
    worth to the policy it learned (the risk over the cars it cannot see stays)."""

    @classmethod
    def load(cls, path, config: Config, n_objects: int) -> AFPWithoutLooking:
        agent = super().load(path, config, n_objects)
        agent.params = replace(agent.params, epistemic_weight=0.0)
        return agent
