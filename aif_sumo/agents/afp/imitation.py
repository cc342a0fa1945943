"""Acting as the expert did (the actions A^E of Eq. 6): the expert's action in a
configuration, applied where the learner is.

An expert action is the expert's mean acceleration and lateral speed in its configuration.
Applied as it is, the learner drifts from the line the expert drove; so imitating also
closes the offset from where the expert was across the road (by the room to both edges,
shifted by how far along each object is, as the configuration's Gaussian relates them), and
the gap to the object nearest ahead at the expert's own closing speed (README, "our
reading").
"""

from __future__ import annotations

import numpy as np

from aif_sumo import observation
from aif_sumo.agents.afp.params import AFPParams
from aif_sumo.models.first_person import OBJECT_DIMS


class Imitation:
    """The expert's actions of a model's offline configurations, as velocities.

    expert_actions: (M, 2) as [accel_s [m/s²], speed_d [m/s]]; mean: (M, D), cov: (M, D, D)
    the configurations' FP state."""

    def __init__(
        self,
        expert_actions: np.ndarray,
        mean: np.ndarray,
        cov: np.ndarray,
        n_objects: int,
        dt_s: float,
        params: AFPParams,
    ):
        self.n_objects, self.dt_s, self.params = n_objects, dt_s, params
        self.actions = [tuple(map(float, a)) for a in expert_actions]
        # the expert's room to the road's edges in each of its configurations, and how fast
        # each object came towards it there (relative speed along the road)
        self.room = mean[:, OBJECT_DIMS * n_objects :].tolist()
        self.closing = mean[:, [OBJECT_DIMS * i + 2 for i in range(n_objects)]]
        self.offset_given_gap = conditional_offset(mean, cov, n_objects)

    def velocity(
        self,
        a: int,
        speed_mps: float,
        room: tuple[float, float],
        z_tilde: np.ndarray | None = None,
        lane_width_m: float = observation.REFERENCE_LANE_M,
        last_accel_s: float = 0.0,
    ):
        """The target road-frame velocity (speed_s, speed_d) [m/s] of the expert's action in
        configuration a at the current speed and room to the road's edges
        (`observation.room`, on lanes `lane_width_m` wide), closing on the object nearest
        ahead (in z̃) at the expert's relative speed to it there, the last step's
        acceleration along the road having been `last_accel_s` [m/s²]."""
        p = self.params
        accel_s, speed_d = self.actions[a]
        (right, left), (to_right, to_left) = self.room[a], room
        # how far to the left the expert was: by the room on both sides, so that room
        # beyond the cap on one side (a wide road) leaves the other side to tell
        offset = 0.5 * ((right - to_right) - (left - to_left))
        if z_tilde is not None and p.gap_conditioning:
            mu, beta, lo, hi = self.offset_given_gap
            gaps = np.clip(z_tilde[0 : OBJECT_DIMS * self.n_objects : OBJECT_DIMS], lo[a], hi[a])
            offset += p.gap_conditioning * float(beta[a] @ (gaps - mu[a]))
        # the room is told in reference-lane metres: the road's own metres for the move
        speed_d += p.position_gain_per_s * offset * lane_width_m / observation.REFERENCE_LANE_M
        speed = speed_mps + accel_s * self.dt_s
        ahead = None if z_tilde is None else nearest_ahead(z_tilde, self.n_objects)
        if ahead is not None and p.closing_gain_per_s:
            # relative speed = the object's − ours: closing faster than the expert did
            # (more negative) slows us down
            rel = z_tilde[OBJECT_DIMS * ahead + 2]
            speed += p.closing_gain_per_s * self.dt_s * (rel - self.closing[a, ahead])
        if p.imitation_speed_steps:
            # within `imitation_speed_steps` compass steps of its own speed, and at most that
            # above where holding the last step's acceleration would take it (holding none
            # after speeding up): as smooth as `comfort` prefers; a brake is never put off
            reach = p.imitation_speed_steps * p.speed_step_mps
            on = speed_mps + last_accel_s * self.dt_s
            speed = min(max(speed, speed_mps - reach), min(speed_mps, on) + reach)
        return max(speed, 0.0), speed_d


def conditional_offset(mean: np.ndarray, cov: np.ndarray, n_objects: int):
    """Per configuration, how far to the left the expert was given how far along the road
    each object was, by the room on both sides as `Imitation.velocity` tells it, x = (right −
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


def nearest_ahead(z_tilde: np.ndarray, n_objects: int) -> int | None:
    """The object nearest ahead of the learner along the road in z̃, if any is ahead."""
    ds = z_tilde[0 : OBJECT_DIMS * n_objects : OBJECT_DIMS]
    ahead = np.flatnonzero(ds > 0)
    return None if not len(ahead) else int(ahead[np.argmin(ds[ahead])])
