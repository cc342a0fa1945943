"""The AFP agent's settings: what [online] (with [offline] nff_Q_m2 and the compass actions
of [protocol]) sets for it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from aif_sumo.config import Config
from aif_sumo.models.first_person import EDGE_DIMS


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
    preference_horizon_s: float  # 0: no preference over observations (the paper's agent)
    preference_weight: float
    preference_floor: float  # the least P(a | row) the preference counts
    comfort_weight: float  # 0: no preference for smooth controls
    imitation_speed_steps: float  # 0: an expert action's speed change is not limited
    oncoming_risk: str  # "none", "seen", "phantom" or "unseen" (`preference.oncoming_risk`)
    phantom_speed_mps: float
    unseen_density_per_km: float
    occupancy_cell_m: float
    epistemic_weight: float  # 0: no epistemic term
    epistemic_horizon_s: float
    epistemic_threshold_nats: float
    escape_horizon_s: float  # 0: the way back is not judged
    clearance_spare_s: float
    risk_predictor: str  # "delivered" or "belief"
    outcome_rows: str  # "novel" or "every"
    line_stop: bool  # a move out stops first at the centre line (`preference.lane_stops`)
    # what the frozen agent sets ([eval] afp_*, `frozen`); while training none: a D^+ row is
    # drawn from as P(a | D^+)^precision, renormalised (1: the exploration of Eq. 6)
    action_precision: float = 1.0
    expert_weight: float = 0.0  # 0: no preference for what the expert saw
    expert_units: float = 3.0
    remember_seen: bool = False  # an oncoming car seen stays in the belief once hidden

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
        return cls(
            **values,
            novel_radius=c.novel_radius[n_objects - 1],
            nff_Q_m2=config.offline.nff_Q_m2,
            speed_step_mps=p.speed_step_mps,
            lateral_mps=p.lateral_mps,
        )

    def frozen(self, config: Config) -> AFPParams:
        """These settings as the frozen agent plays with them ([eval] afp_*): the test's
        action precision, the preference for what the expert saw and the remembered car."""
        e = config.eval
        return dataclasses.replace(
            self,
            action_precision=e.afp_precision,
            expert_weight=e.afp_expert_weight,
            expert_units=e.afp_expert_units,
            remember_seen=e.afp_remember_seen,
        )

    def floor(self, n_objects: int) -> np.ndarray:
        """The floor per observed dimension (see `observation_indices`)."""
        along, across = self.position_floor_m
        return np.array([along, across] * n_objects + [across] * EDGE_DIMS)
