"""Choose the frozen AFP agent's action precision ([eval] afp_precision) without the test set.

    python -m bench.precision [--config pipelines/paper.toml] [--episodes 500] [1 2 3 4 6]

Plays a trained run's AFP models, frozen, on training-split seeds the online stage never
used (it used the first ⌈start_positions / scenarios⌉ of each scenario; the test seeds are
another split), at each precision, and prints the overtake % per scenario. Two workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from aif_sumo.config import load_config
from aif_sumo.executor import Executor
from aif_sumo.seeds import episode_seeds
from bench import afp


def held_out_seeds(config, episodes: int) -> list[int]:
    used = math.ceil(config.online.start_positions / len(config.online.scenarios))
    return episode_seeds("train", used + episodes)[used:]


def overtake_pct(config_path: str, precision: float, scenario: str, episodes: int) -> float:
    config = load_config(config_path)
    config = dataclasses.replace(
        config, eval=dataclasses.replace(config.eval, afp_precision=precision)
    )
    outcomes = afp.frozen_outcomes(config, scenario, held_out_seeds(config, episodes))
    return 100 * outcomes["overtake"] / episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="pipelines/paper.toml")
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("precisions", nargs="*", type=float, default=[1, 2, 3, 4, 6])
    args = parser.parse_args()
    scenarios = load_config(args.config).eval.scenarios
    tasks = [(args.config, p, s, args.episodes) for p in args.precisions for s in scenarios]
    pct = iter(Executor(workers=2).map(overtake_pct, tasks))
    print(f"overtake % on {args.episodes} held-out training seeds per scenario")
    print("| precision | " + " | ".join(scenarios) + " | mean |")
    print("|---" * (len(scenarios) + 2) + "|")
    for p in args.precisions:
        row = [next(pct) for _ in scenarios]
        cells = " | ".join(f"{v:.2f}" for v in row)
        print(f"| {p:g} | {cells} | {sum(row) / len(row):.2f} |")


if __name__ == "__main__":
    main()
