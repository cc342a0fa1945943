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

A frozen agent (test time) runs the same policy and makes no update at all: no Q-table
change, no new or moved configuration, no transition counted.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from aif_sumo import observation, store
from aif_sumo.agents import compass
from aif_sumo.agents.afp import abnormality, free_energy
from aif_sumo.agents.afp.configurations import (
    ConfigurationSet,
    from_first_person,
    transition_matrix,
)
from aif_sumo.agents.afp.incremental import learned_model
from aif_sumo.agents.afp.particle_filter import ParticleFilter, observation_indices
from aif_sumo.agents.afp.qtable import QTable
from aif_sumo.agents.compass import COMPASS
from aif_sumo.config import Config
from aif_sumo.models import nff
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS
from aif_sumo.models.nff import NullForceFilter
from aif_sumo.models.situation import SituationModel
from aif_sumo.sim import VehicleState

SCHEMA = "afp_model"
# 2: configurations past n_offline are learned D^+ (not GNG-U clusters); 3: edges are room
SCHEMA_VERSION = 3


@dataclass(frozen=True)
class AFPParams:
    """The agent's settings, as [online] (with [offline] nff_Q_m2 and the compass actions of
    [protocol]) set them: what each one means and its default are in `config.OnlineConfig`."""

    particles: int
    rho: float  # Eq. 6 threshold on ε
    eta: float  # Eq. 8 learning rate
    gamma: float  # Eq. 8 discount
    velocity_sigma_mps: float
    injection: float
    fe_scale_nats: float  # F = 1 − exp(−KL / scale)
    speed_step_mps: float
    lateral_mps: float
    expert_prior: float
    position_gain_per_s: float
    closing_gain_per_s: float
    gap_conditioning: float
    nff_Q_m2: tuple[float, float]
    position_floor_m: tuple[float, float]
    sigma_units: float
    novel_radius: float  # this object count's
    novel_eta: float
    novel_gamma: float
    incremental_every: int  # episodes between incremental learnings while training; 0: at the end
    ablation: str  # "none", or the component taken out (config.OnlineConfig.ablation)
    # a D^+ row is drawn from as P(a | D^+)^precision, renormalised: 1 while training (the
    # exploration of Eq. 6); eval sets its own ([eval] afp_precision), nearer the greedy choice
    action_precision: float = 1.0

    @property
    def imitation_prior(self) -> float | None:
        """The initial P(a^E_m | D_m) of `AFPModel.from_situation`: None (uniform rows) in the
        ablation "uniform_rows"."""
        return None if self.ablation == "uniform_rows" else self.expert_prior

    @classmethod
    def from_config(cls, config: Config, n_objects: int) -> AFPParams:
        """The training agent's settings for `n_objects` objects."""
        c, p = config.online, config.protocol
        names = {f.name for f in dataclasses.fields(cls)} - {"novel_radius"}
        values = {k: v for k, v in dataclasses.asdict(c).items() if k in names}
        return cls(**values, novel_radius=c.novel_radius[n_objects - 1],
                   nff_Q_m2=config.offline.nff_Q_m2, speed_step_mps=p.speed_step_mps,
                   lateral_mps=p.lateral_mps)  # fmt: skip

    def floor(self, n_objects: int) -> np.ndarray:
        """The floor per observed dimension (see `observation_indices`)."""
        along, across = self.position_floor_m
        return np.array([along, across] * n_objects + [across] * EDGE_DIMS)


