"""Oncoming traffic on a two-way road: the scenario's `<flow>`s, realised from each episode's
own seed.

SUMO's flow insertion draws from the one generator every episode in a simulation shares, so
an episode would depend on those run before it, and a flow starts on an empty road. Here
each flow is a Poisson stream at its rate: at the start the road already carries it (the
cars spaced by exponential headways at their speeds, as a stream that has run for long),
and new cars enter at the route's start at exponential intervals. Each car drives at its
vType's `speedFactor` drawn from the episode's generator times the road's limit, and is
otherwise SUMO's driver (its speed factor set, so that SUMO draws none from its own
generator).
"""

from __future__ import annotations

import numpy as np

from aif_sumo.scenario import OncomingFlow, Scenario

HEADWAY_S = 1.0  # the least time headway a car is placed at behind the one ahead of it [s]


class OncomingTraffic:
    def __init__(self, api, scenario: Scenario):
        self.api = api
        self.flows = scenario.oncoming
        self.rng = np.random.default_rng(0)
        self.next_s: dict[str, float] = {}  # each flow's next entry, since the episode's start
        self.count: dict[str, int] = {}
        # the route of every car placed on a later edge of its flow's route: that edge on
        self.routes: dict[tuple[str, int], str] = {}
        for flow in self.flows:
            edges = api.route.getEdges(flow.route)
            for k in range(1, len(edges)):
                rid = f"{flow.route}.from{k}"
                api.route.add(rid, edges[k:])
                self.routes[flow.route, k] = rid

    def fill(self, seed: int) -> list[tuple[str, float]]:
        """Place the stream of each flow along its route at the episode's start (inserted at
        rest, as the role vehicles are); returns (id, speed) for the speed to give each."""
        self.rng = np.random.default_rng(seed)
        placed = []
        for flow in self.flows:
            self.count[flow.id] = 0
            self.next_s[flow.id] = (
                self.rng.exponential(1 / flow.rate_per_s) if flow.rate_per_s else np.inf
            )
            if not flow.rate_per_s:
                continue
            edges = self.api.route.getEdges(flow.route)
            lengths = [self.api.lane.getLength(f"{e}_0") for e in edges]
            # from the far end of the route backwards: the first car is the one about to leave
            at_m = sum(lengths) - self.rng.uniform(0, self._spacing_m(flow, 15.0))
            while at_m > 0:
                k = min(
                    int(np.searchsorted(np.cumsum(lengths), at_m, side="right")), len(edges) - 1
                )
                route = flow.route if k == 0 else self.routes[flow.route, k]
                vid, speed = self._add(flow, route, f"{at_m - sum(lengths[:k]):.3f}", at_rest=True)
                placed.append((vid, speed))
                at_m -= self._spacing_m(flow, speed)
        return placed

    def enter(self, elapsed_s: float) -> None:
        """New cars at the start of each flow's route, as their entries fall due."""
        for flow in self.flows:
            while self.next_s[flow.id] <= elapsed_s:
                self._add(flow, flow.route, "base", at_rest=False)
                self.next_s[flow.id] += self.rng.exponential(1 / flow.rate_per_s)

    def _add(self, flow: OncomingFlow, route: str, pos: str, at_rest: bool) -> tuple[str, float]:
        """Add a new car of `flow` at `pos` on `route` (at rest, or at its speed), with its
        own speed factor; returns its id (as SUMO names a flow's cars) and speed [m/s]."""
        mean, sd, lo, hi = flow.speed_factor
        factor = float(np.clip(self.rng.normal(mean, sd), lo, hi))
        limit = min(
            self.api.lane.getMaxSpeed(f"{self.api.route.getEdges(flow.route)[0]}_0"),
            self.api.vehicletype.getMaxSpeed(flow.type),
        )
        vid = f"{flow.id}.{self.count[flow.id]}"
        self.count[flow.id] += 1
        speed = factor * limit
        self.api.vehicle.add(
            vid,
            route,
            typeID=flow.type,
            depart="now",
            departLane="0",
            departPos=pos,
            departSpeed="0" if at_rest else f"{speed:.3f}",
        )
        self.api.vehicle.setSpeedFactor(vid, factor)
        return vid, speed

    def _spacing_m(self, flow: OncomingFlow, speed_mps: float) -> float:
        """The distance to the next car behind in the stream: an exponential headway at the
        flow's rate, at least HEADWAY_S, at `speed_mps`, plus a car's length and minGap."""
        headway_s = max(self.rng.exponential(1 / flow.rate_per_s), HEADWAY_S)
        length = self.api.vehicletype.getLength(flow.type) + self.api.vehicletype.getMinGap(
            flow.type
        )
        return headway_s * speed_mps + length
