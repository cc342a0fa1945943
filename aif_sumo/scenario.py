"""A scenario is a plain SUMO configuration whose vehicles carry roles as `<param>`s.

Roles (`aif.role`) sit on a vehicle or on its vType:
- `expert`: the vType the demonstrator drives (SUMO's own SL2015 driver);
- `learner`: the ego vehicle, driven by the expert in demos and by an agent online;
- `object`: a dynamic vehicle the learner sees (one or more): a slower one to overtake, or
  with `aif.pass` "no" traffic it need not pass (a faster car from behind);
- `oncoming`: the vType of a `<flow>` of SUMO drivers in the opposite direction of a two-way
  road (`traffic`): its rate (`vehsPerHour`, `period` or `probability`, each read as a
  Poisson stream) and its vType's `speedFactor` distribution, realised from each episode's
  seed.

Everything per scenario is a `<param>` too, never Python: on the learner vehicle
`aif.success_margin_m` and `aif.time_limit_s`, and optionally the world's sensor
(`aif.sensor.R_m2` "VAR_S VAR_D" [m^2], `aif.sensor.drop`: see `sensing`); on each role
vehicle its start ranges `aif.start.*` (see `sample_start`), and an object's optional lane
change during the episode (`aif.lane_change.time_s` "LO HI" after the start, into lane
`aif.lane_change.lane`) and a speed that fluctuates about its drawn one
(`aif.speed.fluctuation_mps`, the standard deviation: see `sim.adapter`). On the learner
vehicle of a two-way road, `aif.sight_m`: how far ahead its sensor sees (`sight`).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree
from xml.parsers import expat

import numpy as np
import sumolib

from aif_sumo.errors import InputError

ROLES = ("expert", "learner", "object", "oncoming")
# SUMO's default speedFactor distribution (mean, deviation, lowest, highest): norm(1, 0.1)
# cut at 0.2 and 2
SPEED_FACTOR = (1.0, 0.1, 0.2, 2.0)


@dataclass(frozen=True)
class VehicleSpec:
    id: str
    type: str
    route: str
    depart_lane: int
    role: str
    params: dict[str, str] = field(default_factory=dict)
    # where it is written, "file:line": the <vehicle>, and each key's <param> (which may sit
    # on the vehicle's vType); for error messages only
    source: str = field(default="", compare=False)
    param_lines: dict[str, str] = field(default_factory=dict, compare=False)

    def where(self, key: str) -> str:
        """Where the <param> `key` is written ("file:line"), else the vehicle ("" if not known)."""
        return self.param_lines.get(key, self.source)


@dataclass(frozen=True)
class OncomingFlow:
    """A `<flow>` of oncoming SUMO drivers: a Poisson stream at `rate_per_s` on `route`,
    each car's speed factor drawn from `speed_factor` (mean, deviation, lowest, highest)."""

    id: str
    type: str
    route: str
    rate_per_s: float
    speed_factor: tuple[float, float, float, float] = SPEED_FACTOR
    source: str = field(default="", compare=False)


@dataclass(frozen=True)
class VehicleStart:
    """One vehicle's state at the start of an episode."""

    id: str
    type: str
    route: str
    lane: int
    pos_m: float  # front bumper along the route's first edge, as SUMO's departPos
    speed_mps: float
    lat_alignment: str | None = None  # SUMO latAlignment the vehicle drifts towards
    lane_change: tuple[float, int] | None = None  # (time after the start [s], lane) to move to
    fluctuation: tuple[float, int] | None = None  # (its standard deviation [m/s], a seed)
    traffic_seed: int | None = None  # the learner's: the seed of the episode's oncoming traffic


