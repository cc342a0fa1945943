"""The paper run's frozen models on the held-out suite (sumo_scenarios/held_out): safe
overtakes per family, and the frozen AFP's mean ε and exploring share. Training run 0, the
first `--episodes` test seeds; a first look, not the suite's evaluation.

    python -m bench.held_out [--run results/paper] [--episodes 30] [--methods afp,qlearning]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from aif_sumo import methods, replay
from aif_sumo.config import load_config
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Simulation

HELD_OUT = Path(__file__).resolve().parent.parent / "sumo_scenarios" / "held_out"


def play(config, family: str, method: str, episodes: int) -> tuple[float, float, float]:
    """(safe overtake %, mean ε, exploring share) of training run 0's frozen `method` on the
    first `episodes` test seeds of `family` (ε and the share: NaN for a method without them)."""
    scenario = find_scenario(config.run.scenarios_dir, family)
    played = methods.get(method)
    agent = played.frozen(config, len(scenario.objects), 0)
    safe, eps, explore = 0, [], []
    with Simulation(scenario, seed=config.run.seed) as sim:
        for seed in episode_seeds("test", episodes):
            safe += played.test_episode(config, sim, agent, seed).outcome == "overtake"
            for r in getattr(agent, "records", []):
                if r.epsilon is not None:  # the start, or a step lost before the first estimate
                    eps.append(r.epsilon)
                    explore.append(r.mode == "explore")
    return 100 * safe / episodes, _mean(eps), _mean(explore)


def _mean(values: list) -> float:
    return float(np.mean(values)) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", default="results/paper")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--methods", default="afp,qlearning")
    args = parser.parse_args()
    run = Path(args.run)  # what the run was made with: a tuning run's own file, else eval's
    config = load_config(run / "config.toml") if (run / "config.toml").is_file() else (
        replay.run_config(run))  # fmt: skip
    config = dataclasses.replace(config, run=dataclasses.replace(
        config.run, scenarios_dir=str(HELD_OUT)))  # fmt: skip
    names = args.methods.split(",")
    families = sorted(p.parent.name for p in HELD_OUT.glob("*/*.sumocfg"))
    print("| family | " + " | ".join(methods.get(m).label for m in names)
          + " | AFP's mean ε | AFP's exploring share |")  # fmt: skip
    print("|---" * (len(names) + 3) + "|")
    for family in families:
        figures = {m: play(config, family, m, args.episodes) for m in names}
        afp = figures.get("afp", (np.nan,) * 3)
        cells = " | ".join(f"{figures[m][0]:.0f}%" for m in names)
        print(f"| {family} | {cells} | {afp[1]:.2f} | {afp[2]:.2f} |", flush=True)


if __name__ == "__main__":
    main()
