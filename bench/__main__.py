"""Run every benchmark in one process and write results/bench.json."""

import json
import os
import platform
from pathlib import Path

from aif_sumo import store
from bench import afp, reset

LEARNED = Path("results") / "paper" / "online" / "afp_single.json"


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
    if LEARNED.is_file():
        c = results["afp_step_cost"] = afp.step_cost(LEARNED)
        print(
            f"single_left: bare loop {c['bare_steps_per_s']:.0f} steps/s, AFP (256 particles) "
            f"{c['afp_steps_per_s']:.0f} steps/s, ratio {c['afp_over_bare']:.2f}; the agent "
            f"adds {c['agent_ms_per_step']:.2f} ms to a {c['sumo_ms_per_step']:.2f} ms step"
        )
        t = results["afp_single_left"] = afp.test_success(LEARNED)
        print(
            f"AFP ({LEARNED}) on {t['episodes']} single_left test paths: "
            f"{t['overtake_pct']:.2f}% overtakes {t['outcomes']}"
        )
    else:
        print(f"{LEARNED} not found: run `make run` first for the AFP benchmarks")
    out = Path("results") / "bench.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
