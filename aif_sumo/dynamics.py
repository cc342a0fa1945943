"""AFP's learning dynamics over training (the paper's Figs. 3a and 5), over training seeds:
per scenario family, how often the agent explores, its mean ε, its mean free energy and the
actions of its successful episodes, per block of its own training episodes; and how well ε
tells the expert's situations from those the expert never showed (ROC AUC), before and after
incremental learning.

The log is the online stage's `episodes.parquet`: each episode's decisions, how many of them
explored and their mean ε stand in for its steps (shares and means over steps are sums over
episodes). An agent's episodes are counted in its own run (agent, training seed) in training
order, as in `curves`.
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
SHOWN, UNSHOWN = (
    {"single": "single_left", "multi": "multi_left"},
    {"single": "single_right", "multi": "multi_right"},
)
COLUMNS = [
    *RUN,
    "scenario",
    "episode",
    "outcome",
    "actions",
    "mean_free_energy",
    "decisions",
    "explored",
    "mean_epsilon",
]


def training_episodes(run_dir: Path | str) -> pd.DataFrame:
    """The online stage's episodes, each with `order`: its place in its own run's training
    (0-based)."""
    path = Path(run_dir) / "online" / "episodes.parquet"
    episodes = store.read_table(path, COLUMNS, "online").select(COLUMNS).to_pandas()
    episodes = episodes.sort_values([*RUN, "episode"], kind="stable")
    episodes["order"] = episodes.groupby(RUN).cumcount()
    return episodes.reset_index(drop=True)


def per_block(episodes: pd.DataFrame, block: int = 500) -> pd.DataFrame:
    """Per (training seed, scenario, block of `block` of its agent's episodes) every measure
    of `MEASURES`. Columns: training_seed, scenario, block, episodes_end, and the measures."""
    episodes = episodes.assign(block=episodes.order // block)
    out = _measures(episodes)
    # where a block ends: the last one may be short (a run of 2,510 episodes)
    ends = episodes.groupby(["training_seed", "scenario", "block"]).order.max() + 1
    return out.merge(ends.rename("episodes_end").reset_index())


def first_and_last(episodes: pd.DataFrame, n: int = 500) -> pd.DataFrame:
    """Every measure over the first `n` and the last `n` episodes of each run: as `per_block`,
    with block 0 the first n and block 1 the last n."""
    length = episodes.groupby(RUN).order.transform("max") + 1
    block = np.select([episodes.order < n, episodes.order >= length - n], [0, 1], -1)
    out = _measures(episodes.assign(block=block))
    return out[out.block >= 0].assign(episodes_end=lambda d: np.where(d.block == 0, n, -1))


def _measures(episodes: pd.DataFrame) -> pd.DataFrame:
    by = ["training_seed", "scenario", "block"]
    weighted = episodes.assign(epsilon_sum=episodes.mean_epsilon.fillna(0) * episodes.decisions)
    sums = weighted.groupby(by)[["decisions", "explored", "epsilon_sum"]].sum()
    decided = sums.decisions.where(sums.decisions > 0)  # over decision steps, as ε is
    out = pd.DataFrame(
        {"exploring": sums.explored / decided, "epsilon": sums.epsilon_sum / decided}
    )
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
    return pd.DataFrame(
        rows, columns=["scenario", "block", "episodes_end", "measure", "mean", "lo", "hi"]
    )


def epsilon_auc(episodes: pd.DataFrame, first: int | None = None, last: int | None = None):
    """Per (agent, training seed) the ROC AUC of an episode's mean ε at telling episodes of
    the family the expert never showed (positive) from episodes of its own (`SHOWN`), over
    the first `first` or the last `last` training episodes of each run: P(mean ε there >
    mean ε in the expert's situations), ties half. Columns: agent, training_seed, auc."""
    rows = []
    episodes = episodes[episodes.decisions > 0]
    for (agent, seed), run in episodes.groupby(RUN, sort=True):
        end = run.order.max() + 1
        run = run[run.order < first] if first is not None else run[run.order >= end - last]
        unshown = run.mean_epsilon[run.scenario == UNSHOWN.get(agent)].to_numpy()
        shown = run.mean_epsilon[run.scenario == SHOWN.get(agent)].to_numpy()
        if len(unshown) and len(shown):
            u = mannwhitneyu(unshown, shown).statistic
            rows.append((agent, seed, float(u) / (len(unshown) * len(shown))))
    return pd.DataFrame(rows, columns=["agent", "training_seed", "auc"])