@dataclass(frozen=True)
class Scenario:
    name: str
    sumocfg: Path
    net_file: Path
    route_edges: dict[str, tuple[str, ...]]
    expert_type: str
    learner: VehicleSpec
    objects: tuple[VehicleSpec, ...]
    success_margin_m: float
    time_limit_s: float
    step_length_s: float
    sensor_R_m2: tuple[float, float] | None = None  # the world's sensor, if the scenario sets it
    sensor_drop: float = 0.0
    oncoming: tuple[OncomingFlow, ...] = ()  # the flows of oncoming traffic (a two-way road)
    sight_m: float | None = None  # how far ahead the learner sees (None: no limit)
    # whether the learner's route has an opposite lane (`<neigh>`): every learner's view then
    # tells the oncoming traffic (`observation`)
    two_way: bool = False

    @property
    def vehicles(self) -> tuple[VehicleSpec, ...]:
        return (self.learner, *self.objects)

    @property
    def to_pass(self) -> tuple[VehicleSpec, ...]:
        """The objects an overtake passes: all but traffic (`aif.pass` "no")."""
        return tuple(o for o in self.objects if o.params.get("aif.pass") != "no")

    def sample_start(self, rng: np.random.Generator, driver: str = "learner") -> list[VehicleStart]:
        """Draw an episode's start state from the ranges the scenario declares.

        The learner's `aif.start.pos_m` and `aif.start.speed_mps` are ranges "lo hi"; each
        object's `aif.start.gap_m` is its distance ahead of the last vehicle listed before it
        that was placed by a gap (or the learner), and `aif.start.behind_m` places one behind
        the learner instead, front to front; an optional
        `aif.start.lat_alignment` lists SUMO alignments to pick one from.
        `driver` is "expert" (the learner car gets the expert vType) or "learner".
        """
        ego_type = self.expert_type if driver == "expert" else self.learner.type
        pos = ego = _uniform(rng, self, self.learner, "aif.start.pos_m")
        starts = [self._start(rng, self.learner, ego_type, pos)]
        if self.oncoming:
            starts[0] = dataclasses.replace(starts[0], traffic_seed=int(rng.integers(2**31)))
        for obj in self.objects:
            if "aif.start.behind_m" in obj.params:
                starts.append(
                    self._start(
                        rng, obj, obj.type, ego - _uniform(rng, self, obj, "aif.start.behind_m")
                    )
                )
                continue
            pos += _uniform(rng, self, obj, "aif.start.gap_m")
            starts.append(self._start(rng, obj, obj.type, pos))
        return starts

    def _start(self, rng, spec: VehicleSpec, vtype: str, pos_m: float) -> VehicleStart:
        align = spec.params.get("aif.start.lat_alignment")
        start = VehicleStart(
            id=spec.id,
            type=vtype,
            route=spec.route,
            lane=spec.depart_lane,
            pos_m=float(pos_m),
            speed_mps=_uniform(rng, self, spec, "aif.start.speed_mps"),
            lat_alignment=str(rng.choice(align.split())) if align else None,
        )
        if "aif.lane_change.time_s" in spec.params:
            when = _uniform(rng, self, spec, "aif.lane_change.time_s")
            start = dataclasses.replace(start, lane_change=(when, _lane_change_lane(self, spec)))
        if "aif.speed.fluctuation_mps" in spec.params:
            sd = _number(str(self.sumocfg), spec, "aif.speed.fluctuation_mps", positive=True)
            start = dataclasses.replace(start, fluctuation=(sd, int(rng.integers(2**31))))
        return start


def bundled(tier: str = "paper") -> Path:
    """The folder of the scenarios this package ships: the paper's six families and their
    networks, or the oncoming tier's (`tier` "oncoming"): the wheel's package data wherever
    it is installed, else the checkout's `sumo_scenarios/<tier>`, from which the wheel maps
    them (pyproject.toml)."""
    installed = importlib.resources.files("aif_sumo") / (
        "scenarios" if tier == "paper" else f"scenarios_{tier}"
    )
    if installed.is_dir():
        return Path(str(installed))
    return Path(__file__).resolve().parent.parent / "sumo_scenarios" / tier


def scenarios_dir(folder: str | Path) -> Path:
    """`[run] scenarios_dir` as a folder: "" (the default) is the bundled scenarios."""
    return Path(folder) if str(folder) else bundled()


def find_scenario(folder: str | Path, name: str) -> Scenario:
    """The scenario `name` in the scenarios folder `folder` ("": the bundled ones):
    `<folder>/<name>/<name>.sumocfg`."""
    folder = scenarios_dir(folder)
    path = folder / name / f"{name}.sumocfg"
    if not path.is_file():
        known = sorted(p.parent.name for p in folder.glob("*/*.sumocfg"))
        raise InputError(
            f"{path}: no scenario {name!r} in {folder} (found: {', '.join(known) or 'none'})"
        )
    return load_scenario(path)


