"""How fast can an episode be reset? load() against close()+start() against loadState()."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from aif_sumo.scenario import find_scenario
from aif_sumo.sim import Simulation


def _per_call_ms(fn, repeats: int) -> float:
    fn()  # warm up
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1000


def run(repeats: int = 50) -> dict[str, float | str]:
    """Milliseconds per reset of each kind, measured side by side in one process."""
    scenario = find_scenario("", "multi_left")  # the bundled one
    with Simulation(scenario) as sim, tempfile.TemporaryDirectory() as tmp:
        api, cmd = sim.api, sim.command
        state = str(Path(tmp) / "scene.xml")
        api.simulation.saveState(state)  # the scene the adapter resets to

        def close_start():
            api.close()
            api.start(cmd)

        result = {
            "load_state_ms": _per_call_ms(lambda: api.simulation.loadState(state), repeats),
            "load_ms": _per_call_ms(lambda: api.load(cmd[1:]), repeats),
            "close_start_ms": _per_call_ms(close_start, repeats),
        }
    result["fastest"] = min(result, key=result.get).removesuffix("_ms")
    return result