@dataclass
class AFPModel:
    """What the agent knows: configurations (the `n_offline` offline ones, then the learned
    ones, one per D^+), their transition counts and the probabilistic Q-table.

    mean: (M, D); cov: (M, D, D); object_velocity: (M, n, 2); counts: (M, M); q: (M, A);
    expert_actions: (n_offline, 2) A^E as [accel_s [m/s²], speed_d [m/s]]; scale: (D,) the
    spread of each feature over the demonstrations."""

    n_objects: int
    dt_s: float
    R_m2: tuple[float, float]
    n_offline: int
    mean: np.ndarray
    cov: np.ndarray
    object_velocity: np.ndarray
    counts: np.ndarray
    q: np.ndarray
    expert_actions: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_situation(cls, model: SituationModel, expert_prior: float | None) -> AFPModel:
        """The starting point of online learning: the FP model, each configuration's row
        putting `expert_prior` on the expert's action in it (imitation first); None: every
        row uniform (the ablation without the imitation prior)."""
        mean, cov, object_velocity, counts = from_first_person(model)
        fp = model.first_person
        M = len(fp.count)
        n_actions = M + len(COMPASS)
        expert_prior = 1 / n_actions if expert_prior is None else expert_prior
        q = np.full((M, n_actions), (1 - expert_prior) / (n_actions - 1))
        q[np.arange(M), np.arange(M)] = expert_prior
        # the spread of the FP state over all demonstration steps, per feature
        w = fp.count / fp.count.sum()
        mu = w @ fp.rel_mean
        second = np.einsum(
            "m,mde->de", w, fp.rel_cov + np.einsum("md,me->mde", fp.rel_mean, fp.rel_mean)
        )
        scale = np.sqrt(np.maximum(np.diag(second - np.outer(mu, mu)), 1e-6))
        return cls(
            model.n_objects,
            model.dt_s,
            tuple(model.R_m2),
            M,
            mean,
            cov,
            object_velocity,
            counts,
            q,
            fp.action.copy(),
            scale,
        )

    @property
    def TM(self) -> np.ndarray:
        """The TM over every configuration, learned ones included (Fig. 4b)."""
        return transition_matrix(self.counts)

    def configurations(self, params: AFPParams) -> ConfigurationSet:
        """Every configuration, the expert's and the learned: the dictionary the particle
        filter runs over (the expert's alone in the ablation "no_incremental")."""
        M = self.n_offline if params.ablation == "no_incremental" else len(self.mean)
        return ConfigurationSet(
            self.mean[:M],
            self.cov[:M],
            self.object_velocity[:M],
            self.counts[:M, :M],
            observation_indices(self.n_objects),
            params.floor(self.n_objects),
            params.sigma_units,
        )

    def save(self, path) -> None:
        # the counts as (from, to, count) triples: with a configuration per D^+ the matrix is
        # thousands wide and nearly empty
        i, j = np.nonzero(self.counts)
        store.write_model(path, SCHEMA, SCHEMA_VERSION, {
            "n_objects": self.n_objects, "dt_s": self.dt_s, "R_m2": list(self.R_m2),
            "n_offline": self.n_offline, "mean": self.mean, "cov": self.cov,
            "object_velocity": self.object_velocity,
            "transitions": np.column_stack([i, j, self.counts[i, j]]), "q": self.q,
            "expert_actions": self.expert_actions, "scale": self.scale,
        })  # fmt: skip

    @classmethod
    def load(cls, path) -> AFPModel:
        data = store.read_model(path, SCHEMA, SCHEMA_VERSION, stage="online")
        scalars = {"n_objects", "dt_s", "n_offline"}
        M = len(data["mean"])
        counts = np.zeros((M, M))
        for i, j, n in data.pop("transitions"):
            counts[int(i), int(j)] = n
        return cls(counts=counts, **{
            k: (data[k] if k in scalars else tuple(data[k]) if k == "R_m2" else np.array(data[k]))
            for k in cls.__dataclass_fields__ if k != "counts"
        })  # fmt: skip


@dataclass(frozen=True)
class Belief:
    """What one step infers: the active configuration D̊_k, α_k and ε_k = 1 − α_k (Eq. 5),
    and the free energy F_k of the last action (Eq. 7; 0 at the first estimate)."""

    active: int
    alpha: float
    epsilon: float
    free_energy: float


@dataclass
class StepRecord:
    """One decision; the first step of an episode ("start") has no estimates (None)."""

    configuration: int
    action: str
    mode: str  # "explore" | "exploit" | "start"
    alpha: float | None
    epsilon: float | None
    free_energy: float | None
    reward: float | None


