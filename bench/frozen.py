"""Choose a setting of the frozen AFP agent ([eval] afp_*) on validation seeds.

    python -m bench.frozen afp_expert_weight 0 1 3 [--set afp_remember_seen=true]
        [--config results/tune/outcome_rows-every/config.toml] [--episodes 40]

Plays a trained run's AFP models (every training run), frozen, with each value of the key
(and the `--set` ones beside it), on the first `--episodes` validation seeds of each of its
[eval] scenarios (a split neither training nor the test draws from), and prints the safe
overtake % per scenario (the mean over the training runs, their range), the mean over the
scenarios and the worst run of any. Nothing is trained: the choice is made on the models as
they are. Two workers.
"""

from __future__ import annotations

import argparse
import dataclasses

from aif_sumo.config import FROZEN_AFP_KEYS, EvalConfig, load_config
from aif_sumo.executor import Executor
from aif_sumo.seeds import episode_seeds
from bench import afp


def value(key: str, text: str):
    """`text` typed as [eval] `key` is ("true"/"false" for a bool, as TOML writes it)."""
    if key not in FROZEN_AFP_KEYS:
        raise SystemExit(f"{key}: expected one of {', '.join(FROZEN_AFP_KEYS)}")
    if isinstance(getattr(EvalConfig(), key), bool):
        if text not in ("true", "false"):
            raise SystemExit(f"{key} {text}: expected true or false")
        return text == "true"
    return float(text)


def safe_pct(config_path: str, frozen: dict, scenario: str, episodes: int, k: int) -> float:
    config = load_config(config_path)
    config = dataclasses.replace(config, eval=dataclasses.replace(config.eval, **frozen))
    outcomes = afp.frozen_outcomes(config, scenario, episode_seeds("validation", episodes), k)
    return 100 * outcomes["overtake"] / episodes


def table(config_path: str, key: str, values: list, fixed: dict, episodes: int) -> str:
    """The Markdown table the choice is made from."""
    config = load_config(config_path)
    scenarios, runs = config.eval.scenarios, range(config.run.training_seeds)
    tasks = [
        (config_path, {**fixed, key: v}, s, episodes, k)
        for v in values
        for s in scenarios
        for k in runs
    ]
    pct = iter(Executor(workers=2).map(safe_pct, tasks))
    lines = [
        f"safe overtake % on {episodes} validation seeds per scenario, the mean over "
        f"{len(runs)} training runs (their range)"
        + "".join(f", {k} = {str(v).lower()}" for k, v in fixed.items()),
        f"| {key} | " + " | ".join(scenarios) + " | mean | worst run |",
        "|---" * (len(scenarios) + 3) + "|",
    ]
    for v in values:
        per = [[next(pct) for _ in runs] for _ in scenarios]
        means = [sum(r) / len(r) for r in per]
        cells = " | ".join(
            f"{m:.1f} ({min(r):g}–{max(r):g})" for m, r in zip(means, per, strict=True)
        )
        worst = min(min(r) for r in per)
        shown = str(v).lower() if isinstance(v, bool) else f"{v:g}"
        lines.append(f"| {shown} | {cells} | {sum(means) / len(means):.2f} | {worst:g} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("key")
    parser.add_argument("values", nargs="+")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--config", default="pipelines/paper.toml")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    fixed = {}
    for pair in args.set:
        k, _, v = pair.partition("=")
        fixed[k] = value(k, v)
    values = [value(args.key, v) for v in args.values]
    print(table(args.config, args.key, values, fixed, args.episodes))


if __name__ == "__main__":
    main()