def route_files(sumocfg: Path) -> list[Path]:
    """The route files a SUMO configuration names."""
    cfg, _ = _parse(sumocfg)
    return _input_files(sumocfg, cfg.find("input"), "route-files")


def load_scenario(sumocfg: str | Path) -> Scenario:
    sumocfg = Path(sumocfg)
    cfg, _ = _parse(sumocfg)
    inputs = cfg.find("input")
    net_file = _input_files(sumocfg, inputs, "net-file")
    route_files = _input_files(sumocfg, inputs, "route-files")
    if len(net_file) != 1:
        raise InputError(f"{sumocfg}: expected one <net-file>, found {len(net_file)}")
    if not route_files:
        raise InputError(f"{sumocfg}: expected <route-files> naming the role vehicles")

    vtypes: dict[str, dict[str, str]] = {}
    vtype_lines: dict[str, dict[str, str]] = {}
    routes: dict[str, tuple[str, ...]] = {}
    speed_factors: dict[str, tuple[float, float, float, float]] = {}
    flows: list[tuple[str, ElementTree.Element]] = []
    vehicles: list[tuple[str, ElementTree.Element, dict[str, str]]] = []
    for path in route_files:
        root, lines = _parse(path)
        for el in root.iter("vType"):
            vtypes[el.get("id")] = _params(el)
            _check_margins(f"{path}:{lines[el]}", el)
            speed_factors[el.get("id")] = _speed_factor(f"{path}:{lines[el]}", el)
            vtype_lines[el.get("id")] = _param_lines(path, el, lines)
        for el in root.iter("route"):
            if el.get("id"):
                routes[el.get("id")] = tuple(el.get("edges", "").split())
        vehicles += [
            (f"{path}:{lines[el]}", el, _param_lines(path, el, lines))
            for el in root.iter("vehicle")
        ]
        flows += [(f"{path}:{lines[el]}", el) for el in root.iter("flow")]

    specs = [
        _vehicle_spec(source, el, own, vtypes, vtype_lines, routes) for source, el, own in vehicles
    ]
    experts = [t for t, params in vtypes.items() if params.get("aif.role") == "expert"]
    learners = [v for v in specs if v.role == "learner"]
    objects = tuple(v for v in specs if v.role == "object")
    files = ", ".join(str(p) for p in route_files)
    if len(experts) != 1:
        raise InputError(
            f'{files}: expected one vType with <param key="aif.role" value="expert"/>, '
            f"found {len(experts)}"
        )
    if len(learners) != 1:
        raise InputError(
            f"{files}: expected one vehicle with role 'learner' (aif.role), found {len(learners)}"
        )
    if not objects:
        raise InputError(f"{files}: expected at least one vehicle with role 'object' (aif.role)")
    learner = learners[0]
    oncoming = tuple(
        _flow(source, el, routes, speed_factors)
        for source, el in flows
        if vtypes.get(el.get("type", ""), {}).get("aif.role") == "oncoming"
    )
    scenario = Scenario(
        name=sumocfg.stem,
        sumocfg=sumocfg,
        net_file=net_file[0],
        route_edges=routes,
        expert_type=experts[0],
        learner=learner,
        objects=objects,
        success_margin_m=_number(files, learner, "aif.success_margin_m", positive=False),
        time_limit_s=_number(files, learner, "aif.time_limit_s", positive=True),
        step_length_s=_option(sumocfg, cfg, "time/step-length", default=1.0),
        **_sensor(files, learner),
        oncoming=oncoming,
        sight_m=(
            _number(files, learner, "aif.sight_m", positive=True)
            if "aif.sight_m" in learner.params
            else None
        ),
    )
    if _option(sumocfg, cfg, "processing/lateral-resolution", default=0.0) <= 0:
        raise InputError(
            f"{sumocfg}: the sublane model must be on: set <processing><lateral-resolution "
            f'value="0.8"/></processing>'
        )
    for spec in scenario.vehicles:  # fail now, not in the middle of a run
        _range_param(scenario, spec, "aif.start.speed_mps")
        _range_param(scenario, spec, "aif.start.pos_m" if spec is learner else _placed_by(spec))
        if "aif.lane_change.time_s" in spec.params:
            _range_param(scenario, spec, "aif.lane_change.time_s")
            _lane_change_lane(scenario, spec)
        if "aif.speed.fluctuation_mps" in spec.params:
            _number(files, spec, "aif.speed.fluctuation_mps", positive=True)
        if spec.params.get("aif.pass", "yes") not in ("yes", "no"):
            where = spec.where("aif.pass") or files
            raise InputError(
                f"{where}: vehicle {spec.id!r} aif.pass = "
                f'{spec.params["aif.pass"]!r}: expected "yes" or "no"'
            )
    for spec in specs:
        if spec.role == "oncoming":
            raise InputError(
                f"{spec.source}: vehicle {spec.id!r} has aif.role 'oncoming': oncoming "
                "traffic is a <flow> of a vType with that role"
            )
    if not scenario.to_pass:
        raise InputError(f'{files}: every object has aif.pass "no": expected one to overtake')
    _check_network(scenario, files)
    return dataclasses.replace(scenario, two_way=_two_way(scenario, files))


