"""The Active First-Person agent (paper §2.2) driving the learner car.

Each decision step:
1. observe the objects relative to itself through sensor noise, through one NFF per object
   (the generalized observation Z̃: relative positions and velocities) and its distances to
   both road edges;
2. run the particle filter over configurations (`particle_filter`) and measure the
   abnormality (Eq. 5, `abnormality`): α_k, ε_k = 1 − α_k and the active configuration D̊_k;
3. measure the free energy F_k of the last action (Eq. 7, `free_energy`) and update the
   Q-table entry of the last (configuration, action) by Eq. 8 (`qtable`);
4. act by Eq. 6: if ε_k < ρ exploit argmax_a P(a | D̊_k) over A = A^E ∪ A^+, else explore a
   random compass direction of A^+ and record the novel pair (D^+, a^+) — D^+ the novel
   configuration the observation falls in, or a new one.

A frozen agent (test time) runs the same policy and makes no update at all: no Q-table
change, no new or moved configuration, no transition counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aif_sumo import store
from aif_sumo.agents import abnormality, free_energy
from aif_sumo.agents.configurations import ConfigurationSet
from aif_sumo.agents.particle_filter import ParticleFilter, observation_indices
from aif_sumo.agents.qtable import QTable
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS
from aif_sumo.models.nff import NullForceFilter
from aif_sumo.models.situation import SituationModel
from aif_sumo.sim import VehicleState

SCHEMA = "afp_model"
SCHEMA_VERSION = 1

# A^+: the 8 compass directions in the road frame, (along s, across d):
# forward = speed up, back = slow down, left/right = lateral motion, and the diagonals.
COMPASS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
_COMPASS_STEPS = np.array([(1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1)])


@dataclass(frozen=True)
class AFPParams:
    particles: int = 256
    rho: float = 0.5  # Eq. 6 threshold on ε
    eta: float = 0.1  # Eq. 8 learning rate
    gamma: float = 0.9  # Eq. 8 discount
    velocity_sigma_mps: float = 1.0  # spread of the objects' velocity within a configuration
    injection: float = 0.05  # share of particles re-drawn from the observation each step
    fe_scale_nats: float = 10.0  # F = 1 − exp(−KL / scale)
    speed_step_mps: float = 1.0  # forward / back change the speed by this much
    lateral_mps: float = 1.5  # left / right lateral speed
    expert_prior: float = 0.9  # initial P(a^E_m | D_m)
    novel_typicality: float = 0.01  # an observation less typical of every novel one is new
    nff_Q_m2: tuple[float, float] = (1.0, 1.0)
    # floor under a configuration's spread of relative s, and of d (relative and to the edges)
    position_floor_m: tuple[float, float] = (1.0, 0.3)
    # typicality counts distances in units of this many standard deviations, so that an
    # observation at a configuration's usual distance is close to 1, not a coin toss
    sigma_units: float = 2.0

    def floor(self, n_objects: int) -> np.ndarray:
        """The floor per observed dimension (see `observation_indices`)."""
        along, across = self.position_floor_m
        return np.array([along, across] * n_objects + [across] * EDGE_DIMS)


@dataclass
class AFPModel:
    """What the agent knows: configurations (offline first), their transitions, the Q-table.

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
    prior_cov: np.ndarray
    q: np.ndarray
    expert_actions: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_situation(cls, model: SituationModel, expert_prior: float) -> AFPModel:
        """The starting point of online learning: the FP model, each configuration's row
        putting `expert_prior` on the expert's action in it (imitation first)."""
        n = model.n_objects
        configs = ConfigurationSet.from_model(model, observation_indices(n), np.zeros(len(
            observation_indices(n))))
        fp = model.first_person
        M = len(fp.count)
        n_actions = M + len(COMPASS)
        q = np.full((M, n_actions), (1 - expert_prior) / (n_actions - 1))
        q[np.arange(M), np.arange(M)] = expert_prior
        # the spread of the FP state over all demonstration steps, per feature
        w = fp.count / fp.count.sum()
        mu = w @ fp.rel_mean
        second = np.einsum("m,mde->de", w, fp.rel_cov + np.einsum("md,me->mde", fp.rel_mean,
                                                                     fp.rel_mean))
        scale = np.sqrt(np.maximum(np.diag(second - np.outer(mu, mu)), 1e-6))
        return cls(model.n_objects, model.dt_s, tuple(model.R_m2), M, configs.mean, configs.cov,
                   configs.object_velocity, configs.counts, configs.prior_cov, q,
                   fp.action.copy(), scale)

    def configurations(self, floor: np.ndarray, sigma_units: float) -> ConfigurationSet:
        return ConfigurationSet(self.mean, self.cov, self.object_velocity, self.counts,
                                self.n_offline, self.prior_cov,
                                observation_indices(self.n_objects), floor, sigma_units)

    def save(self, path) -> None:
        store.write_model(path, SCHEMA, SCHEMA_VERSION, {
            "n_objects": self.n_objects, "dt_s": self.dt_s, "R_m2": list(self.R_m2),
            "n_offline": self.n_offline, "mean": self.mean, "cov": self.cov,
            "object_velocity": self.object_velocity, "counts": self.counts,
            "prior_cov": self.prior_cov, "q": self.q, "expert_actions": self.expert_actions,
            "scale": self.scale,
        })  # fmt: skip

    @classmethod
    def load(cls, path) -> AFPModel:
        data = store.read_model(path, SCHEMA, SCHEMA_VERSION, stage="online")
        scalars = {"n_objects", "dt_s", "n_offline"}
        return cls(**{
            k: (data[k] if k in scalars else tuple(data[k]) if k == "R_m2" else np.array(data[k]))
            for k in cls.__dataclass_fields__
        })  # fmt: skip


