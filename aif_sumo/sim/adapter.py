"""One interface over SUMO's two Python APIs.

- libsumo (default): SUMO in this process, fastest; one simulation per process at most.
- traci: SUMO as a subprocess over a socket; needed for sumo-gui.

Both expose the same domain calls (`api.vehicle.getSpeed`, ...): libsumo as a module, traci as
a connection object, so everything below this line is backend-agnostic.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from aif_sumo.errors import SimulationError
from aif_sumo.scenario import Scenario, VehicleStart, route_files
from aif_sumo.sim import collision
from aif_sumo.sim.frame import RoadFrame
from aif_sumo.sim.safety import Margins
from aif_sumo.sim.traffic import OncomingTraffic

BACKENDS = ("libsumo", "traci")

# libsumo holds one simulation per process and a second start() silently discards the first,
# so the adapter keeps the process-wide owner and refuses a second one.
_libsumo_owner: Simulation | None = None

# Collision reporting the adapter relies on, whatever the scenario's sumocfg says:
# keep colliding vehicles in place (reported, not teleported) and count only real contact.
GUI_VIEW = "View #0"  # sumo-gui's one view
_SUMO_OPTIONS = [
    "--collision.action",
    "warn",
    "--collision.mingap-factor",
    "0",
    "--no-step-log",
    "true",
    "--no-warnings",
    "true",
    "--xml-validation",
    "never",  # the shipped XML is validated by the test suite, not per run
]


FLUCTUATION_S = 2.0  # how long a fluctuating object's speed takes to forget its deviation [s]

# What `_state` reads of each role vehicle (TraCI variable names): subscribed at reset, so
# that SUMO hands all of it over once per step, one call instead of seven per vehicle
_STATE_VARS = (
    "VAR_ROAD_ID",
    "VAR_LANE_INDEX",
    "VAR_LANEPOSITION",
    "VAR_LANEPOSITION_LAT",
    "VAR_POSITION",
    "VAR_SPEED",
    "VAR_SPEED_LAT",
)


def libsumo_running() -> bool:
    """Whether this process has a libsumo simulation open."""
    return _libsumo_owner is not None


def sumo_binary(gui: bool = False) -> str:
    import sumo

    return str(Path(sumo.SUMO_HOME) / "bin" / ("sumo-gui" if gui else "sumo"))


@dataclass(frozen=True)
class VehicleState:
    """A vehicle in the road frame; s is its centre (SUMO reports the front bumper)."""

    id: str
    role: str
    x: float
    y: float
    s: float  # [m] along the learner's route
    d: float  # [m] from the road's right edge, positive to the left
    speed_s: float  # [m/s]
    speed_d: float  # [m/s]
    lane: int
    length: float  # [m]
    width: float  # [m]
    road_width_m: float  # the road's width where the vehicle is: d_left = road_width_m - d
    lane_width_m: float  # the width of the lane it is on
    # its vType's margins (`safety`): what its driver keeps to a car ahead and alongside [m]
    min_gap_m: float = 2.5
    min_gap_lat_m: float = 0.6
    # d where the opposite direction's lanes begin (a two-way road; inf on a one-way one)
    centre_line_m: float = float("inf")
    # the learner's: how far ahead its sensor sees the opposite lane (`sight`) [m]
    clear_ahead_m: float = float("inf")

    def moved(self, ds: float, dd: float) -> VehicleState:
        """This state with its position moved by ds along and dd across the road (what a
        sensor reads), copied field by field: dataclasses.replace, which builds it anew
        through __init__, cost a fifth of SUMO's step for each car."""
        new = object.__new__(VehicleState)
        new.__dict__.update(self.__dict__, s=self.s + ds, d=self.d + dd)
        return new


@dataclass
class _Fluctuation:
    """An object's fluctuating speed: drawn speed [m/s], standard deviation, its generator."""

    speed: float
    sd: float
    rng: np.random.Generator
    deviation: float = 0.0  # from the drawn speed, now


@dataclass(frozen=True)
class Limits:
    """The learner vType's limits of motion (`accel`, `decel`, `maxSpeed`, `maxSpeedLat`),
    which every driver of the learner car keeps. SUMO's own driver keeps them too, and more:
    the lane's speed limit times its speedFactor; and it may brake harder, to its
    `emergencyDecel`, where a learner may not."""

    accel_mps2: float
    decel_mps2: float
    max_speed_mps: float
    max_speed_lat_mps: float

    def velocity(
        self, now_mps: float, speed_s: float, speed_d: float, dt_s: float
    ) -> tuple[float, float]:
        """The road-frame velocity (speed_s, speed_d) a car at `now_mps` along the road can
        reach within a step of `dt_s`, the nearest to the one asked for."""
        low = max(now_mps - self.decel_mps2 * dt_s, 0.0)
        high = min(now_mps + self.accel_mps2 * dt_s, self.max_speed_mps)
        lat = self.max_speed_lat_mps
        return float(np.clip(speed_s, low, max(low, high))), float(np.clip(speed_d, -lat, lat))


