"""The road frame: s along the learner's route, d across it from the road's right edge.

Agents and models see only (s, d), never SUMO's x/y, so that any multi-lane network works.
On a two-way road (a route edge whose leftmost lane has a `<neigh>` lane: netconvert's
`--opposites.guess`) the opposite direction's lanes continue the road to the left: a car
passing through the oncoming lane simply moves left, and the oncoming traffic drives at
negative speed_s.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import sumolib

from aif_sumo.errors import InputError
from aif_sumo.scenario import opposite_edge


@dataclass(frozen=True)
class RoadFrame:
    edge_start_m: dict[str, float]  # s at the start of each edge of the route
    lane_right_m: dict[str, tuple[float, ...]]  # d of each lane's right border, per edge
    lane_width_m: dict[str, tuple[float, ...]]
    # a junction's internal lanes between two route edges: (the edge they leave, the lane of
    # it each internal lane leaves from), so a car crossing keeps its lane's d
    internal: dict[str, tuple[str, tuple[int, ...]]] = field(default_factory=dict)
    # each route edge's opposite edge (a two-way road): (the route edge, its length, and its
    # length over the opposite edge's, which differ on a bend), so s runs against its lanes
    opposite: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    # d where the opposite direction's lanes begin, per route edge (absent: a one-way road)
    centre_line_m: dict[str, float] = field(default_factory=dict)

    @classmethod
    def from_net(cls, net_file: Path, edges: tuple[str, ...]) -> RoadFrame:
        """The frame of the route `edges`: s runs along the edges and the junctions between
        them (curves included: s is the distance along the lane), d across from the right
        edge of the road."""
        net = sumolib.net.readNet(str(net_file), withInternal=True)
        start, right, width, internal, opposite, centre = {}, {}, {}, {}, {}, {}
        s = 0.0
        for k, edge_id in enumerate(edges):
            if not net.hasEdge(edge_id):
                raise InputError(f"{net_file}: the route's edge {edge_id!r} is not in the network")
            edge = net.getEdge(edge_id)
            widths = tuple(lane.getWidth() for lane in edge.getLanes())
            start[edge_id] = s
            width[edge_id] = widths
            right[edge_id] = tuple(sum(widths[:i]) for i in range(len(widths)))
            back = opposite_edge(net, edge)
            if back is not None:  # the opposite lanes, leftmost (next to ours) first
                lanes = back.getLanes()[::-1]
                start[back.getID()] = s
                opposite[back.getID()] = (
                    edge_id,
                    edge.getLength(),
                    edge.getLength() / back.getLength(),
                )
                centre[edge_id] = sum(widths)
                # by the opposite edge's own lane index, the right border seen from our side
                width[back.getID()] = tuple(lane.getWidth() for lane in back.getLanes())
                borders = {lane.getIndex(): sum(widths) for lane in lanes}
                for k, lane in enumerate(lanes):
                    borders[lane.getIndex()] += sum(x.getWidth() for x in lanes[:k])
                right[back.getID()] = tuple(borders[i] for i in range(len(lanes)))
            s += edge.getLength()
            if k + 1 < len(edges):  # the junction to the next edge
                s += _junction(net, edge, edges[k + 1], s, start, internal)
        return cls(start, right, width, internal, opposite, centre)

    def own_edge(self, edge: str) -> str:
        """The route edge that `edge` (a route edge, an internal one or an opposite one) is
        part of."""
        if edge in self.internal:
            return self.internal[edge][0]
        return self.opposite[edge][0] if edge in self.opposite else edge

    def road_width_m(self, edge: str) -> float:
        """The width of the road at `edge`, the opposite direction's lanes included."""
        return self._road_widths[self.own_edge(edge)]

    @functools.cached_property
    def _road_widths(self) -> dict[str, float]:
        """Per route edge, the width of the road (every vehicle's state asks for it)."""
        widths = {
            e: right[-1] + self.lane_width_m[e][-1]
            for e, right in self.lane_right_m.items()
            if e not in self.opposite
        }
        for back, (own, _, _) in self.opposite.items():
            widths[own] += sum(self.lane_width_m[back])
        return widths

    def road_lane(self, edge: str, lane: int) -> int:
        """Lane `lane` of `edge` counted across the whole road from its right edge: an
        opposite lane numbers on from our leftmost."""
        if edge not in self.opposite:
            return lane
        own = self.opposite[edge][0]
        return len(self.lane_width_m[own]) + len(self.lane_width_m[edge]) - 1 - lane

    def centre_line(self, edge: str) -> float:
        """d where the opposite direction's lanes begin at `edge` (inf on a one-way road)."""
        return self.centre_line_m.get(self.own_edge(edge), float("inf"))

    def lane_width(self, edge: str, lane: int) -> float:
        """The width of lane `lane` of `edge` (a route edge or an internal edge on the route)."""
        if edge in self.internal:
            edge, from_lanes = self.internal[edge]
            lane = from_lanes[min(lane, len(from_lanes) - 1)]
        return self.lane_width_m[edge][lane]

    def to_road(self, edge: str, lane: int, lane_pos_m: float, lat_m: float) -> tuple[float, float]:
        """(s, d) of a point `lane_pos_m` along lane `lane` of `edge` (a route edge or a
        junction's internal edge on the route), `lat_m` left of the lane's centre line
        (SUMO's lateral lane position)."""
        if edge not in self.edge_start_m:
            raise KeyError(edge)
        if edge in self.opposite:  # its lanes run the other way: lateral offsets mirror
            d = self.lane_right_m[edge][lane] + self.lane_width_m[edge][lane] / 2 - lat_m
            _, own_length, scale = self.opposite[edge]
            return self.edge_start_m[edge] + own_length - lane_pos_m * scale, d
        on = edge
        if edge in self.internal:
            on, from_lanes = self.internal[edge]
            lane = from_lanes[min(lane, len(from_lanes) - 1)]
        d = self.lane_right_m[on][lane] + self.lane_width_m[on][lane] / 2 + lat_m
        return self.edge_start_m[edge] + lane_pos_m, d


def _junction(net, edge, next_id: str, s: float, start: dict, internal: dict) -> float:
    """Enter the internal edges from `edge` to `next_id` (starting at `s`) into the frame;
    returns the junction's length along the route (0 for a network without internal links)."""
    connections = edge.getConnections(net.getEdge(next_id)) if net.hasEdge(next_id) else []
    if not connections:
        raise InputError(
            f"the route goes from edge {edge.getID()!r} to {next_id!r}, which are not connected"
        )
    length, lanes = 0.0, {}
    for c in connections:
        via = c.getViaLaneID()
        if not via:
            continue
        internal_edge, index = via.rsplit("_", 1)
        lanes.setdefault(internal_edge, {})[int(index)] = c.getFromLane().getIndex()
        length = max(length, net.getLane(via).getLength())
    for internal_edge, from_lane in lanes.items():
        start[internal_edge] = s
        internal[internal_edge] = (edge.getID(), tuple(from_lane[i] for i in sorted(from_lane)))
    return length
