"""Preferences over what the agent will see: the risk term of the expected free energy.

Our extension beyond the paper, whose agent prefers nothing but the outcome's F. Active
inference acts to bring about the observations it prefers; this agent prefers to see its
vType's margins kept (SUMO's `minGapLat` to a car alongside, `minGap` to a car in line,
`safety`) and its body on the road. For a candidate action it predicts what it would see
over the next steps: the objects where its filters put them (z̃) and moving at the velocities
its sensors deliver, itself at the action's velocity until it is on the next lane's centre
that way (where a driver's lateral move ends: held on, it kept the car 1.5 m plus its half
width from any edge, parked it half a metre off its lane's centre, and every pass from there
broke `minGapLat`) and for one step at least (a command holds for the step: ended on a
centre a few centimetres off, the move let it cut back in beside the car it had just
passed), the room to the edges moving with it (velocities its NFFs estimated from positions
swung by metres per second on a sensor noisier than the one it learned with, and the
preference then steered it into the cars). The
risk of the action is how many of those steps break a preference (a preferred observation
has probability 1, any other 0, so the risk is the count of predicted dispreferred steps);
`choose` weighs it (and the preference for smooth controls, `comfort`) against the
action's log-probability in its row.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aif_sumo import observation
from aif_sumo.models.first_person import EDGE_DIMS, OBJECT_DIMS
from aif_sumo.sim import VehicleState


def bodies(me: VehicleState, objects: list[VehicleState]) -> tuple:
    """What `risk` needs of the cars' sizes and vType margins (half_length, half_width,
    gap_ahead, gap_behind, gap_lat, edge_m), from their states."""
    return (
        np.array([(me.length + o.length) / 2 for o in objects]),
        np.array([(me.width + o.width) / 2 for o in objects]),
        me.min_gap_m,
        np.array([o.min_gap_m for o in objects]),
        me.min_gap_lat_m,
        me.width / 2,
    )


ON_CENTRE_M = 0.05  # nearer its lane's centre than this, a car is on it


def lane_stops(me: VehicleState, at_line: bool = False) -> np.ndarray:
    """(right, left): how far the learner moves across before it is on the next lane's centre
    that way [m] (the road's lanes as wide as its own); inf where no centre lies that way,
    the road's edge then bounding the move. `at_line`, on a two-way road: a move out towards
    the opposite lane stops first with the learner's side on the centre line, where a driver
    looks past the car ahead without leaving its lane (`[online] line_stop`)."""
    lanes = max(1, round(me.road_width_m / me.lane_width_m))
    centres = (np.arange(lanes) + 0.5) * me.lane_width_m
    right = me.d - centres[centres < me.d - ON_CENTRE_M]
    left = centres[centres > me.d + ON_CENTRE_M] - me.d
    if at_line and observation.two_way(me):
        line = me.centre_line_m - me.width / 2 - me.d
        left = np.append(left, line) if line > ON_CENTRE_M else left
    return np.array([right.min(initial=np.inf), left.min(initial=np.inf)])


def relative_velocities(me: VehicleState, objects: list[VehicleState]) -> np.ndarray:
    """(n, 2): each object's velocity relative to the learner's (along, across) [m/s], as
    delivered."""
    return np.array(
        [(o.speed_s - me.speed_s, o.speed_d - me.speed_d) for o in objects], dtype=float
    ).reshape(len(objects), 2)


def moving_as_delivered(z_tilde: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """What `risk` predicts from: z̃ with the objects' relative velocities `closing` (n, 2)
    in place of the estimated ones."""
    z = z_tilde.copy()
    n = len(closing)
    z[: OBJECT_DIMS * n].reshape(n, OBJECT_DIMS)[:, 2:4] = closing
    return z


def risks(
    me: VehicleState,
    objects: list[VehicleState],
    velocities,
    dt_s: float,
    steps: int,
    stops: np.ndarray,
) -> np.ndarray:
    """`risk` of each of `velocities`, predicted from the states themselves (positions and
    speeds as delivered, not an agent's estimates), the move across ending `stops` (right,
    left) [m] away (`lane_stops`, or never before the road's edge): (len(velocities),)."""
    at = np.array([(o.s - me.s, o.d - me.d) for o in objects]).reshape(len(objects), 2)
    seen = np.hstack([at, relative_velocities(me, objects)]).ravel()
    z = np.concatenate([seen, observation.room_of(me)])
    own, b = np.array([me.speed_s, me.speed_d]), bodies(me, objects)
    scale = observation.REFERENCE_LANE_M / me.lane_width_m
    return np.array(
        [
            risk(z, own, np.asarray(v, dtype=float), *b, stops, scale, dt_s, steps)
            for v in velocities
        ]
    )


@njit(cache=True)
def risk(
    z_tilde,
    own,
    velocity,
    half_length,
    half_width,
    gap_ahead,
    gap_behind,
    gap_lat,
    edge_m,
    stops,
    room_scale,
    dt_s,
    steps,
):
    """How many of the next `steps` steps of `dt_s` break a preference if the learner holds
    `velocity` (speed_s, speed_d) [m/s] from now, its current velocity being `own`, its move
    across ending `stops` (right, left) [m] from where it is (`lane_stops`).

    z_tilde: (OBJECT_DIMS n + 2,) per object (Δs, Δd, relative speed along, across), then the
    room to the right and left edges [reference-lane m]; half_length, half_width: (n,) the
    sums of the learner's and each object's half length and half width [m]; gap_ahead: the
    learner's minGap, gap_behind: (n,) each object's, gap_lat: the learner's minGapLat [m];
    edge_m: the learner's half width [m]; room_scale: reference-lane m per road m."""
    n = len(half_length)
    e = OBJECT_DIMS * n
    # the command holds for a whole step: the move ends on a centre no sooner than that
    step = abs(velocity[1]) * dt_s
    right_stop, left_stop = max(stops[0], step), max(stops[1], step)
    broken = 0
    for k in range(1, steps + 1):
        t = k * dt_s
        across = min(max(velocity[1] * t, -right_stop), left_stop)
        bad = False
        for i in range(n):
            b = OBJECT_DIMS * i
            # the object's own velocity is its relative one plus ours; held, as ours is
            ds = z_tilde[b] + (z_tilde[b + 2] + own[0] - velocity[0]) * t
            dd = z_tilde[b + 1] + (z_tilde[b + 3] + own[1]) * t - across
            if abs(ds) < half_length[i]:  # alongside: the lateral gap
                if abs(dd) - half_width[i] < gap_lat:
                    bad = True
            elif abs(dd) < half_width[i]:  # in line: the follower's gap
                gap = abs(ds) - half_length[i]
                if gap < (gap_ahead if ds > 0 else gap_behind[i]):
                    bad = True
        right = z_tilde[e] + across * room_scale
        left = z_tilde[e + 1] - across * room_scale
        if min(right, left) < edge_m * room_scale:
            bad = True
        broken += bad
    return broken


def predicted(
    z_tilde: np.ndarray,
    me: VehicleState,
    velocity: tuple[float, float],
    stops: np.ndarray,
    t_s: float,
    dt_s: float,
    room_scale: float,
) -> np.ndarray:
    """z̃ `t_s` on if the learner holds `velocity` from now, as `risk` predicts it: the objects
    moving at their relative velocities in `z_tilde` (held, as the learner's is: those of
    now are theirs less the learner's new one), its move across ending `stops` away."""
    n = (len(z_tilde) - EDGE_DIMS) // OBJECT_DIMS
    e = OBJECT_DIMS * n
    step = abs(velocity[1]) * dt_s
    across = min(max(velocity[1] * t_s, -max(stops[0], step)), max(stops[1], step))
    z = z_tilde.copy()
    rel = z[:e].reshape(n, OBJECT_DIMS)
    rel[:, 2] += me.speed_s - velocity[0]
    rel[:, 3] += me.speed_d - velocity[1]
    rel[:, 0] += rel[:, 2] * t_s
    rel[:, 1] += (z_tilde[3:e:OBJECT_DIMS] + me.speed_d) * t_s - across
    z[e] += across * room_scale
    z[e + 1] -= across * room_scale
    return z


def expert_prior(mean, cov, n_objects: int, floor_m: np.ndarray, floor_mps: float) -> tuple:
    """(dims, mean, cov_inv) of the expert's configurations (M, D) over what a pass is told
    by: the objects' positions, the room to the edges and the objects' speeds along the road
    relative to the learner's, each marginal floored (`floor_m` the positions', as the
    configurations are, `floor_mps` the speeds': SUMO drives them to the centimetre)."""
    positions = [OBJECT_DIMS * i + k for i in range(n_objects) for k in (0, 1)]
    edges = [OBJECT_DIMS * n_objects + k for k in range(EDGE_DIMS)]
    speeds = [OBJECT_DIMS * i + 2 for i in range(n_objects)]
    dims = np.array(positions + edges + speeds)
    floor = np.concatenate([floor_m, np.full(n_objects, floor_mps)])
    marginal = np.asarray(cov)[:, dims][:, :, dims] + np.diag(floor**2)
    return dims, np.ascontiguousarray(np.asarray(mean)[:, dims]), np.linalg.inv(marginal)


def choose(log_p: np.ndarray, cost: np.ndarray) -> int:
    """The action of least expected free energy, G(a) = cost(a) − log P(a | row) (the first
    of equals), cost(a) the weighted count of its predicted dispreferred observations: the
    row's own preference, overruled where a break is predicted. log_p, cost: (A,)."""
    return int(np.argmax(log_p - cost))


# --- against oncoming traffic ----------------------------------------------------------------


@njit(cache=True)
def oncoming_risk(
    on,
    velocity,
    stops,
    me_d,
    centre_m,
    me_half_width,
    half_length,
    half_width,
    gap_lat,
    objects,
    object_clear_m,
    lateral_mps,
    clearance_s,
    escape_s,
    dt_s,
    steps,
    unseen_log,
    cell_m,
    unseen_mps,
    visible_m,
):
    """How many of the next `steps` steps of `dt_s` break the preference over oncoming car
    `on` if the learner holds `velocity` (speed_s, speed_d) [m/s] from now, its move across
    ending `stops` (right, left) [m] away (`lane_stops`).

    A step breaks it when the two touch or, alongside, keep less than the learner's minGapLat
    `gap_lat`; when the learner is back in its own lane at that step, having been over the
    centre line `centre_m` the step before, with less than `clearance_s` to the oncoming car
    (front to front at their closing speed, as the rollout judges it: `safety`); and, over
    the centre line, when it has no way back: the time to get past the objects it is beside
    (their `object_clear_m` ahead of it: its rear past their front by the minGap behind
    them), then back over the line at `lateral_mps`, is more than `escape_s` (0: not
    judged), or leaves the oncoming car less than `clearance_s`.

    on: (Δs, Δd) relative to the learner and its own velocity (speed_s, speed_d) [m/s], as
    delivered; me_d: the learner's d [m], me_half_width its half width; half_length,
    half_width: the sums of the two cars' halves [m]; objects: (n, 3) each object's Δs [m]
    and speed_s [m/s] and its half length summed with the learner's [m].

    Cars it cannot see count too, where the agent believes they may be (`occupancy`):
    `unseen_log`, the running sums of log(1 − p) over the cells of `cell_m` ahead of its eye
    (a single 0: none), and `unseen_mps` their speed along the road (the fast end of the
    traffic's, negative). An out-over-the-line step then counts the probability that one of
    them comes within the clearance of the return (its front nearer than the way back and
    the clearance at the closing speed), but for the cells its eye will have seen by then
    (`visible_m`, per step, how far along the lane, in the cells' frame of now): a car there
    it will see, and turn back from while it still can. The expected count of dispreferred
    steps."""
    step = abs(velocity[1]) * dt_s
    right_stop, left_stop = max(stops[0], step), max(stops[1], step)
    closing = velocity[0] - on[2]
    was_out = me_d + me_half_width > centre_m
    broken = 0.0
    for k in range(1, steps + 1):
        t = k * dt_s
        across = min(max(velocity[1] * t, -right_stop), left_stop)
        d = me_d + across
        out = d + me_half_width > centre_m
        ds = on[0] + (on[2] - velocity[0]) * t
        dd = on[1] + on[3] * t - across
        bad = abs(ds) < half_length and abs(dd) - half_width < gap_lat
        if was_out and not out and ds > 0 and closing > 0:
            bad = bad or (ds - half_length) / closing < clearance_s
        unseen = 0.0
        if out and escape_s > 0:
            back = _way_back_s(objects, object_clear_m, velocity[0], t)
            back += (d + me_half_width - centre_m) / lateral_mps
            if back > escape_s:
                bad = True
            else:
                if closing > 0:
                    gap = on[0] + (on[2] - velocity[0]) * (t + back) - half_length
                    bad = bad or gap / closing < clearance_s
                reach = (velocity[0] - unseen_mps) * (t + back + clearance_s)
                cells = min(int(np.ceil(reach / cell_m)), len(unseen_log) - 1)
                seen = min(int(visible_m[k - 1] // cell_m), len(unseen_log) - 1)
                if cells > seen:
                    unseen = 1.0 - np.exp(unseen_log[cells] - unseen_log[max(seen, 0)])
        broken += 1.0 if bad else unseen
        was_out = out
    return broken


@njit(cache=True)
def _way_back_s(objects, clear_m, speed_s, t):
    """The time from `t` until the learner, at `speed_s`, is past every object it is beside
    or not yet clear of (its rear `clear_m` past their front); 0 behind them all (it can drop
    back); inf where it is not faster than one it must pass."""
    need = 0.0
    for i in range(len(objects)):
        rel = objects[i, 0] + (objects[i, 1] - speed_s) * t  # the object's Δs at t
        if rel >= objects[i, 2]:
            continue  # ahead of the learner: it drops back behind
        to_go = rel + objects[i, 2] + clear_m[i]
        if to_go <= 0:
            continue  # passed and clear
        if speed_s <= objects[i, 1]:
            return np.inf
        need = max(need, to_go / (speed_s - objects[i, 1]))
    return need