class Simulation:
    """A scenario running in SUMO, reset per episode to a sampled start state.

    Use as a context manager; `reset` places the vehicles, `step` advances one step, and the
    learner car (when not driven by SUMO's expert) follows `drive_learner`.
    """

    def __init__(
        self, scenario: Scenario, backend: str = "libsumo", gui: bool = False, seed: int = 0
    ):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, not {backend!r}")
        if gui and backend != "traci":
            raise ValueError("sumo-gui needs backend='traci'")
        self.scenario = scenario
        self.backend = backend
        self.step_length_s = scenario.step_length_s
        self.frame = RoadFrame.from_net(
            scenario.net_file, scenario.route_edges[scenario.learner.route]
        )
        self._roles = {v.id: v.role for v in scenario.vehicles}
        self._oncoming: set[str] = set()  # the oncoming cars on the road now
        self._dims: dict[str, tuple[float, float]] = {}
        # SUMO's margins per role vehicle, from its vType (the learner car's from the
        # learner vType, whoever drives it): what a safe pass keeps (`safety`)
        self.margins: dict[str, Margins] = {}
        self._arrived: set[str] = set()  # role vehicles that reached their route's end
        self._lane_changes: dict[str, tuple[float, int]] = {}  # due per object: (time, lane)
        self._start_s = 0.0
        self._fluctuating: dict[str, _Fluctuation] = {}
        self._limits: Limits | None = None  # the learner vType's, read at each reset
        self._off_road = False
        self._tmp = Path(tempfile.mkdtemp(prefix="aif_sumo_"))
        cmd = [sumo_binary(gui), "-c", str(scenario.sumocfg), "--seed", str(seed), *_SUMO_OPTIONS]
        if scenario.oncoming:  # the adapter realises the oncoming flows itself (`traffic`)
            cmd += ["--route-files", ",".join(_without_oncoming_flows(scenario, self._tmp))]
        if gui:  # run at once, as fast as it can, and close with the simulation
            cmd += ["--start", "--quit-on-end", "--delay", "0", "--window-size", "900,420"]
        self._frames: Path | None = None
        self.command = cmd
        self._proc = None
        try:
            self.api = self._start_libsumo(cmd) if backend == "libsumo" else self._start_traci(cmd)
        except BaseException:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise
        # The empty scene every episode starts from: loadState is ~3x faster than load() or
        # close() + start() (`make bench` measures all three).
        for vid in self.api.vehicle.getIDList() + tuple(self.api.simulation.getLoadedIDList()):
            if vid in self._roles:
                self.api.vehicle.remove(vid)
        self._state_file = str(self._tmp / "empty.xml")
        self.api.simulation.saveState(self._state_file)
        self.traffic = OncomingTraffic(self.api, scenario) if scenario.oncoming else None

    def _start_libsumo(self, cmd):
        global _libsumo_owner
        if _libsumo_owner is not None:
            raise SimulationError(
                f"a libsumo simulation of {_libsumo_owner.scenario.name!r} is already running in "
                "this process: close it first, or use backend='traci' for a second one"
            )
        import libsumo
        from libsumo import constants

        self._vars = tuple(getattr(constants, name) for name in _STATE_VARS)
        try:
            libsumo.start(cmd)
        except libsumo.TraCIException as e:
            raise SimulationError(f"{self.scenario.sumocfg}: SUMO did not start ({e})") from None
        _libsumo_owner = self
        return libsumo

    def _start_traci(self, cmd):
        import sumolib
        import traci
        from traci import constants

        self._vars = tuple(getattr(constants, name) for name in _STATE_VARS)
        port = sumolib.miscutils.getFreeSocketPort()
        # Starting sumo ourselves and connecting with a short retry avoids traci.start's
        # fixed one-second wait.
        log = self._tmp / "sumo.log"  # a file, not a pipe: a full pipe would stall SUMO
        with open(log, "w") as err:
            self._proc = subprocess.Popen(
                [*cmd, "--remote-port", str(port)], stdout=subprocess.DEVNULL, stderr=err
            )
        label = f"aif_sumo_{port}"
        deadline = time.monotonic() + 30
        while True:
            try:  # one attempt per call: traci's own retry loop prints to stdout
                traci.connect(port, numRetries=0, proc=self._proc, label=label)
                break
            except Exception as e:  # libsumo, once imported, swaps traci's exception classes
                if self._proc.poll() is not None or time.monotonic() > deadline:
                    self._proc.kill()
                    self._proc.wait()
                    err = [
                        line
                        for line in log.read_text(errors="replace").splitlines()
                        if line.startswith("Error")
                    ][:1]
                    raise SimulationError(
                        f"{self.scenario.sumocfg}: SUMO did not start ({''.join(err) or e})"
                    ) from None
                time.sleep(0.01)
        return traci.getConnection(label)

    # --- episode -------------------------------------------------------------------------

    def reset(self, starts: list[VehicleStart]) -> None:
        """Start a new episode with the vehicles placed as `starts` says."""
        api = self.api
        api.simulation.loadState(self._state_file)
        api.simulation.clearPending()  # a failed insertion must not haunt the next episode
        # Inserted at rest, so SUMO's insertion checks cannot refuse a close start, then given
        # their speed for the first step.
        for v in starts:
            api.vehicle.add(
                v.id,
                v.route,
                typeID=v.type,
                depart="now",
                departLane=str(v.lane),
                departPos=f"{v.pos_m:.3f}",
                departSpeed="0",
            )
        oncoming = []
        learner_start = next(v for v in starts if v.id == self.scenario.learner.id)
        if self.traffic is not None:
            oncoming = self.traffic.fill(learner_start.traffic_seed or 0)
        api.simulationStep()
        self._start_s = api.simulation.getTime()
        self._oncoming = set()
        for vid, speed in oncoming:
            api.vehicle.setPreviousSpeed(vid, speed)
        self._track_oncoming()
        self._lane_changes = {v.id: v.lane_change for v in starts if v.lane_change}
        self._fluctuating = {
            v.id: _Fluctuation(
                v.speed_mps, v.fluctuation[0], np.random.default_rng(v.fluctuation[1])
            )
            for v in starts
            if v.fluctuation
        }
        self._arrived = set()
        present = set(api.vehicle.getIDList())
        missing = [v.id for v in starts if v.id not in present]
        if missing:
            raise SimulationError(
                f"{self.scenario.name}: SUMO could not insert {', '.join(missing)} at the sampled "
                "start (check the aif.start.* ranges)"
            )
        for v in starts:
            api.vehicle.setPreviousSpeed(v.id, v.speed_mps)
            # SUMO draws a speed factor per inserted vehicle from its one generator, which
            # would make an episode depend on the episodes run before it in this SUMO: each
            # vehicle drives at its vType's mean instead (episodes vary by aif.start.*)
            api.vehicle.setSpeedFactor(v.id, api.vehicletype.getSpeedFactor(v.type))
            vtype = self.scenario.learner.type if v.id == self.scenario.learner.id else v.type
            self._measure(v.id, vtype)
            if self._roles[v.id] == "object":
                api.vehicle.setMaxSpeed(v.id, v.speed_mps)  # objects keep their sampled speed
            if v.lat_alignment:
                api.vehicle.setLateralAlignment(v.id, v.lat_alignment)
        learner = self.scenario.learner.id
        if self._frames is not None:
            self._frames.mkdir(parents=True, exist_ok=True)
            api.gui.trackVehicle(GUI_VIEW, learner)
            api.gui.setZoom(GUI_VIEW, 1500)
        if next(v.type for v in starts if v.id == learner) != self.scenario.expert_type:
            # The learner is ours: no SUMO safety checks, so that collisions really happen.
            api.vehicle.setSpeedMode(learner, 0)
            api.vehicle.setLaneChangeMode(learner, 0)
        vtype = self.scenario.learner.type
        self._limits = Limits(
            api.vehicletype.getAccel(vtype),
            api.vehicletype.getDecel(vtype),
            api.vehicletype.getMaxSpeed(vtype),
            api.vehicletype.getMaxSpeedLat(vtype),
        )
        for v in starts:  # last: subscribing reads the values as they are now
            api.vehicle.subscribe(v.id, self._vars)
        self._off_road = False

    @property
    def time_s(self) -> float:
        return self.api.simulation.getTime()

    def record_frames(self, folder: Path | None) -> None:
        """sumo-gui only: from the next episode on, a screenshot of the view following the
        learner after every step, `folder/00000.png` on (None stops)."""
        self._frames = None if folder is None else Path(folder)
        self._frame = 0

    def step(self) -> None:
        if self._frames is not None:  # sumo-gui saves it at the end of the coming step
            self.api.gui.screenshot(GUI_VIEW, str(self._frames / f"{self._frame:05d}.png"))
            self._frame += 1
        try:
            self._change_lanes()
            self._fluctuate()
            if self.traffic is not None:
                self.traffic.enter(self.api.simulation.getTime() - self._start_s)
            self.api.simulationStep()
            arrived = self.api.simulation.getArrivedIDList()
            self._arrived.update(arrived)
            if self.traffic is not None:
                self._oncoming.difference_update(arrived)
                self._track_oncoming()
        except Exception as e:  # libsumo.TraCIException | traci.TraCIException
            # SUMO steps, then fails to read a subscribed vehicle it has lost: say which
            self._check_present(set(self.api.vehicle.getIDList()))
            raise SimulationError(f"{self.scenario.name}: SUMO step failed ({e})") from None

    def _change_lanes(self) -> None:
        """Move each object whose lane change is due into its lane: a cut-in, which avoids
        an immediate collision and nothing more (SUMO's laneChangeMode 0b01_0000_0000: it
        does not wait for the gap a careful driver would leave)."""
        if not self._lane_changes:  # most steps: no call into SUMO at all
            return
        elapsed = self.api.simulation.getTime() - self._start_s
        for vid, (when, lane) in list(self._lane_changes.items()):
            if elapsed >= when and vid not in self._arrived:
                self.api.vehicle.setLaneChangeMode(vid, 0b01_0000_0000)
                self.api.vehicle.changeLane(vid, lane, 1e6)  # held for the rest of the episode
                del self._lane_changes[vid]

    def _fluctuate(self) -> None:
        """The objects with a fluctuating speed: an Ornstein-Uhlenbeck process about the
        drawn speed (time constant FLUCTUATION_S), from the episode's own seed. (SUMO's
        vType sigma would draw from a generator every episode in this SUMO shares.)"""
        keep = np.exp(-self.step_length_s / FLUCTUATION_S)
        for vid, f in self._fluctuating.items():
            if vid in self._arrived:
                continue
            f.deviation = keep * f.deviation + f.sd * np.sqrt(1 - keep**2) * f.rng.standard_normal()
            self.api.vehicle.setMaxSpeed(vid, max(f.speed + f.deviation, 0.5))

    def _track_oncoming(self) -> None:
        """Subscribe to the oncoming cars that entered the road in the last step."""
        for vid in self.api.simulation.getDepartedIDList():
            if vid in self._roles or vid in self._oncoming:
                continue
            self._oncoming.add(vid)
            self._measure(vid, self.api.vehicle.getTypeID(vid))
            self.api.vehicle.subscribe(vid, self._vars)

    def _measure(self, vid: str, vtype: str) -> None:
        """Keep vehicle `vid`'s size and the margins of vType `vtype` (`safety`: the
        learner is judged by the learner vType's, whoever drives it)."""
        api = self.api
        self._dims[vid] = (api.vehicle.getLength(vid), api.vehicle.getWidth(vid))
        self.margins[vid] = Margins(
            api.vehicletype.getMinGap(vtype), api.vehicletype.getMinGapLat(vtype)
        )

    def states(self) -> dict[str, VehicleState]:
        """Road-frame state of every role vehicle still in the simulation; one that left it
        other than by reaching its route's end (removed, teleported away) is an error."""
        subscribed = self.api.vehicle.getAllSubscriptionResults()
        states = {
            vid: self._state(vid, subscribed[vid])
            for vid in self.api.vehicle.getIDList()
            if vid in self._roles
        }
        if len(states) < len(self._roles):
            self._check_present(set(states))
        # off the learner's route (beyond its end): not on its road; by id, as a set of strings
        # iterates in an order each process draws anew (its hash seed)
        for vid in sorted(self._oncoming):
            if vid in subscribed and (state := self._state(vid, subscribed[vid], "oncoming")):
                states[vid] = state
        return states

    def _check_present(self, present: set[str]) -> None:
        vanished = set(self._roles) - present - self._arrived
        if vanished:
            raise SimulationError(
                f"{self.scenario.name}: vehicle {', '.join(sorted(vanished))} left the "
                f"simulation at {self.time_s:g} s before the end of its route"
            )

    def _state(self, vid: str, values: dict | None = None, oncoming: str = "") -> VehicleState:
        """`values`: the vehicle's subscription results this step (read here if None).
        `oncoming`: "oncoming" for an oncoming car, which faces the other way; None when it
        is off the learner's road."""
        values = values if values is not None else self.api.vehicle.getSubscriptionResults(vid)
        edge, lane, pos, lat, (x, y), speed, speed_lat = (values[v] for v in self._vars)
        length, width = self._dims[vid]
        margins = self.margins[vid]
        try:
            s, d = self.frame.to_road(edge, lane, pos, lat)
        except KeyError:
            if oncoming:
                return None
            raise SimulationError(
                f"{self.scenario.name}: vehicle {vid!r} is on {edge!r}, off the learner's route"
            ) from None
        facing = -1 if oncoming else 1  # SUMO reports speeds in the car's own direction
        return VehicleState(
            id=vid,
            role=oncoming or self._roles[vid],
            x=x,
            y=y,
            s=s - facing * length / 2,
            d=d,
            speed_s=facing * speed,
            speed_d=facing * speed_lat,
            lane=self.frame.road_lane(edge, lane),
            length=length,
            width=width,
            road_width_m=self.frame.road_width_m(edge),
            lane_width_m=self.frame.lane_width(edge, lane),
            min_gap_m=margins.min_gap_m,
            min_gap_lat_m=margins.min_gap_lat_m,
            centre_line_m=self.frame.centre_line(edge),
        )

    def drive_learner(self, speed_s: float, speed_d: float, me: VehicleState | None = None) -> None:
        """Ask the learner car for a road-frame velocity [m/s] over the next step.

        The car gets what its vType allows (`Limits`; speed mode 0 would let it jump to any
        speed): along the road within `accel` and `decel` of its speed now, between 0 (SUMO
        cars do not reverse) and `maxSpeed`; across it at most `maxSpeedLat`. A lateral move
        that would put the car's footprint past the road's edge marks it as off the road.
        `me`: the learner's state this step, if the caller has read it already.
        """
        vid = self.scenario.learner.id
        me = me if me is not None else self._state(vid)
        speed_s, speed_d = self._limits.velocity(me.speed_s, speed_s, speed_d, self.step_length_s)
        dd = speed_d * self.step_length_s
        if me.d + dd - me.width / 2 < 0 or me.d + dd + me.width / 2 > me.road_width_m:
            self._off_road = True
        self.api.vehicle.setSpeed(vid, speed_s)
        self.api.vehicle.changeSublane(vid, dd)

    @property
    def learner_off_road(self) -> bool:
        return self._off_road

    def collisions(
        self, states: dict[str, VehicleState] | None = None
    ) -> list[collision.Collision]:
        """Collisions of the learner car this step: SUMO's reports and footprint overlaps,
        one per pair (SUMO's report wins)."""
        learner = self.scenario.learner.id
        found = {}
        for c in self.api.simulation.getCollisions():
            if learner in (c.collider, c.victim):
                other = c.victim if c.collider == learner else c.collider
                kind = collision.HEAD_ON if other in self._oncoming else c.type
                found.setdefault(other, collision.from_sumo(c.collider, c.victim, kind))
        states = states if states is not None else self.states()
        me = states.get(learner)
        if me is not None:
            for other, o in states.items():
                if other == learner or other in found:
                    continue
                kind = collision.footprint_kind(
                    me.s - o.s, me.d - o.d, (me.length + o.length) / 2, (me.width + o.width) / 2
                )
                if kind:
                    kind = collision.HEAD_ON if o.role == "oncoming" else kind
                    found[other] = collision.Collision(learner, other, kind, "footprint")
        return list(found.values())

    def close(self) -> None:
        global _libsumo_owner
        if self.api is None:
            return
        try:
            self.api.close()
        finally:
            self.api = None
            if _libsumo_owner is self:
                _libsumo_owner = None
            if self._proc is not None:
                self._proc.wait(timeout=10)
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _without_oncoming_flows(scenario: Scenario, folder: Path) -> list[str]:
    """Copies of the scenario's route files without its oncoming `<flow>`s, which the
    adapter realises itself: the files SUMO is started with."""
    oncoming = {f.id for f in scenario.oncoming}
    copies = []
    for k, path in enumerate(route_files(scenario.sumocfg)):
        tree = ElementTree.parse(path)
        root = tree.getroot()
        for flow in [el for el in root.iter("flow") if el.get("id") in oncoming]:
            root.remove(flow)
        copy = folder / f"{k}.{path.name}"
        tree.write(copy)
        copies.append(str(copy))
    return copies
