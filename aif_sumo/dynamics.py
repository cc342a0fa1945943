"""AFP's learning dynamics over training (the paper's Figs. 3a and 5), over training seeds:
per scenario family, how often the agent explores, its mean ε, its mean free energy and the
actions of its successful episodes, per block of its own training episodes; and how well ε
tells the expert's situations from those the expert never showed (ROC AUC), before and after
incremental learning.

The logs are the online stage's `episodes.parquet` and `steps.parquet`. An agent's episodes
are counted in its own run (agent, training seed) in training order, as in `curves`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

from aif_sumo import store
from aif_sumo.stats import bootstrap_mean

RUN = ["agent", "training_seed"]
MEASURES = {
    "exploring": "exploring share",
    "epsilon": "mean ε",
    "free_energy": "mean free energy",
    "actions": "actions per safe overtake",
}
# the expert's families (its demonstrations pass on the left) against those it never showed
SHOWN, UNSHOWN = {"single": "single_left", "multi": "multi_left"}, {
    "single": "single_right", "multi": "multi_right"}  # fmt: skip


def training_steps(run_dir: Path | str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(episodes, decision steps) of the online stage's logs, each with `order`: the episode's
    place in its own run's training (0-based)."""
    online = Path(run_dir) / "online"

    def read(name: str, columns: list[str]) -> pd.DataFrame:
        return store.read_table(online / name, columns, "online").select(columns).to_pandas()

    episodes = read("episodes.parquet",
                    [*RUN, "scenario", "episode", "outcome", "actions", "mean_free_energy"])
    steps = read("steps.parquet", [*RUN, "episode", "mode", "epsilon"])
    episodes = episodes.sort_values([*RUN, "episode"], kind="stable")
    episodes["order"] = episodes.groupby(RUN).cumcount()
    steps = steps[steps.epsilon.notna()].merge(  # decision steps: each has its estimate
        episodes[[*RUN, "episode", "scenario", "order"]], on=[*RUN, "episode"]
    )
    return episodes.reset_index(drop=True), steps


def per_block(episodes: pd.DataFrame, steps: pd.DataFrame, block: int = 500) -> pd.DataFrame:
    """Per (training seed, scenario, block of `block` of its agent's episodes) every measure
    of `MEASURES`. Columns: training_seed, scenario, block, episodes_end, and the measures."""
    episodes = episodes.assign(block=episodes.order // block)
    out = _measures(episodes, steps.assign(block=steps.order // block))
    # where a block ends: the last one may be short (a run of 2,510 episodes)
    ends = episodes.groupby(["training_seed", "scenario", "block"]).order.max() + 1
    return out.merge(ends.rename("episodes_end").reset_index())


def first_and_last(episodes: pd.DataFrame, steps: pd.DataFrame, n: int = 500) -> pd.DataFrame:
    """Every measure over the first `n` and the last `n` episodes of each run: as `per_block`,
    with block 0 the first n and block 1 the last n."""
    length = episodes.groupby(RUN).order.transform("max") + 1
    ends = episodes[[*RUN, "episode"]].assign(length=length)
    steps = steps.merge(ends, on=[*RUN, "episode"])

    def window(df, length):
        return np.select([df.order < n, df.order >= length - n], [0, 1], -1)

    out = _measures(episodes.assign(block=window(episodes, length)),
                    steps.assign(block=window(steps, steps.length)))  # fmt: skip
    return out[out.block >= 0].assign(episodes_end=lambda d: np.where(d.block == 0, n, -1))


def _measures(episodes: pd.DataFrame, steps: pd.DataFrame) -> pd.DataFrame:
    by = ["training_seed", "scenario", "block"]
    out = steps.assign(exploring=steps["mode"] == "explore").groupby(by)[
        ["exploring", "epsilon"]].mean()  # fmt: skip
    out["free_energy"] = episodes.groupby(by).mean_free_energy.mean()
    safe = episodes[episodes.outcome == "overtake"]
    out["actions"] = safe.groupby(by).actions.mean()
    return out.reset_index()


def over_seeds(blocks: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """Per (scenario, block, measure) the mean over training seeds and its 95% bootstrap
    interval (lo = hi = the value with one seed). Columns: scenario, block, episodes_end,
    measure, mean, lo, hi."""
    rows = []
    for (scenario, b), group in blocks.groupby(["scenario", "block"], sort=False):
        for measure in MEASURES:
            values = group[measure].dropna().to_numpy(dtype=float)
            if not len(values):
                continue
            mean = float(values.mean())
            lo, hi = bootstrap_mean(values, rng) if len(values) >= 2 else (mean, mean)
            rows.append((scenario, int(b), int(group.episodes_end.max()), measure, mean, lo, hi))
    return pd.DataFrame(rows, columns=["scenario", "block", "episodes_end", "measure", "mean",
                                       "lo", "hi"])  # fmt: skip


def epsilon_auc(steps: pd.DataFrame, first: int | None = None, last: int | None = None):
    """Per (agent, training seed) the ROC AUC of ε at telling steps of the family the expert
    never showed (positive) from steps of its own (`SHOWN`), over the first `first` or the
    last `last` training episodes of each run: P(ε there > ε in the expert's situations),
    ties half. Columns: agent, training_seed, auc."""
    rows = []
    for (agent, seed), run in steps.groupby(RUN, sort=True):
        end = run.order.max() + 1
        run = run[run.order < first] if first is not None else run[run.order >= end - last]
        unshown = run.epsilon[run.scenario == UNSHOWN.get(agent)].to_numpy()
        shown = run.epsilon[run.scenario == SHOWN.get(agent)].to_numpy()
        if len(unshown) and len(shown):
            u = mannwhitneyu(unshown, shown).statistic
            rows.append((agent, seed, float(u) / (len(unshown) * len(shown))))
    return pd.DataFrame(rows, columns=["agent", "training_seed", "auc"])
