"""A run's frozen models on the held-out suite (sumo_scenarios/held_out), on validation
seeds: safe overtakes per family, the mean over the training runs, the worst run and the
outcome mix. What a design choice for roads no learner trained on is checked on; the
suite's test seeds stay for `make generalize` to report.

    python -m bench.held_out [--run results/paper] [--episodes 100] [--methods afp]
        [--families three_lane_left,cut_out_right]

`--run`: a tuning run (results/tune/<key>-<value>, its own config.toml) or a run eval
played (its recorded config). Two workers.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
from pathlib import Path

from aif_sumo import methods, replay
from aif_sumo.config import load_config
from aif_sumo.executor import Executor
from aif_sumo.seeds import episode_seeds
from bench import afp

HELD_OUT = Path(__file__).resolve().parent.parent / "sumo_scenarios" / "held_out"


def run_config(run: Path):
    """What the run was made with, playing the held-out suite."""
    config = (
        load_config(run / "config.toml")
        if (run / "config.toml").is_file()
        else (replay.run_config(run))
    )
    return dataclasses.replace(
        config, run=dataclasses.replace(config.run, scenarios_dir=str(HELD_OUT))
    )


def outcomes(run: str, method: str, family: str, k: int, episodes: int) -> collections.Counter:
    """How training run k's frozen `method` ends the first `episodes` validation seeds."""
    config = run_config(Path(run))
    return afp.frozen_outcomes(config, family, episode_seeds("validation", episodes), k, method)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", default="results/paper")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--methods", default="afp")
    parser.add_argument("--families", default="", help="comma-separated; all by default")
    args = parser.parse_args()
    runs = range(run_config(Path(args.run)).run.training_seeds)
    names = args.methods.split(",")
    families = (
        args.families.split(",")
        if args.families
        else sorted(p.parent.name for p in HELD_OUT.glob("*/*.sumocfg"))
    )
    tasks = [(args.run, m, f, k, args.episodes) for m in names for f in families for k in runs]
    ended = iter(Executor(workers=2).map(outcomes, tasks))
    print(
        f"Safe overtake % of {args.run}'s frozen models on {args.episodes} validation seeds "
        f"per held-out family: the mean over {len(runs)} training runs, the worst run and "
        "the outcomes of every episode"
    )
    print("| family | method | mean | worst run | runs | outcomes |\n|---|---|---|---|---|---|")
    for m in names:
        for f in families:
            counts = [next(ended) for _ in runs]
            pct = [100 * c["overtake"] / args.episodes for c in counts]
            mix = sum(counts, collections.Counter())
            print(
                f"| {f} | {methods.get(m).label} | {sum(pct) / len(pct):.1f} | {min(pct):.0f} "
                f"| {' / '.join(f'{p:.0f}' for p in pct)} | "
                f"{', '.join(f'{o} {n}' for o, n in mix.most_common())} |"
            )


if __name__ == "__main__":
    main()
