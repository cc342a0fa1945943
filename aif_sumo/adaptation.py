"""What keeping on learning is worth: the measures of continual learning (Continual World,
Wołczyk et al. 2021) over the adapt stage's test episodes (`stages.adapt`).

- the safe share at each checkpoint of an adaptation, per method, start ("adapted" from the
  trained models, or "scratch") and family: the mean over training runs, with its 95%
  bootstrap interval over them and the worst run;
- AUC, the area under the safe-share curve over the budget (trapezoids between checkpoints,
  over the budget), per run; forward transfer = (AUC − AUC_scratch) / (1 − AUC_scratch),
  AUC_scratch the mean over runs of the learner from scratch;
- episodes to 90%: the first checkpoint at which the mean over runs is safe in 90%;
- forgetting on each row the models were tested on: the safe share before adaptation minus
  after it, run by run (positive: forgotten);
- ε at arrival: the ROC AUC with which AFP's mean ε per episode tells the family's episodes
  (checkpoint 0: its trained models, frozen) from those of the rows it trained on.

A safe share is in % of the episodes: only a safe overtake counts (`rollout.OUTCOMES`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from aif_sumo.stats import bootstrap_mean

TARGET_PCT = 90.0  # the safe share "episodes to 90%" counts to
RUN = ["method", "start", "training_seed", "family", "checkpoint", "scenario"]


def safe_by_run(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per method, start, training run, family, checkpoint and scenario played: episodes,
    and the safe share [%]."""
    df = episodes.assign(safe=episodes.outcome == "overtake")
    out = df.groupby(RUN, sort=False).safe.agg(["size", "mean"]).reset_index()
    return (
        out.rename(columns={"size": "episodes"})
        .assign(safe_pct=100 * out["mean"])
        .drop(columns="mean")
    )


def over_runs(values, rng: np.random.Generator) -> dict[str, float]:
    """The mean of per-run values, its 95% bootstrap interval (NaN with one run) and the
    worst run."""
    v = np.asarray(values, dtype=float)
    lo, hi = bootstrap_mean(v, rng) if len(v) > 1 else (np.nan, np.nan)
    return {"mean": float(v.mean()), "lo": lo, "hi": hi, "worst": float(v.min()), "runs": len(v)}


def curves(episodes: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """The safe share on the family at each checkpoint, per method, start and family."""
    runs = safe_by_run(episodes)
    runs = runs[(runs.start != "trained") & (runs.scenario == runs.family)]
    rows = []
    for (method, start, family, c), g in runs.groupby(
        ["method", "start", "family", "checkpoint"], sort=False
    ):
        s = over_runs(g.safe_pct, rng)
        rows.append(
            {
                "method": method,
                "start": start,
                "family": family,
                "checkpoint": int(c),
                "safe_pct": s["mean"],
                "lo": s["lo"],
                "hi": s["hi"],
                "worst_pct": s["worst"],
                "runs": s["runs"],
            }
        )
    return pd.DataFrame(rows)


def auc(checkpoints, safe_pct) -> float:
    """The area under a safe-share curve [%] over its checkpoints, over the budget (0–1)."""
    x, y = np.asarray(checkpoints, dtype=float), np.asarray(safe_pct, dtype=float) / 100
    if x[-1] == 0:
        return float(y[0])
    return float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(x)) / x[-1])


def episodes_to(target_pct: float, checkpoints, safe_pct) -> int | None:
    """The first checkpoint with a safe share of at least `target_pct` (None: none)."""
    for c, s in zip(checkpoints, safe_pct, strict=True):
        if s >= target_pct:
            return int(c)
    return None


