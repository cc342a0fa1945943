"""Run every benchmark in one process and write results/bench.json."""

import json
import os
import platform
from pathlib import Path

from aif_sumo import store
from bench import reset


def main() -> None:
    results = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "versions": store.versions(),
        "reset": reset.run(),
    }
    r = results["reset"]
    print(
        f"episode reset: load {r['load_ms']:.2f} ms, close+start {r['close_start_ms']:.2f} ms, "
        f"loadState {r['load_state_ms']:.2f} ms -> fastest: {r['fastest']}"
    )
    out = Path("results") / "bench.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
