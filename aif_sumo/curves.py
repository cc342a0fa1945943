"""Learning curves from the training logs: success per block of training episodes, over
training seeds with a bootstrap interval, and how many episodes each run needs to reach a
success level.

The logs are `results/<run>/online/episodes.parquet` (AFP) and
`results/<run>/baselines/<method>/episodes.parquet`, one row per training episode. An agent's
episodes are counted in its own run (method, agent, training seed), in training order: the
`episode` column numbers the whole protocol, shared by the single and multi agents.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from aif_sumo import store
from aif_sumo.stats import bootstrap_mean

COLUMNS = ["method", "training_seed", "scenario", "agent", "episode", "outcome"]
RUN = ["method", "agent", "training_seed"]
SUCCESS = "overtake"


def training_logs(run_dir: Path | str, methods) -> pd.DataFrame:
    """Every training log of the run folder `run_dir` (`results/<run>`) as one DataFrame
    with `COLUMNS`: the online stage's (method "afp") and `baselines/<method>/episodes.parquet`
    for each baseline in `methods`. Missing files are skipped."""
    run_dir = Path(run_dir)
    sources = [("afp", run_dir / "online" / "episodes.parquet", "online")]
    sources += [
        (m, run_dir / "baselines" / m / "episodes.parquet", "baselines")
        for m in dict.fromkeys(methods)
        if m != "afp"
    ]
    frames = []
    for method, path, stage in sources:
        if not path.is_file():
            continue
        wanted = [c for c in COLUMNS if c != "method"]
        df = store.read_table(path, wanted, stage).to_pandas()
        frames.append(df[wanted].assign(method=method)[COLUMNS])
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in COLUMNS})
    return pd.concat(frames, ignore_index=True)


def _runs(df: pd.DataFrame):
    """(method, agent, training_seed), that run's successes (bool array) in training order."""
    df = _with_method(df)
    for key, run in df.groupby(RUN, sort=False):
        yield key, (run.sort_values("episode", kind="stable").outcome == SUCCESS).to_numpy()


def _with_method(df: pd.DataFrame) -> pd.DataFrame:
    return df if "method" in df.columns else df.assign(method="afp")


def success_curve(df: pd.DataFrame, rng: np.random.Generator, block: int = 250) -> pd.DataFrame:
    """Success per block of training episodes: each run's (method, agent, training seed)
    episodes in training order cut into consecutive blocks of `block` of its own episodes
    (the last one may be shorter), success the share of overtakes in a block; then per
    (method, agent, block) the mean over training seeds with a 95% bootstrap interval over
    them (lo = hi = the value with one seed).

    Columns: method, agent, block (0-based), episodes_end (how many of the agent's own
    episodes the block ends at; the most over the seeds), success_mean, success_lo,
    success_hi, seeds (how many training seeds have that block)."""
    if block < 1:
        raise ValueError("a block needs at least one episode")
    rows = []
    for (method, agent, seed), success in _runs(df):
        for b, start in enumerate(range(0, len(success), block)):
            chunk = success[start : start + block]
            rows.append((method, agent, seed, b, start + len(chunk), float(chunk.mean())))
    columns = [
        "method",
        "agent",
        "block",
        "episodes_end",
        "success_mean",
        "success_lo",
        "success_hi",
        "seeds",
    ]
    if not rows:
        return pd.DataFrame(columns=columns)
    per_seed = pd.DataFrame(rows, columns=[*RUN, "block", "episodes_end", "success"])
    out = []
    for (method, agent, b), group in per_seed.groupby(["method", "agent", "block"], sort=False):
        values = group.success.to_numpy(dtype=float)
        mean = float(values.mean())
        lo, hi = bootstrap_mean(values, rng) if len(values) >= 2 else (mean, mean)
        out.append(
            (method, agent, int(b), int(group.episodes_end.max()), mean, lo, hi, len(values))
        )
    result = pd.DataFrame(out, columns=columns)
    first = {m: i for i, m in enumerate(dict.fromkeys(result.method))}  # methods as they come
    rank = result.method.map(first).rename("rank")
    result = result.assign(rank=rank).sort_values(["rank", "agent", "block"], kind="stable")
    return result.drop(columns="rank").reset_index(drop=True)


def episodes_to(df: pd.DataFrame, level: float = 0.9, window: int = 250) -> pd.DataFrame:
    """Per run (method, agent, training seed): how many of the agent's own training
    episodes it takes until the success over the last `window` episodes (a full window)
    first reaches `level`; null (pandas NA) if it never does.

    Columns: method, agent, training_seed, episodes (Int64, nullable)."""
    if window < 1:
        raise ValueError("a window needs at least one episode")
    rows = []
    for (method, agent, seed), success in _runs(df):
        reached = pd.NA
        if len(success) >= window:
            counts = np.cumsum(np.concatenate([[0], success.astype(np.int64)]))
            share = (counts[window:] - counts[:-window]) / window  # ends at episode window + i
            hits = np.flatnonzero(share >= level - 1e-12)
            if hits.size:
                reached = int(hits[0]) + window
        rows.append((method, agent, seed, reached))
    result = pd.DataFrame(rows, columns=[*RUN, "episodes"])
    result["episodes"] = result.episodes.astype("Int64")
    return result
