"""Choose a training setting on validation seeds: train with each candidate value, play the
frozen learners on validation seeds, and print the table the choice is made from.

    python -m bench.tune online.position_gain_per_s 0.5 1 2 [--config pipelines/paper.toml]
        [--runs 2] [--episodes 100]
    python -m bench.tune baselines.qlearning.alpha 0.1 0.3 0.5

A baseline's own setting (`baselines.<method>.<key>`, its [baselines.<method>] table) is
tuned on that method alone: only it is trained and played.

Each candidate is the config with that one value changed, trained by the stages that read
its table (`aif-sumo demos`, `offline`, `online` for AFP's settings, `aif-sumo baselines` for
the baselines'), `--runs` independent training runs each, into results/tune/<key>-<value>/
(a tuning run stopped and started again goes on where it was). Every trained method the
table concerns is then played, frozen, on the first `--episodes` validation seeds of every
scenario: a split that neither training nor the test draws from. The figure is the mean
safe-overtake % over the runs and scenarios. Two workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np

from aif_sumo import methods
from aif_sumo.config import Config, load_config
from aif_sumo.executor import Executor
from aif_sumo.seeds import episode_seeds
from bench import afp

AFP = ("demos", "offline", "online")
TRAINS = {"demos": AFP, "offline": AFP, "online": AFP, "baselines": ("demos", "baselines")}


def parse(config: Config, table: str, key: str, text: str, method: str | None = None):
    """A candidate value typed like the setting: "0.5", or "0.3,0.6" for a pair."""
    section = config.baselines.of(method) if method else getattr(config, table)
    current = getattr(section, key)
    if isinstance(current, tuple):
        return tuple(type(current[0])(v) for v in text.split(","))
    if isinstance(current, bool):  # as TOML writes it
        if text not in ("true", "false"):
            raise SystemExit(f"{key} {text}: expected true or false")
        return text == "true"
    return type(current)(text)


def label(value) -> str:
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    if isinstance(value, bool):
        return str(value).lower()
    return value if isinstance(value, str) else f"{value:g}"


def candidate(
    config: Config, table: str, key: str, value, runs: int, method: str | None = None
) -> Config:
    """The config with `[table] key = value` (`method`: `[baselines.<method>] key = value`,
    and that method alone), `runs` training runs, in its own run folder."""
    name = f"{method}.{key}" if method else key
    run = dataclasses.replace(
        config.run,
        name=f"{name}-{label(value)}",
        training_seeds=runs,
        results_dir=str(Path(config.run.results_dir) / "tune"),
    )
    current = getattr(config, table)
    if method:
        own = dict(current.per_method)
        own[method] = (*((k, v) for k, v in own.get(method, ()) if k != key), (key, value))
        changed = dataclasses.replace(current, methods=(method,), per_method=tuple(own.items()))
    else:
        changed = dataclasses.replace(current, **{key: value})
    return dataclasses.replace(config, run=run, **{table: changed})


def train(config: Config, table: str) -> None:
    path = config.run_dir / "config.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(config.to_toml())
    for stage in TRAINS[table]:
        cli = [sys.executable, "-m", "aif_sumo.cli", stage, "--config", str(path), "--workers", "2"]
        subprocess.run(cli, check=True, stdout=subprocess.DEVNULL)


def validation_pct(
    config_path: str, method: str, scenario: str, k: int, episodes: int
) -> tuple[float, list[float]]:
    """(safe overtake %, the max |jerk| of each safe overtake) on validation seeds."""
    config = load_config(config_path)
    seeds = episode_seeds("validation", episodes)
    ended = afp.frozen_episodes(config, scenario, seeds, k, method, jerk=True)
    jerks = [jerk for outcome, jerk in ended if outcome == "overtake" and jerk is not None]
    return 100 * sum(outcome == "overtake" for outcome, _ in ended) / episodes, jerks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "setting", help="TABLE.KEY, e.g. online.position_gain_per_s, or baselines.METHOD.KEY"
    )
    parser.add_argument("values", nargs="+", help='candidates; a pair as "0.3,0.6"')
    parser.add_argument("--config", default="pipelines/paper.toml")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    table, *method, key = args.setting.split(".")
    method = method[0] if method else None
    base = load_config(args.config)
    learners = (
        [method] if method else list(base.baselines.methods) if table == "baselines" else ["afp"]
    )
    scenarios = base.eval.scenarios
    rows, per_scenario, worst, jerk = {}, {}, {}, {}
    for value in (parse(base, table, key, text, method) for text in args.values):
        config = candidate(base, table, key, value, args.runs, method)
        train(config, table)
        path = str(config.run_dir / "config.toml")
        tasks = [
            (path, m, s, k, args.episodes)
            for m in learners
            for s in scenarios
            for k in range(args.runs)
        ]
        played = iter(Executor(workers=2).map(validation_pct, tasks))
        per_scenario[value], jerks = {}, {m: [] for m in learners}
        for m in learners:
            for s in scenarios:
                runs = [next(played) for _ in range(args.runs)]
                per_scenario[value][m, s] = [pct for pct, _ in runs]
                jerks[m] += [j for _, js in runs for j in js]
        rows[value] = {
            m: sum(sum(per_scenario[value][m, s]) for s in scenarios) / (len(scenarios) * args.runs)
            for m in learners
        }
        worst[value] = {m: min(min(per_scenario[value][m, s]) for s in scenarios) for m in learners}
        jerk[value] = {
            m: float(np.percentile(jerks[m], 95)) if jerks[m] else float("nan") for m in learners
        }
    where = f"{table}.{method}" if method else table
    print(
        f"[{where}] {key}: safe overtake % on {args.episodes} validation seeds per scenario, "
        f"mean over {len(scenarios)} scenarios and {args.runs} training runs (the worst "
        "run of any scenario; the 95th percentile of the max |jerk| over the safe "
        "overtakes [m/s³])"
    )
    print("| value | " + " | ".join(methods.get(m).label for m in learners) + " | mean |")
    print("|---" * (len(learners) + 2) + "|")
    for value, figures in rows.items():
        cells = " | ".join(
            f"{figures[m]:.2f} (worst {worst[value][m]:.0f}; jerk {jerk[value][m]:.1f})"
            for m in learners
        )
        print(f"| {label(value)} | {cells} | {sum(figures.values()) / len(learners):.2f} |")
    best = max(rows, key=lambda v: sum(rows[v].values()))
    print(f"best: {args.setting} = {label(best)}")
    print("\nper scenario: the mean over the training runs (their range)")
    print("| value | method | " + " | ".join(scenarios) + " |")
    print("|---" * (len(scenarios) + 2) + "|")
    for value, figures in per_scenario.items():
        for m in learners:
            cells = " | ".join(
                f"{sum(f) / len(f):.1f} ({min(f):.0f}–{max(f):.0f})"
                for f in (figures[m, s] for s in scenarios)
            )
            print(f"| {label(value)} | {methods.get(m).label} | {cells} |")


if __name__ == "__main__":
    main()