def read_net(net_file: Path):
    """The sumolib network of `net_file` (read once while the file stays the same)."""
    try:
        return _read_net(net_file, net_file.stat().st_mtime_ns)
    except Exception as e:  # sumolib raises whatever its SAX parser does
        raise InputError(f"{net_file}: not a readable SUMO network ({e})") from None


@functools.lru_cache(maxsize=16)
def _read_net(path: Path, mtime_ns: int):
    return sumolib.net.readNet(str(path))


def opposite_edge(net, edge):
    """The sumolib edge of the lanes opposite `edge` (its leftmost lane's `<neigh>` lane:
    netconvert's `--opposites.guess`); None on a one-way road."""
    neigh = edge.getLanes()[-1].getNeigh()
    if neigh is None:
        return None
    return (net.getLane(neigh) if isinstance(neigh, str) else neigh).getEdge()


def opposite_edges(net, edges: tuple[str, ...]) -> tuple[str, ...] | None:
    """The edges opposite the route `edges` (`opposite_edge`), in the order oncoming
    traffic drives them; None if an edge has no opposite lane."""
    back = [opposite_edge(net, net.getEdge(e)) for e in edges]
    if None in back:
        return None
    return tuple(reversed([b.getID() for b in back]))


def _two_way(scenario: Scenario, files: str) -> bool:
    """Whether the learner's route has an opposite lane all along; one that has it on some
    edges only is refused (a learner's view keeps its size over an episode: `observation`)."""
    net = read_net(scenario.net_file)
    route = scenario.route_edges[scenario.learner.route]
    has = [opposite_edge(net, net.getEdge(e)) is not None for e in route]
    if any(has) and not all(has):
        one_way = [e for e, h in zip(route, has, strict=True) if not h]
        raise InputError(
            f"{files}: the learner's route {scenario.learner.route!r} has an opposite lane on "
            f"some edges only (not on {' '.join(one_way)}): expected a two-way road all along, "
            "or a one-way one"
        )
    return all(has)