@dataclass
class StepRecord:
    configuration: int
    action: str
    mode: str  # "explore" | "exploit" | "start" (the first step, before any estimate)
    alpha: float
    epsilon: float
    free_energy: float
    reward: float


@dataclass
class Experience:
    """What training gathered for incremental learning: per step, the generalized
    observation and the active configuration, by episode; and which steps explored."""

    episode: list[int] = field(default_factory=list)
    z_tilde: list[np.ndarray] = field(default_factory=list)
    configuration: list[int] = field(default_factory=list)
    explored: list[bool] = field(default_factory=list)


class AFPAgent:
    def __init__(self, model: AFPModel, params: AFPParams, frozen: bool = False):
        self.model = model
        self.params = params
        self.frozen = frozen
        self.configs = model.configurations(params.floor(model.n_objects), params.sigma_units)
        self.q = QTable(model.q)
        self.R_m2 = np.asarray(model.R_m2, dtype=float)
        n = model.n_objects
        # relative positions carry the noise of two sensors, the edges that of one
        self.R_obs = np.concatenate([np.tile(2 * self.R_m2, n), [self.R_m2[1]] * EDGE_DIMS])
        self.obs = observation_indices(n)
        self.experience = Experience()
        self.episodes = 0

    # --- actions ---------------------------------------------------------------------------

    @property
    def n_actions(self) -> int:
        return self.model.n_offline + len(COMPASS)

    def action_name(self, a: int) -> str:
        return f"E{a}" if a < self.model.n_offline else COMPASS[a - self.model.n_offline]

    def velocity(self, a: int, speed_mps: float) -> np.ndarray:
        """The target road-frame velocity [m/s] of action a at the current speed."""
        if a < self.model.n_offline:
            accel_s, speed_d = self.model.expert_actions[a]
            return np.array([max(speed_mps + accel_s * self.model.dt_s, 0.0), speed_d])
        ds, dd = _COMPASS_STEPS[a - self.model.n_offline]
        p = self.params
        return np.array([max(speed_mps + ds * p.speed_step_mps, 0.0), dd * p.lateral_mps])

    def _novel_row(self) -> np.ndarray:
        row = np.zeros(self.n_actions)
        row[self.model.n_offline :] = 1.0  # a novel configuration starts from A^+ alone
        return row

    # --- an episode --------------------------------------------------------------------------

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        """Start an episode; `rng` drives the sensor noise, the particles and exploration."""
        self.learner, self.objects, self.rng = learner, list(objects), rng
        p = self.params
        self.pf = ParticleFilter(p.particles, len(objects), self.model.dt_s, self.R_obs,
                                 p.velocity_sigma_mps, p.injection, rng)
        self.nffs: list[NullForceFilter] | None = None
        self.last: tuple[int, int] | None = None  # (D̊_{k−1}, a_{k−1})
        self.last_velocity = np.zeros(2)
        self.records: list[StepRecord] = []
        self.terminal_free_energy: float | None = None

    def _observe(self, states: dict[str, VehicleState]) -> tuple[np.ndarray, np.ndarray]:
        """(z, z̃): observed FP positions and the generalized observation."""
        std = np.sqrt(self.R_m2)
        me = states[self.learner]
        z_me = np.array([me.s, me.d]) + std * self.rng.standard_normal(2)
        rel = [np.array([states[o].s, states[o].d]) + std * self.rng.standard_normal(2) - z_me
               for o in self.objects]
        edges = np.array([z_me[1], me.road_width_m - z_me[1]])
        if self.nffs is None:
            self.nffs = [NullForceFilter(r, 2 * self.R_m2, self.params.nff_Q_m2) for r in rel]
            velocities = [np.zeros(2)] * len(rel)
            positions = rel
        else:
            steps = [nff.step(r) for nff, r in zip(self.nffs, rel, strict=True)]
            positions = [pos for pos, _ in steps]
            velocities = [innovation / self.model.dt_s for _, innovation in steps]
        z = np.concatenate([*rel, edges])
        z_tilde = np.concatenate([np.concatenate([p, v]) for p, v in zip(positions, velocities,
                                                                           strict=True)] + [edges])
        return z, z_tilde

    def act(self, states: dict[str, VehicleState]) -> tuple[float, float]:
        """The learner's target velocity (speed_s, speed_d) for the next step."""
        p = self.params
        speed = states[self.learner].speed_s
        first = self.nffs is None
        z, z_tilde = self._observe(states)
        if first:  # no velocity estimate yet: hold the current speed and lane
            self.records.append(StepRecord(-1, "hold", "start", np.nan, np.nan, np.nan, np.nan))
            self.last_velocity = np.array([speed, 0.0])
            return speed, 0.0
        typical = self.configs.typicality(z_tilde)
        if len(self.records) == 1:
            self.pf.reset(z_tilde, self.configs)
            best_state, active = z_tilde, int(typical.argmax())
            F = 0.0
        else:
            fs = self.pf.step(z, z_tilde, self.last_velocity, self.configs)
            best = int(fs.log_weight.argmax())
            best_state, active = fs.predicted[best], int(fs.configuration[best])
            kl = free_energy.gaussian_kl(z, np.diag(self.R_obs), fs.pi_mean, fs.pi_cov)
            F = free_energy.normalised(kl, p.fe_scale_nats)
        cos = abnormality.cosine_similarity(z_tilde, best_state[None], self.model.scale)[0]
        alpha = abnormality.alpha(cos, typical[active])
        epsilon = 1.0 - alpha
        explore = epsilon >= p.rho
        if explore:
            active = self._novel_configuration(z_tilde, states, typical)
        if not self.frozen:
            if self.last is not None:
                self.q.update(*self.last, F, active, p.eta, p.gamma)  # Eq. 8
                self.configs.count_transition(self.last[0], active)
            self._remember(z_tilde, active, explore)
        if explore:
            a = self.model.n_offline + int(self.rng.integers(len(COMPASS)))
        else:
            a = self.q.best(active, self.rng)
        velocity = self.velocity(a, speed)
        self.records.append(StepRecord(active, self.action_name(a),
                                       "explore" if explore else "exploit", alpha, epsilon, F,
                                       1.0 - F))
        self.last = (active, a)
        self.last_velocity = velocity
        return float(velocity[0]), float(velocity[1])

    def _novel_configuration(self, z_tilde, states, typical) -> int:
        """D^+: the novel configuration the observation falls in, or a new one."""
        n_off = self.model.n_offline
        novel = typical[n_off:]
        fits = len(novel) and novel.max() >= self.params.novel_typicality
        m = n_off + int(novel.argmax()) if fits else None
        if self.frozen:
            return m if m is not None else int(typical.argmax())
        own = np.array([states[self.learner].speed_s, states[self.learner].speed_d])
        v_objects = np.stack([z_tilde[OBJECT_DIMS * i + 2 : OBJECT_DIMS * i + 4] + own
                              for i in range(len(self.objects))])
        if m is None:
            m = self.configs.add(z_tilde, v_objects)
            self.q.add_row(self._novel_row())
        else:
            self.configs.observe(m, z_tilde, v_objects)
        return m

    def _remember(self, z_tilde: np.ndarray, active: int, explored: bool) -> None:
        e = self.experience
        e.episode.append(self.episodes)
        e.z_tilde.append(z_tilde)
        e.configuration.append(active)
        e.explored.append(explored)

    def finish(self, outcome: str) -> None:
        """End the episode: the prior preference scores it (F = 0 overtake, 1 otherwise) and
        Eq. 8 updates the last pair with nothing after it."""
        F = 0.0 if outcome == "overtake" else 1.0
        self.terminal_free_energy = F
        if not self.frozen and self.last is not None:
            self.q.update(*self.last, F, None, self.params.eta, self.params.gamma)
        self.episodes += 1

    # --- after training ----------------------------------------------------------------------

    def snapshot(self) -> AFPModel:
        """The model as it stands now (for saving, or for a frozen copy)."""
        c = self.configs
        m = self.model
        return AFPModel(m.n_objects, m.dt_s, m.R_m2, m.n_offline, c.mean.copy(), c.cov.copy(),
                        c.object_velocity.copy(), c.counts.copy(), c.prior_cov, self.q.P,
                        m.expert_actions, m.scale)
