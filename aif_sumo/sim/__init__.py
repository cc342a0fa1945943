"""The simulation adapter: the only place that talks to SUMO (libsumo or traci)."""

from aif_sumo.sim.adapter import BACKENDS, Simulation, VehicleState, sumo_binary
from aif_sumo.sim.collision import Collision
from aif_sumo.sim.safety import Margins

__all__ = ["BACKENDS", "Collision", "Margins", "Simulation", "VehicleState", "sumo_binary"]
