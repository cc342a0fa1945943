"""The road frame: s along the learner's route, d across it from the road's right edge.

Agents and models see only (s, d), never SUMO's x/y, so that any multi-lane network works.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import sumolib

from aif_sumo.errors import InputError


@dataclass(frozen=True)
class RoadFrame:
    edge_start_m: dict[str, float]  # s at the start of each edge of the route
    lane_right_m: dict[str, tuple[float, ...]]  # d of each lane's right border, per edge
    lane_width_m: dict[str, tuple[float, ...]]

    @classmethod
    def from_net(cls, net_file: Path, edges: tuple[str, ...]) -> RoadFrame:
        net = sumolib.net.readNet(str(net_file))
        start, right, width = {}, {}, {}
        s = 0.0
        for edge_id in edges:
            if not net.hasEdge(edge_id):
                raise InputError(f"{net_file}: the route's edge {edge_id!r} is not in the network")
            edge = net.getEdge(edge_id)
            widths = tuple(lane.getWidth() for lane in edge.getLanes())
            start[edge_id] = s
            width[edge_id] = widths
            right[edge_id] = tuple(sum(widths[:i]) for i in range(len(widths)))
            s += edge.getLength()
        return cls(start, right, width)

    def road_width_m(self, edge: str) -> float:
        return self.lane_right_m[edge][-1] + self.lane_width_m[edge][-1]

    def to_road(self, edge: str, lane: int, lane_pos_m: float, lat_m: float) -> tuple[float, float]:
        """(s, d) of a point `lane_pos_m` along lane `lane` of `edge`, `lat_m` left of the
        lane's centre line (SUMO's lateral lane position)."""
        if edge not in self.edge_start_m:
            raise KeyError(edge)
        d = self.lane_right_m[edge][lane] + self.lane_width_m[edge][lane] / 2 + lat_m
        return self.edge_start_m[edge] + lane_pos_m, d
