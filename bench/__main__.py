"""Run every benchmark in one process and write results/bench.json.

This machine is shared and noisy: every speed figure comes from runs of the two things
compared in turn (A, B, A, B, …; `bench.paired`), given as the median with its min–max over
the pairs, the ratio taken within each pair. The stage wall times are those of the last
`make run` (results/paper/timings.json).
"""

import importlib.util
import json
import os
import platform
from pathlib import Path

from aif_sumo import plan, store
from bench import afp, floor, gradients, reset, scale

RUN = Path("results") / "paper"
LEARNED = RUN / "online" / "seed-0" / "afp_single.npz"  # training run 0
ONCOMING = Path("results") / "oncoming"  # the tier's run, whose AFP models looking is timed on


def _spread(d: dict, fmt: str = ".2f") -> str:
    return f"{d['median']:{fmt}} ({d['min']:{fmt}}–{d['max']:{fmt}})"


def _workers(w: dict) -> str:
    return (
        f"{w['stage']} with {w['workers']} workers against 1, whole processes, {w['pairs']} "
        f"pairs: {_spread(w['b_over_a'])}x ({_spread(w['a'], '.1f')} against "
        f"{_spread(w['b'], '.1f')} episodes/s; CPU time x{_spread(w['cpu_n_over_1'])}); "
        f"processes left behind: {w['left_behind']}"
    )


def main() -> None:
    results = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "versions": store.versions(),
        "code": plan.package_digest(),  # the code timed: `status` says when it is not today's
        "reset": reset.run(),
    }
    r = results["reset"]
    print(
        f"episode reset: load {r['load_ms']:.2f} ms, close+start {r['close_start_ms']:.2f} ms, "
        f"loadState {r['load_state_ms']:.2f} ms -> fastest: {r['fastest']}"
    )
    b = results["backends"] = afp.backends()
    print(
        f"bare loop: libsumo {b['libsumo_steps_per_s']:.0f} steps/s, traci "
        f"{b['traci_steps_per_s']:.0f} steps/s, traci/libsumo {b['traci_over_libsumo']:.2f}"
    )
    w = results["training_workers"] = scale.training_workers()
    print(_workers(w))
    if not LEARNED.is_file():
        print(f"{LEARNED} not found: run `make run` first for the AFP and eval benchmarks")
    else:
        c = results["afp_step_cost"] = afp.step_cost(RUN)
        print(
            f"single_left, {c['pairs']} pairs: bare loop {_spread(c['bare_steps_per_s'], '.0f')}"
            f" steps/s, AFP (256 particles) {_spread(c['afp_steps_per_s'], '.0f')}, b/a "
            f"{_spread(c['afp_over_bare'])}; the agent adds "
            f"{_spread(c['agent_ms_per_step'], '.3f')} ms to a "
            f"{_spread(c['sumo_ms_per_step'], '.3f')} ms step"
        )
        g = results["afp_growth_cost"] = afp.growth_cost(RUN)
        n = g["configurations"]
        print(
            f"AFP's decision with its {n['learned']} configurations against the expert's "
            f"{n['expert']} alone, on the same single_left states, {g['pairs']} pairs: "
            f"{_spread(g['cost_learned_over_expert'])}x the cost "
            f"({_spread(g['learned_decisions_per_s'], '.0f')} against "
            f"{_spread(g['expert_decisions_per_s'], '.0f')} decisions/s)"
        )
        if (ONCOMING / "online" / "seed-0" / "afp_single.npz").is_file():
            k = results["afp_looking_cost"] = afp.looking_cost(ONCOMING)
            print(
                f"AFP's decision looking before it leaps (as {afp.LOOKING} sets it) against "
                f"not, on the same {k['family']} states of the oncoming tier, {k['pairs']} "
                f"pairs: {_spread(k['cost_looking_over_plain'])}x the cost "
                f"({_spread(k['looking_decisions_per_s'], '.0f')} against "
                f"{_spread(k['plain_decisions_per_s'], '.0f')} decisions/s)"
            )
        t = results["afp_single_left"] = afp.test_success(RUN)
        print(
            f"AFP ({RUN}) on its {t['episodes']} single_left test paths: "
            f"{t['overtake_pct']:.2f}% overtakes {t['outcomes']}"
        )
        w = results["eval_workers"] = scale.eval_workers(RUN)
        print(f"{_workers(w)}; start-up of an eval process {_spread(w['start_up_s'])} s")
        if importlib.util.find_spec("ray") is None:
            print("Ray is not installed (pip install 'aif_sumo[ray]'): no cluster run")
        else:
            c = results["cluster"] = scale.cluster(RUN)
            print(
                f"eval on a two-node Ray cluster (1 CPU a node), {c['pairs']} pairs: "
                f"{_spread(c['cluster'], '.1f')} episodes/s against "
                f"{_spread(c['local_2_workers'], '.1f')} with 2 local workers "
                f"({_spread(c['cluster_over_local'])}x)"
            )
        m = results["eval_memory"] = scale.memory(RUN)
        print(
            f"eval peak memory: {m['peak_mib_1000']:.0f} MiB at 1,000 episodes, "
            f"{m['peak_mib_10000']:.0f} MiB at 10,000 ({m['ratio']:.2f}x)"
        )
    timings = RUN / "timings.json"
    if timings.is_file():
        stages = results["paper_protocol_s"] = json.loads(timings.read_text())
        total = sum(v["seconds"] for v in stages.values())
        parts = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in stages.items())
        print(f"the paper protocol, last make run: {total / 60:.1f} min ({parts})")
    if "afp_step_cost" in results:  # the bare loop's step time, measured above
        bare = results["afp_step_cost"]["bare_steps_per_s"]["median"]
        f = results["sumo_floor"] = floor.floor(bare, r["load_state_ms"])
        print(
            f"the protocol's SUMO floor: {f['steps'] / 1e6:.2f} M steps at {bare:.0f} steps/s "
            f"and {f['episodes']:,} resets at {r['load_state_ms']:.2f} ms, over the workers: "
            f"{f['floor_s'] / 60:.1f} min; make run and make generalize took "
            f"{f['wall_s'] / 60:.1f} min, {f['wall_over_floor']:.2f}x the floor"
        )
        for name, st in f["stages"].items():
            print(f"  {name}: {st['wall_s'] or 0:.0f} s against a floor of {st['floor_s']:.0f} s")
        workers = f["stages"].get("paper/baselines", {}).get("workers", 1)
        g = results["gradient_floor"] = gradients.floor(workers)
        with_rl = f["floor_s"] + g["floor_s"]
        f["floor_with_gradients_s"], f["wall_over_floor_with_gradients"] = (
            with_rl,
            f["wall_s"] / with_rl,
        )
        print(
            "the deep-RL learners' own updates, timed alone: "
            + ", ".join(
                f"{m} {v['updates']:,} updates, {v['floor_s'] / 60:.1f} min"
                for m, v in g.items()
                if isinstance(v, dict)
            )
            + f"; the protocol took {f['wall_over_floor_with_gradients']:.2f}x its floor of "
            f"SUMO plus those ({with_rl / 60:.1f} min)"
        )
    out = Path("results") / "bench.json"
    store.write_text(out, json.dumps(results, indent=2) + "\n")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