def _check_network(scenario: Scenario, files: str) -> None:
    """The role vehicles' routes exist in the network, lead from edge to edge and have the
    lanes the vehicles depart on; the start ranges fit on the learner's route; oncoming
    traffic drives the opposite lanes of the learner's route."""
    net_file = scenario.net_file
    net = read_net(net_file)
    route = scenario.route_edges[scenario.learner.route]
    for flow in scenario.oncoming:
        if any(not net.hasEdge(e) for e in route):
            break  # said below
        back = opposite_edges(net, route)
        if back is None:
            raise InputError(
                f"{flow.source}: oncoming flow {flow.id!r}, but the learner's route "
                f"{scenario.learner.route!r} has no opposite lane in {net_file} (expected "
                "<neigh> lanes: netconvert --opposites.guess)"
            )
        if scenario.route_edges[flow.route] != back:
            raise InputError(
                f"{flow.source}: oncoming flow {flow.id!r} drives {flow.route!r} "
                f"({' '.join(scenario.route_edges[flow.route])}); expected the learner's "
                f"route's opposite lanes ({' '.join(back)})"
            )
    for spec in scenario.vehicles:
        edges = scenario.route_edges[spec.route]
        if not edges:
            raise InputError(f"{files}: route {spec.route!r} of vehicle {spec.id!r} has no edges")
        for e in edges:
            if not net.hasEdge(e):
                raise InputError(
                    f"{files}: route {spec.route!r} uses edge {e!r}, which {net_file} does not have"
                )
        for a, b in zip(edges, edges[1:], strict=False):
            if net.getEdge(b) not in net.getEdge(a).getOutgoing():
                raise InputError(
                    f"{files}: route {spec.route!r} goes from edge {a!r} to {b!r}, which are not "
                    f"connected in {net_file}"
                )
        lanes = net.getEdge(edges[0]).getLaneNumber()
        if spec.depart_lane >= lanes:
            raise InputError(
                f"{files}: vehicle {spec.id!r} departLane={spec.depart_lane}, but edge "
                f"{edges[0]!r} of {net_file} has {lanes} lanes (0 to {lanes - 1})"
            )
    learner = scenario.learner
    route_m = sum(net.getEdge(e).getLength() for e in scenario.route_edges[learner.route])
    furthest = _range_param(scenario, learner, "aif.start.pos_m")[1] + sum(
        _range_param(scenario, o, "aif.start.gap_m")[1]
        for o in scenario.objects
        if _placed_by(o) == "aif.start.gap_m"
    )  # each gap is ahead of the vehicle listed before
    nearest = _range_param(scenario, learner, "aif.start.pos_m")[0] - max(
        (
            _range_param(scenario, o, "aif.start.behind_m")[1]
            for o in scenario.objects
            if _placed_by(o) == "aif.start.behind_m"
        ),
        default=0.0,
    )
    if nearest < 0:
        raise InputError(
            f"{files}: the start ranges place a vehicle {-nearest:g} m before the "
            f"start of the learner's route (aif.start.behind_m)"
        )
    if furthest >= route_m:
        raise InputError(
            f"{files}: the start ranges place vehicles up to {furthest:g} m along the learner's "
            f"route, which is {route_m:g} m long in {net_file}"
        )


def _placed_by(spec: VehicleSpec) -> str:
    """The start key that places an object: behind the learner, or ahead of the one before."""
    return "aif.start.behind_m" if "aif.start.behind_m" in spec.params else "aif.start.gap_m"


def _flow(source: str, el, routes: dict, speed_factors: dict) -> OncomingFlow:
    """An oncoming `<flow>`: its route and its rate as a Poisson stream [1/s]."""
    fid = el.get("id")
    if el.get("route") not in routes:
        raise InputError(f"{source}: flow {fid!r} needs a route defined in the route files")
    rate = None
    raw = next((el.get(k) for k in ("vehsPerHour", "period", "probability") if el.get(k)), None)
    try:
        if el.get("vehsPerHour"):
            rate = float(raw) / 3600
        elif el.get("period"):
            rate = float(raw[4:-1]) if raw.startswith("exp(") else 1 / float(raw)
        elif el.get("probability"):
            rate = float(raw)  # per second of the default 1 s step of a flow's draw
    except (ValueError, ZeroDivisionError):
        rate = None
    if rate is None or not rate >= 0:
        raise InputError(
            f"{source}: flow {fid!r} rate {raw!r}: expected vehsPerHour, period or "
            "probability, a number >= 0 (a density below 0 is none)"
        )
    return OncomingFlow(
        fid, el.get("type"), el.get("route"), rate, speed_factors[el.get("type")], source
    )


