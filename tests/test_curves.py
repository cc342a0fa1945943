"""Learning curves on synthetic training logs with known answers."""

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aif_sumo import curves


def _log(outcomes_by_seed, method=None, agent="single", numbers=None):
    """A training log: per training seed its outcomes in training order, numbered by
    `numbers(i)` in the protocol (interleaved with another agent's episodes by default)."""
    numbers = numbers or (lambda i: 2 * i + (agent == "multi"))
    rows = [
        {
            "training_seed": k,
            "scenario": "single_both",
            "agent": agent,
            "episode": numbers(i),
            "outcome": outcome,
        }
        for k, outcomes in enumerate(outcomes_by_seed)
        for i, outcome in enumerate(outcomes)
    ]
    df = pd.DataFrame(rows)
    return df if method is None else df.assign(method=method)


def _step(n=500, switch=250):
    return ["timeout"] * switch + ["overtake"] * (n - switch)


def _first_reach(success, level, window):
    """The first episode count at which the mean of the last `window` episodes is ≥ level,
    by brute force."""
    for n in range(window, len(success) + 1):
        if sum(success[n - window : n]) / window >= level:
            return n
    return None


def test_blocks_of_a_step_are_zero_then_one():
    df = _log([_step(), _step()])  # no method column: AFP's log
    curve = curves.success_curve(df, np.random.default_rng(0), block=250)
    assert list(curve.columns) == [
        "method",
        "agent",
        "block",
        "episodes_end",
        "success_mean",
        "success_lo",
        "success_hi",
        "seeds",
    ]
    assert list(curve.method) == ["afp", "afp"] and list(curve.agent) == ["single", "single"]
    assert list(curve.block) == [0, 1] and list(curve.episodes_end) == [250, 500]
    assert list(curve.success_mean) == [0.0, 1.0]
    assert list(curve.success_lo) == [0.0, 1.0] and list(curve.success_hi) == [0.0, 1.0]
    assert list(curve.seeds) == [2, 2]


def test_blocks_count_the_agents_own_episodes_and_seeds_give_an_interval():
    # a multi agent interleaved with the single one: its protocol numbers are odd, up to 999
    rng = np.random.default_rng(1)
    a = ["overtake"] * 100 + ["collision"] * 150 + ["overtake"] * 250  # 0.4 then 1
    b = ["overtake"] * 200 + ["collision"] * 50 + ["overtake"] * 250  # 0.8 then 1
    df = pd.concat([_log([a, b], "tabular", "multi"), _log([_step()], "tabular", "single")])
    curve = curves.success_curve(df.sample(frac=1, random_state=0), rng, block=250)
    multi = curve[curve.agent == "multi"]
    assert list(multi.episodes_end) == [250, 500]
    assert multi.success_mean.tolist() == pytest.approx([0.6, 1.0])
    lo, hi = multi.success_lo.iloc[0], multi.success_hi.iloc[0]
    assert 0.4 <= lo < 0.6 < hi <= 0.8
    single = curve[curve.agent == "single"]  # one seed: lo = hi = the value
    assert single.seeds.tolist() == [1, 1]
    assert (single.success_lo == single.success_mean).all()
    assert (single.success_hi == single.success_mean).all()


def test_a_last_short_block_ends_at_the_last_episode():
    curve = curves.success_curve(_log([_step(600), _step(600)]), np.random.default_rng(0), 250)
    assert list(curve.episodes_end) == [250, 500, 600]
    assert curve.success_mean.tolist() == [0.0, 1.0, 1.0]


def test_episodes_to_a_level():
    df = _log([_step(), _step(600, 300)], "irl")
    result = curves.episodes_to(df, level=0.9, window=250)
    assert list(result.columns) == ["method", "agent", "training_seed", "episodes"]
    expected = [
        _first_reach([o == "overtake" for o in s], 0.9, 250) for s in (_step(), _step(600, 300))
    ]
    # 225 overtakes among the last 250: 250 + 225 and 300 + 225 episodes
    assert result.episodes.tolist() == expected == [475, 525]
    assert str(result.episodes.dtype) == "Int64"


def test_a_run_that_never_reaches_the_level_is_null():
    never = ["overtake", "overtake", "timeout", "near_miss", "overtake"] * 100  # 60%
    short = ["overtake"] * 100  # fewer episodes than the window
    df = pd.concat([_log([never]), _log([short], agent="multi")])
    result = curves.episodes_to(df, level=0.9, window=250)
    assert result.episodes.isna().all() and len(result) == 2


def test_training_logs_reads_afp_and_each_baseline(tmp_path):
    online, tab = _log([_step()]), _log([_step()], "tabular")
    (tmp_path / "online").mkdir()
    pq.write_table(
        pa.Table.from_pandas(online.assign(actions=3)), tmp_path / "online" / "episodes.parquet"
    )
    (tmp_path / "baselines" / "tabular").mkdir(parents=True)
    pq.write_table(pa.Table.from_pandas(tab), tmp_path / "baselines/tabular/episodes.parquet")
    df = curves.training_logs(tmp_path, ["tabular", "irl"])  # irl has no log: skipped
    assert list(df.columns) == curves.COLUMNS
    assert df.groupby("method").size().to_dict() == {"afp": 500, "tabular": 500}
    assert curves.training_logs(tmp_path / "nothing", ["tabular"]).empty


def test_learning_curves_writes_a_png(tmp_path):
    from aif_sumo import figures

    df = pd.concat(
        [
            _log([_step(), _step(500, 200)], "afp"),
            _log([_step(), _step()], "afp", "multi"),
            _log([_step(500, 100), _step()], "tabular"),
        ]
    )
    curve = curves.success_curve(df, np.random.default_rng(0), block=100)
    path = tmp_path / "fig" / "learning_curves.png"
    figures.learning_curves(curve, {"afp": "AFP", "tabular": "Q-learning"}, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
