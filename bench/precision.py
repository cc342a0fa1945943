"""Choose the frozen AFP agent's action precision ([eval] afp_precision) on validation seeds.

    python -m bench.precision [--config pipelines/paper.toml] [--episodes 100] [1 2 3 4 6]

Plays a trained run's AFP models (every training run), frozen, on the first `--episodes`
validation seeds of each scenario (a split neither training nor the test draws from) at
each precision, and prints the mean overtake % over the training runs per scenario. Two
workers.
"""

from __future__ import annotations

import argparse
import dataclasses

from aif_sumo.config import load_config
from aif_sumo.executor import Executor
from aif_sumo.seeds import episode_seeds
from bench import afp


def overtake_pct(
    config_path: str, precision: float, scenario: str, episodes: int, training_seed: int
) -> float:
    config = load_config(config_path)
    config = dataclasses.replace(
        config, eval=dataclasses.replace(config.eval, afp_precision=precision)
    )
    seeds = episode_seeds("validation", episodes)
    outcomes = afp.frozen_outcomes(config, scenario, seeds, training_seed)
    return 100 * outcomes["overtake"] / episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="pipelines/paper.toml")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("precisions", nargs="*", type=float, default=[1, 2, 3, 4, 6])
    args = parser.parse_args()
    config = load_config(args.config)
    scenarios, runs = config.eval.scenarios, range(config.run.training_seeds)
    tasks = [
        (args.config, p, s, args.episodes, k)
        for p in args.precisions
        for s in scenarios
        for k in runs
    ]
    pct = iter(Executor(workers=2).map(overtake_pct, tasks))
    print(
        f"overtake % on {args.episodes} validation seeds per scenario, mean over "
        f"{len(runs)} training runs"
    )
    print("| precision | " + " | ".join(scenarios) + " | mean |")
    print("|---" * (len(scenarios) + 2) + "|")
    for p in args.precisions:
        row = [sum(next(pct) for _ in runs) / len(runs) for _ in scenarios]
        cells = " | ".join(f"{v:.2f}" for v in row)
        print(f"| {p:g} | {cells} | {sum(row) / len(row):.2f} |")


if __name__ == "__main__":
    main()
