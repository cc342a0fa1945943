"""Run every benchmark in one process and write results/bench.json.

Speed targets are ratios measured side by side in one run (this machine is shared and
noisy); the stage wall times are those of the last `make run` (results/paper/timings.json).
"""

import json
import os
import platform
from pathlib import Path

from aif_sumo import store
from bench import afp, reset, scale

RUN = Path("results") / "paper"
LEARNED = RUN / "online" / "seed-0" / "afp_single.json"  # training run 0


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
    b = results["backends"] = afp.backends()
    print(
        f"(c) bare loop: libsumo {b['libsumo_steps_per_s']:.0f} steps/s, traci "
        f"{b['traci_steps_per_s']:.0f} steps/s, traci/libsumo {b['traci_over_libsumo']:.2f}"
    )
    if not LEARNED.is_file():
        print(f"{LEARNED} not found: run `make run` first for the AFP and eval benchmarks")
    else:
        c = results["afp_step_cost"] = afp.step_cost(RUN)
        print(
            f"(a, b) single_left: bare loop {c['bare_steps_per_s']:.0f} steps/s, AFP (256 "
            f"particles) {c['afp_steps_per_s']:.0f} steps/s, b/a {c['afp_over_bare']:.2f}; the "
            f"agent adds {c['agent_ms_per_step']:.3f} ms to a {c['sumo_ms_per_step']:.3f} ms step"
        )
        t = results["afp_single_left"] = afp.test_success(RUN)
        print(
            f"AFP ({RUN}) on its {t['episodes']} single_left test paths: "
            f"{t['overtake_pct']:.2f}% overtakes {t['outcomes']}"
        )
        w = results["eval_workers"] = scale.workers(RUN)
        print(
            f"(d) eval, AFP on single_left: {w['one_worker_episodes_per_s']:.1f} episodes/s with "
            f"1 worker, {w['n_workers_episodes_per_s']:.1f} with {w['workers']}: "
            f"{w['speedup']:.2f}x (start-up {w['one_worker_startup_s']:.1f} s and "
            f"{w['n_workers_startup_s']:.1f} s, apart)"
        )
        m = results["eval_memory"] = scale.memory(RUN)
        print(
            f"(f) eval peak memory: {m['peak_mib_1000']:.0f} MiB at 1,000 episodes, "
            f"{m['peak_mib_10000']:.0f} MiB at 10,000 ({m['ratio']:.2f}x)"
        )
    timings = RUN / "timings.json"
    if timings.is_file():
        stages = results["paper_protocol_s"] = json.loads(timings.read_text())
        total = sum(v["seconds"] for v in stages.values())
        parts = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in stages.items())
        print(f"(e) the paper protocol, last make run: {total / 60:.1f} min ({parts})")
    out = Path("results") / "bench.json"
    store.write_text(out, json.dumps(results, indent=2) + "\n")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