def _speed_factor(where: str, vtype) -> tuple[float, float, float, float]:
    """A vType's speedFactor distribution: "norm(m,sd)", "normc(m,sd,lo,hi)" or a number,
    with `speedDev` (SUMO's defaults otherwise)."""
    mean, sd, lo, hi = SPEED_FACTOR
    raw = vtype.get("speedFactor")
    try:
        if raw and raw.startswith(("norm(", "normc(")):
            values = [float(x) for x in raw[raw.index("(") + 1 : -1].split(",")]
            mean, sd = values[:2]
            lo, hi = values[2:4] if len(values) == 4 else (lo, hi)
        elif raw:
            mean = float(raw)
        if vtype.get("speedDev") is not None:
            sd = float(vtype.get("speedDev"))
    except (ValueError, IndexError):
        raise InputError(
            f"{where}: vType {vtype.get('id')!r} speedFactor={raw!r}: expected a number, "
            '"norm(MEAN,DEV)" or "normc(MEAN,DEV,MIN,MAX)"'
        ) from None
    return mean, sd, lo, hi


def _lane_change_lane(scenario: Scenario, spec: VehicleSpec) -> int:
    where, raw = (
        spec.where("aif.lane_change.lane") or scenario.sumocfg,
        spec.params.get("aif.lane_change.lane"),
    )
    if raw is None or not raw.strip().isdigit():
        raise InputError(
            f"{where}: vehicle {spec.id!r} has aif.lane_change.time_s: expected "
            f'<param key="aif.lane_change.lane" value="LANE INDEX"> beside it, '
            f"not {raw!r}"
        )
    return int(raw)


def _parse(path: Path) -> tuple[ElementTree.Element, dict[ElementTree.Element, int]]:
    """The root of the XML file `path` (as ElementTree.parse builds it), and the line each
    element starts on (which ElementTree does not keep)."""
    builder, lines = ElementTree.TreeBuilder(), {}
    parser = expat.ParserCreate(namespace_separator="}")
    parser.buffer_text = True

    def name(n: str) -> str:  # "uri}tag" -> "{uri}tag", as ElementTree spells it
        return "{" + n if "}" in n else n

    def start(tag, attrib):
        el = builder.start(name(tag), {name(k): v for k, v in attrib.items()})
        lines[el] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: builder.end(name(tag))
    parser.CharacterDataHandler = builder.data
    try:
        with open(path, "rb") as f:
            parser.ParseFile(f)
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except expat.ExpatError as e:
        raise InputError(
            f"{path}:{e.lineno}:{e.offset}: malformed XML ({expat.ErrorString(e.code)})"
        ) from None
    return builder.close(), lines


def _input_files(sumocfg: Path, inputs, key: str) -> list[Path]:
    el = inputs.find(key) if inputs is not None else None
    if el is None:
        return []
    paths = [sumocfg.parent / name.strip() for name in el.get("value", "").split(",")]
    for p in paths:
        if not p.is_file():
            raise InputError(f"{sumocfg}: <{key}> names {p}, which does not exist")
    return paths


def _option(sumocfg: Path, cfg, key: str, default: float) -> float:
    el = cfg.find(key)
    if el is None:
        return default
    try:
        return float(el.get("value"))
    except (TypeError, ValueError):
        raise InputError(
            f"{sumocfg}: <{key}> value={el.get('value')!r}; expected a number"
        ) from None


def _params(el) -> dict[str, str]:
    return {p.get("key"): p.get("value", "") for p in el.findall("param")}


def _check_margins(where: str, vtype) -> None:
    """SUMO's safety margins on a vType, which judge whether a pass is safe: numbers >= 0."""
    for attr in ("minGap", "minGapLat"):
        raw = vtype.get(attr)
        if raw is None:
            continue
        try:
            ok = float(raw) >= 0
        except ValueError:
            ok = False
        if not ok:
            raise InputError(
                f"{where}: vType {vtype.get('id')!r} {attr}={raw!r}: expected a number >= 0 [m]"
            )


def _param_lines(path: Path, el, lines) -> dict[str, str]:
    """Where each <param> of `el` is written ("file:line"), by key."""
    return {p.get("key"): f"{path}:{lines[p]}" for p in el.findall("param")}