def transfer(episodes: pd.DataFrame, checkpoints, rng: np.random.Generator) -> pd.DataFrame:
    """Per method and family: the adapted learner's safe share on arrival and at the budget,
    the learner's from scratch at the budget, AUCs, forward transfer (mean over runs, with
    its interval) and the episodes each needs to reach 90% (from the mean curve)."""
    runs = safe_by_run(episodes)
    runs = runs[(runs.start != "trained") & (runs.scenario == runs.family)]
    rows = []
    for (method, family), g in runs.groupby(["method", "family"], sort=False):
        curve = {
            start: g[g.start == start].pivot(
                index="training_seed", columns="checkpoint", values="safe_pct"
            )[list(checkpoints)]
            for start in ("adapted", "scratch")
        }
        aucs = {
            start: np.array([auc(checkpoints, r) for r in c.to_numpy()])
            for start, c in curve.items()
        }
        reference = float(aucs["scratch"].mean())
        ft = (
            (aucs["adapted"] - reference) / (1 - reference)
            if reference < 1
            else np.full(len(aucs["adapted"]), np.nan)
        )
        f = (
            over_runs(ft, rng)
            if np.isfinite(ft).all()
            else {"mean": np.nan, "lo": np.nan, "hi": np.nan}
        )
        end = over_runs(curve["adapted"][checkpoints[-1]], rng)
        mean = {start: c.mean().to_numpy() for start, c in curve.items()}
        rows.append(
            {
                "method": method,
                "family": family,
                "budget": int(checkpoints[-1]),
                "arrival_pct": float(mean["adapted"][0]),
                "final_pct": end["mean"],
                "final_lo": end["lo"],
                "final_hi": end["hi"],
                "final_worst_pct": end["worst"],
                "scratch_final_pct": float(mean["scratch"][-1]),
                "auc": float(aucs["adapted"].mean()),
                "auc_scratch": reference,
                "forward_transfer": f["mean"],
                "ft_lo": f["lo"],
                "ft_hi": f["hi"],
                "episodes_to_90": episodes_to(TARGET_PCT, checkpoints, mean["adapted"]),
                "scratch_episodes_to_90": episodes_to(TARGET_PCT, checkpoints, mean["scratch"]),
            }
        )
    return pd.DataFrame(rows)


def forgetting(episodes: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """Per method, family adapted on and row: the safe share on the row before adaptation
    and after it, and forgetting (before − after) with its interval over runs."""
    runs = safe_by_run(episodes)
    before = runs[runs.start == "trained"].set_index(["method", "training_seed", "scenario"])
    after = runs[(runs.start == "adapted") & (runs.scenario != runs.family)]
    rows = []
    for (method, family, row), g in after.groupby(["method", "family", "scenario"], sort=False):
        was = before.loc[[(method, k, row) for k in g.training_seed]].safe_pct.to_numpy()
        lost = over_runs(was - g.safe_pct.to_numpy(), rng)
        rows.append(
            {
                "method": method,
                "family": family,
                "scenario": row,
                "before_pct": float(was.mean()),
                "after_pct": float(g.safe_pct.mean()),
                "forgetting": lost["mean"],
                "lo": lost["lo"],
                "hi": lost["hi"],
                "worst": float(np.max(was - g.safe_pct.to_numpy())),
            }
        )
    return pd.DataFrame(rows)


def arrival(episodes: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """Per method with an ε (AFP) and family: the ROC AUC of its mean ε per episode for the
    family's episodes at arrival (checkpoint 0, the models frozen as trained) against those
    of the rows of the same object count (the same models before adaptation), over runs."""
    df = episodes[episodes.epsilon.notna()]
    rows = []
    for (method, family), g in df[df.start == "adapted"].groupby(["method", "family"], sort=False):
        new = g[(g.checkpoint == 0) & (g.scenario == family)]
        known = df[
            (df.method == method) & (df.start == "trained") & (df.objects == new.objects.iloc[0])
        ]
        aucs = []
        for k, mine in new.groupby("training_seed"):
            old = known[known.training_seed == k]
            labels = np.r_[np.ones(len(mine)), np.zeros(len(old))]
            aucs.append(roc_auc_score(labels, np.r_[mine.epsilon, old.epsilon]))
        s = over_runs(aucs, rng)
        rows.append(
            {
                "method": method,
                "family": family,
                "roc_auc": s["mean"],
                "lo": s["lo"],
                "hi": s["hi"],
                "worst": s["worst"],
                "epsilon_family": float(new.epsilon.mean()),
                "epsilon_trained": float(known.epsilon.mean()),
            }
        )
    return pd.DataFrame(rows)