@dataclass
class Experience:
    """What exploring gathered for incremental learning, one entry per step: the episode, the
    generalized observation, the objects' velocity, and the Q-table row it was recorded in
    (a novel D^+) or the configuration it was in (when exploiting)."""

    episode: list[int] = field(default_factory=list)
    z_tilde: list[np.ndarray] = field(default_factory=list)
    object_velocity: list[np.ndarray] = field(default_factory=list)
    row: list[int] = field(default_factory=list)
    explored: list[bool] = field(default_factory=list)

    # A training checkpoint pickles the agent every 100 episodes: the observations go as one
    # array each, not as a hundred thousand small ones (seconds per checkpoint by the end)
    def __getstate__(self) -> dict:
        state = dict(vars(self))
        for name in ("z_tilde", "object_velocity"):
            if state[name]:
                state[name] = np.stack(state[name])
        return state

    def __setstate__(self, state: dict) -> None:
        for name in ("z_tilde", "object_velocity"):
            state[name] = list(state[name])  # the same values, row by row
        vars(self).update(state)


class NovelSituations:
    """The D^+, as leaders: an observation within `radius` (scaled Euclidean distance over the
    position dimensions) of one met before is the same one. A model's learned configurations
    are the D^+ of its training, led by their means."""

    def __init__(self, dims: np.ndarray, scale: np.ndarray, radius: float, learned: np.ndarray):
        self.dims, self.scale, self.radius = dims, scale[dims], radius
        self._leaders = learned[:, dims] / self.scale  # rows past len(self) are room to grow
        self._n = len(learned)

    def __len__(self) -> int:
        return self._n

    @property
    def leaders(self) -> np.ndarray:
        return self._leaders[: self._n]

    def assign(self, z_tilde: np.ndarray, grow: bool = True) -> tuple[int | None, bool]:
        """(index, is_new) of the D^+ the observation falls in; without `grow`, the nearest
        one however far (None if there is none)."""
        x = z_tilde[self.dims] / self.scale
        if self._n:
            j, d = _nearest(self._leaders, self._n, x)
            if d <= self.radius or not grow:
                return j, False
        if not grow:
            return None, False
        if self._n == len(self._leaders):  # thousands of D^+ by the end: double, not copy
            room = np.empty((max(self._n, 16), len(x)))
            self._leaders = np.vstack([self._leaders, room])
        self._leaders[self._n] = x
        self._n += 1
        return self._n - 1, True


@njit(cache=True)
def _nearest(leaders: np.ndarray, n: int, x: np.ndarray) -> tuple[int, float]:
    """(index, Euclidean distance) of the nearest of the first n leaders to x (the first of
    equals), with numpy's own sums: np.linalg.norm(leaders[:n] - x, axis=1).argmin()."""
    best, best_d = 0, np.inf
    for i in range(n):
        total = 0.0
        for k in range(len(x)):
            diff = leaders[i, k] - x[k]
            total += diff * diff
        d = np.sqrt(total)
        if d < best_d:
            best, best_d = i, d
    return best, best_d


def _conditional_offset(mean: np.ndarray, cov: np.ndarray, n_objects: int):
    """Per configuration, how far to the left the expert was given how far along the road
    each object was, by the room on both sides as `AFPAgent.velocity` tells it, x = (right −
    left) / 2: E[x | Δs] = μ_x + β · (Δs − μ_Δs) under its Gaussian, β = Σ_xΔs Σ_ΔsΔs⁻¹, the
    gaps clipped to μ ± 2σ (a line fitted inside a configuration, not beyond it). Returns
    (μ_Δs, β, lo, hi), each (M, n_objects)."""
    gaps = [OBJECT_DIMS * i for i in range(n_objects)]
    right, left = OBJECT_DIMS * n_objects, OBJECT_DIMS * n_objects + 1
    S = cov[:, gaps][:, :, gaps] + 1e-6 * np.eye(n_objects)
    with_x = 0.5 * (cov[:, gaps, right] - cov[:, gaps, left])
    beta = np.linalg.solve(S, with_x[:, :, None])[:, :, 0]
    mu = mean[:, gaps]
    sd = np.sqrt(np.diagonal(S, axis1=1, axis2=2))
    return mu, beta, mu - 2 * sd, mu + 2 * sd