def _vehicle_spec(source: str, el, own_lines, vtypes, vtype_lines, routes) -> VehicleSpec:
    """The vehicle `el`, written at `source` ("file:line"), its params (at `own_lines`)
    merged over those of its vType."""
    vid, vtype = el.get("id"), el.get("type", "DEFAULT_VEHTYPE")
    params = {**vtypes.get(vtype, {}), **_params(el)}
    param_lines = {**vtype_lines.get(vtype, {}), **own_lines}
    route = el.get("route")
    inline = el.find("route")
    if route is None and inline is not None:
        route = f"!{vid}"  # SUMO's own id for an inline route
        routes[route] = tuple(inline.get("edges", "").split())
    role = params.get("aif.role")
    if role is not None and role not in ROLES:
        where = param_lines.get("aif.role", source)
        raise InputError(f"{where}: vehicle {vid!r} has aif.role={role!r}; expected {ROLES}")
    if role in ("learner", "object") and route not in routes:
        raise InputError(f"{source}: vehicle {vid!r} needs a route defined in the route files")
    lane = el.get("departLane", "0")
    if not lane.isdigit():
        raise InputError(f"{source}: vehicle {vid!r} departLane={lane!r}; expected a lane index")
    return VehicleSpec(vid, vtype, route or "", int(lane), role or "", params, source, param_lines)


def _number(files: str, spec: VehicleSpec, key: str, positive: bool) -> float:
    """The number `key` of `spec`; an error names the line of its <param> (or, if missing,
    of the vehicle; `files` when neither is known)."""
    where, raw = spec.where(key) or files, spec.params.get(key)
    if raw is None:
        raise InputError(f'{where}: vehicle {spec.id!r} needs <param key="{key}"> with a number')
    expected = "a number > 0" if positive else "a number >= 0"
    try:
        value = float(raw)
    except ValueError:
        value = None
    if value is None or not (value > 0 if positive else value >= 0):
        raise InputError(f"{where}: vehicle {spec.id!r} {key} = {raw!r}: expected {expected}")
    return value


def _sensor(files: str, learner: VehicleSpec) -> dict:
    """The world's sensor the scenario sets on its learner vehicle, if any."""
    raw = learner.params.get("aif.sensor.R_m2")
    if raw is None:
        if "aif.sensor.drop" in learner.params:
            where = learner.where("aif.sensor.drop") or files
            raise InputError(f"{where}: aif.sensor.drop needs aif.sensor.R_m2 beside it")
        return {}
    try:
        R = tuple(float(x) for x in raw.split())
    except ValueError:
        R = ()
    if len(R) != 2 or min(R) < 0:
        where = learner.where("aif.sensor.R_m2") or files
        raise InputError(
            f"{where}: vehicle {learner.id!r} aif.sensor.R_m2 = {raw!r}: expected "
            f'"VAR_S VAR_D", two numbers >= 0 [m^2]'
        )
    drop = 0.0
    if "aif.sensor.drop" in learner.params:
        drop = _number(files, learner, "aif.sensor.drop", positive=False)
        if drop >= 1:
            where = learner.where("aif.sensor.drop") or files
            raise InputError(
                f"{where}: vehicle {learner.id!r} aif.sensor.drop = {drop:g}: "
                "expected a share of steps, 0 <= drop < 1"
            )
    return {"sensor_R_m2": R, "sensor_drop": drop}


def _range_param(scenario: Scenario, spec: VehicleSpec, key: str) -> tuple[float, float]:
    """The range "LO HI" `key` of `spec`; an error names the line of its <param> (or, if
    missing, of the vehicle; the .sumocfg when neither is known)."""
    where, raw = spec.where(key) or scenario.sumocfg, spec.params.get(key)
    if raw is None:
        raise InputError(f'{where}: vehicle {spec.id!r} needs <param key="{key}" value="LO HI">')
    try:
        lo, hi = (float(x) for x in raw.split())
    except ValueError:
        lo = hi = None
    if lo is None or not 0 <= lo <= hi:
        raise InputError(
            f'{where}: vehicle {spec.id!r} {key} = {raw!r}: expected "LO HI", two numbers with '
            f"0 <= LO <= HI"
        )
    return lo, hi


def _uniform(rng: np.random.Generator, scenario: Scenario, spec: VehicleSpec, key: str) -> float:
    lo, hi = _range_param(scenario, spec, key)
    return float(rng.uniform(lo, hi))
