"""Writing a scenario on an existing SUMO network (`aif-sumo scenario new`).

A scenario is one of the bundled families (single or multi object, passed on the left, the
right or either side) moved onto the user's network and route: the family's vehicle types,
roles and start ranges, the route's edges, and departure lanes chosen from the first edge's
lanes (the object(s) in the right lane to be passed on the left, in the left lane to be
passed on the right, in a middle lane for either side). Through the opposite lane, on a
two-way road of one lane each way, it is the oncoming tier's car or column family, its
oncoming flow on the route's opposite edges (the `<neigh>` lanes `netconvert
--opposites.guess` writes). The written files are loaded back as any scenario is, so what
cannot work is refused before anything stays on disk.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.etree import ElementTree

from aif_sumo.errors import InputError
from aif_sumo.scenario import Scenario, bundled, load_scenario, opposite_edges, read_net

SIDES = ("left", "right", "both", "opposite")


def object_lane(side: str, lanes: int) -> int:
    """The lane the object(s) and the learner start in, on a road of `lanes` lanes."""
    return {"left": 0, "right": lanes - 1, "both": lanes // 2, "opposite": 0}[side]


def new_scenario(net_file: Path, route: list[str], objects: int, side: str, out: Path) -> Scenario:
    """Write `out/<out.name>.sumocfg` and `.rou.xml` for `objects` objects to pass on `side`,
    on the route `route` of `net_file`; returns the scenario, loaded and checked."""
    net_file, out = Path(net_file), Path(out)
    if objects not in (1, 2):
        raise InputError(f"--objects {objects}: expected 1 or 2")
    if side not in SIDES:
        raise InputError(f"--side {side}: expected one of {', '.join(SIDES)}")
    lanes = _lanes(net_file, route)
    back = None
    if side == "opposite":
        back = _opposite(net_file, route, lanes)
    elif lanes[0] < (need := 3 if side == "both" else 2):
        raise InputError(
            f"{net_file}: edge {route[0]!r} has {lanes[0]} lanes; passing on {side} needs {need}"
        )
    for edge, n in zip(route, lanes, strict=True):
        if n < lanes[0]:
            raise InputError(
                f"{net_file}: edge {edge!r} has {n} lanes, fewer than the {lanes[0]} the route "
                "starts with: a lane that ends would force the cars off it"
            )
    if back:
        family = "car" if objects == 1 else "column"
        template = bundled("oncoming") / family
    else:
        family = f"{'single' if objects == 1 else 'multi'}_{side}"
        template = bundled() / family
    if not template.is_dir():
        raise InputError(f"{template}: the bundled scenario families are missing")
    name = out.name
    cfg = ElementTree.parse(template / f"{family}.sumocfg")
    cfg.find("input/net-file").set("value", os.path.relpath(net_file.resolve(), out.resolve()))
    cfg.find("input/route-files").set("value", f"{name}.rou.xml")
    routes = ElementTree.parse(template / f"{family}.rou.xml")
    for el in routes.getroot().iter("route"):  # the oncoming flow's "back": the other way
        el.set("edges", " ".join(back if back and el.get("id") == "back" else route))
    for el in routes.getroot().iter("vehicle"):
        el.set("departLane", str(object_lane(side, lanes[0])))
    routes.getroot().insert(
        0,
        ElementTree.Comment(
            f" {name}: the {family} family on {net_file.name}, route {' '.join(route)}; written by "
            "aif-sumo scenario new "
        ),
    )
    out.mkdir(parents=True, exist_ok=True)
    written = [out / f"{name}.sumocfg", out / f"{name}.rou.xml"]
    for tree, path in zip((cfg, routes), written, strict=True):
        ElementTree.indent(tree)
        tree.write(path, encoding="UTF-8", xml_declaration=True)
    try:
        return load_scenario(written[0])
    except InputError:
        for path in written:  # nothing half-made stays behind
            path.unlink(missing_ok=True)
        if not any(out.iterdir()):
            out.rmdir()
        raise


def _opposite(net_file: Path, route: list[str], lanes: list[int]) -> tuple[str, ...]:
    """The edges the oncoming traffic drives, opposite `route`: one lane each way."""
    for edge, n in zip(route, lanes, strict=True):
        if n != 1:
            raise InputError(
                f"{net_file}: edge {edge!r} has {n} lanes; passing through the opposite lane "
                "needs one lane each way"
            )
    net = read_net(net_file)
    for edge in route:
        if opposite_edges(net, (edge,)) is None:
            raise InputError(
                f"{net_file}: edge {edge!r} has no opposite lane (a <neigh> lane: "
                "netconvert --opposites.guess writes them)"
            )
    return opposite_edges(net, tuple(route))


def _lanes(net_file: Path, route: list[str]) -> list[int]:
    """The lane count of each route edge; the edges must exist and follow each other."""
    if not net_file.is_file():
        raise InputError(f"{net_file}: network file not found")
    net = read_net(net_file)
    if not route:
        raise InputError("--route: expected at least one edge")
    for e in route:
        if not net.hasEdge(e):
            raise InputError(f"{net_file}: no edge {e!r} (--route)")
    for a, b in zip(route, route[1:], strict=False):
        if net.getEdge(b) not in net.getEdge(a).getOutgoing():
            raise InputError(f"{net_file}: edge {a!r} does not lead to {b!r} (--route)")
    return [net.getEdge(e).getLaneNumber() for e in route]