def _nearest_ahead(z_tilde: np.ndarray, n_objects: int) -> int | None:
    """The object nearest ahead of the learner along the road in z̃, if any is ahead."""
    ds = z_tilde[0 : OBJECT_DIMS * n_objects : OBJECT_DIMS]
    ahead = np.flatnonzero(ds > 0)
    return None if not len(ahead) else int(ahead[np.argmin(ds[ahead])])


@njit(cache=True)
def _relative(seen: np.ndarray, road: np.ndarray):
    """(z, rel): the sensed (s, d) of the learner (row 0) and the objects as z — the objects'
    (Δs, Δd), then the learner's room to both road edges (`road`: the road's and the lane's
    width [m]) — and the objects' rows of it, (n, 2)."""
    n = len(seen) - 1
    z = np.empty(2 * n + EDGE_DIMS)
    for i in range(n):
        z[2 * i] = seen[i + 1, 0] - seen[0, 0]
        z[2 * i + 1] = seen[i + 1, 1] - seen[0, 1]
    right, left = observation.room(seen[0, 1], road[0], road[1])
    z[2 * n] = right
    z[2 * n + 1] = left
    return z, z[: 2 * n].copy().reshape(n, 2)


@njit(cache=True)
def _generalized(z: np.ndarray, position: np.ndarray, innovation: np.ndarray, dt_s: float):
    """z̃: per object the NFF's position and velocity (innovation / dt), then the edges."""
    n = len(position)
    out = np.empty(OBJECT_DIMS * n + EDGE_DIMS)
    for i in range(n):
        out[OBJECT_DIMS * i : OBJECT_DIMS * i + 2] = position[i]
        out[OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] = innovation[i] / dt_s
    out[OBJECT_DIMS * n :] = z[2 * n :]
    return out


@njit(cache=True)
def _sense(seen, road, nff_x, K, dt_s):
    """(z, z̃, the NFFs' next state): `_relative`, the NFFs' correction with the step's gain
    K and `_generalized` (dt_s: the time since the last observation), in one compiled call
    (each call from Python costs microseconds)."""
    z, rel = _relative(seen, road)
    x, innovation = nff.correct(nff_x, rel, K)
    return z, _generalized(z, x[:, : rel.shape[1]], innovation, dt_s), x


@njit(cache=True)
def _assess(z, z_tilde, predicted, configuration, log_weight, pi_mean, pi_cov, R_obs, scale):
    """(D̊_k, the KL of Eq. 7, Eq. 5's cosine) from a filter step, in one compiled call: the
    active configuration is that of the particle of highest weight (the first of equals)."""
    best = np.argmax(log_weight)
    kl = free_energy.kl_from_observation(z, R_obs, pi_mean, pi_cov)
    cos = abnormality.cosine_similarity(z_tilde, predicted[best : best + 1], scale)[0]
    return configuration[best], kl, cos


