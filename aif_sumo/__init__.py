"""Imitation and active inference for overtaking, in Eclipse SUMO.

The paper's models live one per module; the simulator sits behind `aif_sumo.sim`.
"""

__version__ = "0.1.0"
