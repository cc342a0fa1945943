"""The simulation adapter: the only place that talks to SUMO (libsumo or traci)."""

from aif_sumo.sim.adapter import BACKENDS, Simulation, VehicleState, sumo_binary
from aif_sumo.sim.collision import Collision

__all__ = ["BACKENDS", "Collision", "Simulation", "VehicleState", "sumo_binary"]