class AFPAgent:
    def __init__(self, model: AFPModel, params: AFPParams, frozen: bool = False):
        self.model = model
        self.offline = model  # what incremental learning starts from (when it is offline)
        self.params = params
        self.frozen = frozen
        self.configs = model.configurations(params)
        self.q = QTable(model.q)
        self.R_m2 = np.asarray(model.R_m2, dtype=float)  # what the agent assumes of its sensor
        self._expert_actions = [tuple(map(float, a)) for a in model.expert_actions]
        # the expert's room to the road's edges in each of its configurations, and how fast
        # each object came towards it there (relative speed along the road)
        M, n = model.n_offline, model.n_objects
        self._expert_room = model.mean[:M, OBJECT_DIMS * n :].tolist()
        self._expert_closing = model.mean[:M, [OBJECT_DIMS * i + 2 for i in range(n)]]
        self._expert_offset_given_gap = _conditional_offset(model.mean[:M], model.cov[:M], n)
        # relative positions carry the noise of two sensors, the edges that of one
        self.R_obs = np.concatenate([np.tile(2 * self.R_m2, n), [self.R_m2[1]] * EDGE_DIMS])
        self.novel = NovelSituations(
            observation_indices(n), model.scale, params.novel_radius, model.mean[model.n_offline :]
        )
        self.experience = Experience()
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

    # --- actions ---------------------------------------------------------------------------

    @property
    def n_actions(self) -> int:
        return self.model.n_offline + len(COMPASS)

    def action_name(self, a: int) -> str:
        return f"E{a}" if a < self.model.n_offline else COMPASS[a - self.model.n_offline]

    def velocity(self, a: int, speed_mps: float, room: tuple[float, float],
                 z_tilde: np.ndarray | None = None,
                 lane_width_m: float = observation.REFERENCE_LANE_M):  # fmt: skip
        """The target road-frame velocity (along s, across d) [m/s] of action a at the current
        speed and room to the road's edges (`observation.room`, on lanes `lane_width_m`
        wide); imitating, also closing on the object nearest ahead (in z̃) at the expert's
        relative speed to it there. Returns (speed_s, speed_d)."""
        p = self.params
        if a < self.model.n_offline:
            accel_s, speed_d = self._expert_actions[a]
            (right, left), (to_right, to_left) = self._expert_room[a], room
            # how far to the left the expert was: by the room on both sides, so that room
            # beyond the cap on one side (a wide road) leaves the other side to tell
            offset = 0.5 * ((right - to_right) - (left - to_left))
            if z_tilde is not None and p.gap_conditioning:
                mu, beta, lo, hi = self._expert_offset_given_gap
                gaps = np.clip(z_tilde[0 : OBJECT_DIMS * self.model.n_objects : OBJECT_DIMS],
                               lo[a], hi[a])  # fmt: skip
                offset += p.gap_conditioning * float(beta[a] @ (gaps - mu[a]))
            # the room is told in reference-lane metres: the road's own metres for the move
            speed_d += p.position_gain_per_s * offset * lane_width_m / observation.REFERENCE_LANE_M
            speed = speed_mps + accel_s * self.model.dt_s
            ahead = None if z_tilde is None else _nearest_ahead(z_tilde, self.model.n_objects)
            if ahead is not None and p.closing_gain_per_s:
                # relative speed = the object's − ours: closing faster than the expert did
                # (more negative) slows us down
                rel = z_tilde[OBJECT_DIMS * ahead + 2]
                speed += (p.closing_gain_per_s * self.model.dt_s
                          * (rel - self._expert_closing[a, ahead]))  # fmt: skip
            return max(speed, 0.0), speed_d
        return compass.velocity(
            a - self.model.n_offline, speed_mps, p.speed_step_mps, p.lateral_mps
        )

    # --- an episode --------------------------------------------------------------------------

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        """Start an episode; `rng` drives the particles and exploration."""
        self.learner, self.objects, self.rng = learner, list(objects), rng
        self.pf.rng = rng
        self.nff: NullForceFilter | None = None
        self.last: tuple[int, int] | None = None  # (D̊_{k−1}, a_{k−1})
        self.last_velocity = (0.0, 0.0)
        self.records: list[StepRecord] = []
        self.novel_pairs: list[tuple[int, int, int]] = []  # (decision, D^+ row, a^+)
        self.terminal_free_energy: float | None = None
        self._unseen = 0  # steps since the sensors last delivered
        self._filtering = False  # the particle filter has its first estimate of the episode
        self._me: VehicleState | None = None  # the learner as the sensors last delivered it

    def act(self, states: dict[str, VehicleState] | None) -> tuple[float, float]:
        """The learner's target velocity (speed_s, speed_d) for the next step: observe, infer
        the situation, choose the Q-table row to act from, learn (Eq. 8), then act (Eq. 6).
        `states` None: the sensors delivered nothing (`act_on_prediction`)."""
        if states is None:
            return self.act_on_prediction()
        self._me = me = states[self.learner]
        first = self.nff is None
        z, z_tilde = self.observe(states)
        self._unseen = 0
        if first:  # no velocity estimate yet: hold the current speed and lane
            self.records.append(StepRecord(-1, "hold", "start", None, None, None, None))
            self.last_velocity = (me.speed_s, 0.0)
            return me.speed_s, 0.0
        belief = self.infer_states(z, z_tilde)
        row, explore = self.infer_policy(belief, z_tilde)
        if not self.frozen:
            self.learn(belief.free_energy, row)
            self._remember(z_tilde, me, row, explore)
        a = self.sample_action(row, explore)
        velocity = self._velocity(a, me, z_tilde)
        mode = "explore" if explore else "exploit"
        F = belief.free_energy
        self.records.append(StepRecord(row, self.action_name(a), mode, belief.alpha,
                                       belief.epsilon, F, 1.0 - F))  # fmt: skip
        self.last = (row, a)
        self.last_velocity = velocity
        return velocity

    def _velocity(self, a: int, me: VehicleState, z_tilde: np.ndarray) -> tuple[float, float]:
        room = tuple(z_tilde[OBJECT_DIMS * self.model.n_objects :])
        return self.velocity(a, me.speed_s, room, z_tilde, me.lane_width_m)

    def act_on_prediction(self) -> tuple[float, float]:
        """A step the sensors delivered nothing: the filters predict and the agent acts on
        the prediction, from the configuration its particles are in. Nothing is learned
        (Eq. 7 and 8 need an observation), and abnormality is the prediction's typicality
        alone (there is no observation to differ from it)."""
        me = self._me  # its speed and lane as last delivered
        if not self._filtering:  # lost before the filter's first estimate: hold as at the start
            self.records.append(StepRecord(-1, "hold", "start", None, None, None, None))
            return self.last_velocity
        self._unseen += 1
        fs = self.pf.predict(self.last_velocity, self.configs)
        z_tilde = self.pf.x.mean(axis=0)
        active = int(fs.configuration[np.argmax(fs.log_weight)])
        alpha = abnormality.alpha(1.0, self.configs.typicality(z_tilde)[active])
        row, explore = self.infer_policy(Belief(active, alpha, 1.0 - alpha, 0.0), z_tilde)
        a = self.sample_action(row, explore)
        velocity = self._velocity(a, me, z_tilde)  # the room as the particles predict it
        self.records.append(StepRecord(row, self.action_name(a), "explore" if explore
                                       else "exploit", alpha, 1.0 - alpha, None, None))  # fmt: skip
        self.last = (row, a)
        self.last_velocity = velocity
        return velocity

    def observe(self, states: dict[str, VehicleState]) -> tuple[np.ndarray, np.ndarray]:
        """(z, z̃): the objects' positions relative to the learner and its room to the road's
        edges, as the sensors delivered them (Eq. 1), and the generalized observation."""
        me = states[self.learner]
        seen = np.array([(v.s, v.d) for v in (me, *(states[o] for o in self.objects))])
        road = np.array([me.road_width_m, me.lane_width_m])
        if self.nff is None:  # one NFF per object, side by side
            z, rel = _relative(seen, road)
            self.nff = NullForceFilter(rel, 2 * self.R_m2, self.params.nff_Q_m2, self._nff_gains)
            return z, _generalized(z, rel, np.zeros_like(rel), self.model.dt_s)
        since_s = self.model.dt_s * (1 + self._unseen)
        z, z_tilde, self.nff.x = _sense(seen, road, self.nff.x, self.nff.gain(), since_s)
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
            active, kl, cos = _assess(z, z_tilde, fs.predicted, fs.configuration,
                                      fs.log_weight, fs.pi_mean, fs.pi_cov, self.R_obs,
                                      self.model.scale)  # fmt: skip
            F = free_energy.normalised(kl, self.params.fe_scale_nats)
        alpha = abnormality.alpha(cos, typical[active])
        return Belief(active, alpha, 1.0 - alpha, F)

    def infer_policy(self, belief: Belief, z_tilde: np.ndarray) -> tuple[int, bool]:
        """(row, explore): Eq. 6's test. A normal situation is acted on from the active
        configuration's row; an abnormal one (ε ≥ ρ) from the row of its D^+."""
        explore = belief.epsilon >= self.params.rho
        if explore:  # the pair (D^+, a^+) goes into the Q-table
            return self._novel_row(z_tilde, belief.active), True
        return belief.active, False

    def learn(self, F: float, row: int) -> None:
        """Eq. 8 on the last (configuration, action) pair, if it was an expert's one (any
        one in the ablation "eq8_only")."""
        if self.last is not None and self._by_eq8(self.last[0]):
            self.q.update(*self.last, F, row, self.params.eta, self.params.gamma)

    def _by_eq8(self, row: int) -> bool:
        return row < self.model.n_offline or self.params.ablation == "eq8_only"

    def sample_action(self, row: int, explore: bool) -> int:
        """Eq. 6: exploit the row's best action, or explore: a^+ drawn from a D^+ row with the
        action precision (a pair a learning agent records), or at random from A^+ if there is
        no D^+ row (a frozen agent that learned none)."""
        M = self.model.n_offline
        if not explore:
            a = self.q.best(row, self.rng)
        elif row >= M and self.params.ablation != "uniform_exploration":
            a = self.q.sample(row, self.rng, self.params.action_precision)
        else:
            a = M + int(self.rng.integers(len(COMPASS)))
        if row >= M and not self.frozen:  # a D^+ or learned row learns from the outcome
            self.novel_pairs.append((len(self.records), row, a))
        return a

    def _novel_row(self, z_tilde: np.ndarray, active: int) -> int:
        """The Q-table row of the D^+ the observation falls in (new while learning, the
        nearest learned one when frozen), or the active configuration's if there is none."""
        j, new = self.novel.assign(z_tilde, grow=not self.frozen)
        if j is None:
            return active
        if new:
            prior = np.zeros(self.n_actions)
            prior[self.model.n_offline :] = 1.0  # a novel situation starts from A^+ alone
            self.q.add_row(prior)
        return self.model.n_offline + j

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
        """End the episode: the prior preference scores it (F = 0 overtake, 1 otherwise);
        Eq. 8 updates the last pair with nothing after it if it was the expert's, and every
        D^+ or learned pair of the episode learns the outcome, discounted by how far back it
        was. Every `incremental_every` episodes, incremental learning."""
        p = self.params
        self.episodes += 1
        if outcome == "error":  # SUMO's failure, not the agent's: nothing to learn from it
            self.terminal_free_energy = None
        else:
            self.terminal_free_energy = 0.0 if outcome == "overtake" else 1.0
        if self.frozen:
            return
        F = self.terminal_free_energy
        if F is not None and self.last is not None:
            if self._by_eq8(self.last[0]):
                self.q.update(*self.last, F, None, p.eta, p.gamma)
            T = len(self.records)
            for k, row, a in self.novel_pairs:
                if not self._by_eq8(row):
                    self.q.reinforce(row, a, (1 - F) * p.novel_gamma ** (T - 1 - k), p.novel_eta)
        if p.incremental_every and self.episodes % p.incremental_every == 0:
            self.learn_configurations()

    def learn_configurations(self) -> None:
        """Incremental learning: every D^+ met so far becomes a configuration the particle
        filter runs over, with the TM re-estimated (`incremental`)."""
        self.model = learned_model(self.offline, self.experience, self.q.P, len(self.novel))
        self.configs = self.model.configurations(self.params)
