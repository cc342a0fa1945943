"""The smoke pipeline end to end: demos → offline → online → baselines → eval → report."""

import dataclasses

import pyarrow.parquet as pq
import pytest

from aif_sumo.executor import Executor
from aif_sumo.stages import evaluate, report
from aif_sumo.stages.evaluate import OUTCOMES


def test_the_report_names_every_method_and_scenario(pipeline):
    md = (pipeline.run_dir / "report.md").read_text()
    html = (pipeline.run_dir / "report.html").read_text()
    for method in pipeline.eval.methods:
        assert report.NAMES[method] in md
    for scenario in pipeline.eval.scenarios:
        assert f"| {scenario} |" in md
    assert "data:image/png;base64," in html and "<table>" in html
    assert 'src="offline/' not in html  # images are inlined, the page stands alone


def test_the_summary_is_derived_from_the_episode_rows(pipeline):
    out = pipeline.run_dir / "eval"
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    summary = pq.read_table(out / "summary.parquet").to_pandas()
    e = pipeline.eval
    assert len(episodes) == len(e.methods) * len(e.scenarios) * e.episodes
    assert len(summary) == len(e.methods) * len(e.scenarios)
    for r in summary.itertuples():
        rows = episodes[(episodes.method == r.method) & (episodes.scenario == r.scenario)]
        assert r.episodes == len(rows)
        for outcome in OUTCOMES:
            pct = 100 * (rows.outcome == outcome).mean()
            assert getattr(r, f"{outcome}_pct") == pytest.approx(pct)
            assert getattr(r, f"{outcome}_lo") <= pct <= getattr(r, f"{outcome}_hi")


def test_every_method_meets_the_same_test_starts(pipeline):
    episodes = pq.read_table(pipeline.run_dir / "eval" / "episodes.parquet").to_pandas()
    seeds = episodes.groupby(["method", "scenario"]).seed.apply(tuple)
    assert seeds.groupby(level="scenario").nunique().eq(1).all()
    assert episodes.seed.mod(2).eq(1).all()  # test seeds only


EPISODE = evaluate._episode


def _counting(monkeypatch, stop_after=None):
    """Count eval's episodes; stop the stage like Ctrl-C after `stop_after` of them."""
    calls = []

    def counted(config, sim, method, agent, seed):
        if stop_after is not None and len(calls) == stop_after:
            raise KeyboardInterrupt
        calls.append((method, sim.scenario.name, seed))
        return EPISODE(config, sim, method, agent, seed)

    monkeypatch.setattr(evaluate, "_episode", counted)
    return calls


def test_an_interrupted_eval_run_again_finishes_only_what_is_missing(pipeline, monkeypatch):
    out = pipeline.run_dir / "eval"
    before = pq.read_table(out / "episodes.parquet")
    (out / "summary.parquet").unlink()
    (out / "episodes.parquet").unlink()
    first = _counting(monkeypatch, stop_after=7)
    with pytest.raises(KeyboardInterrupt):
        evaluate.run(pipeline)
    assert len(first) == 7 and not (out / "episodes.parquet").exists()
    second = _counting(monkeypatch)
    evaluate.run(pipeline)
    assert len(second) == before.num_rows - 7 and not set(first) & set(second)
    after = pq.read_table(out / "episodes.parquet")
    assert after.equals(before)  # every episode exactly once, the same rows
    assert not list(out.glob(".parts-*"))


def test_eval_gives_the_same_rows_with_two_workers(pipeline, tmp_path):
    config = dataclasses.replace(pipeline, eval=dataclasses.replace(pipeline.eval, episodes=2,
                                 methods=("afp", "qlearning", "sumo")))  # fmt: skip
    out = config.run_dir / "eval"
    evaluate.run(config)
    one = pq.read_table(out / "episodes.parquet")
    (out / "summary.parquet").unlink()
    evaluate.run(config, Executor(workers=2))
    two = pq.read_table(out / "episodes.parquet")
    assert one.num_rows == 3 * 2 * len(config.eval.scenarios)
    assert two.equals(one)


@pytest.mark.slow
def test_eval_gives_the_same_rows_on_ray(pipeline):
    pytest.importorskip("ray", reason="the optional extra aif_sumo[ray] is not installed")
    config = dataclasses.replace(pipeline, eval=dataclasses.replace(pipeline.eval, episodes=2,
                                 methods=("afp", "sumo")))  # fmt: skip
    out = config.run_dir / "eval"
    evaluate.run(config)
    here = pq.read_table(out / "episodes.parquet")
    (out / "summary.parquet").unlink()
    evaluate.run(config, Executor("ray"))
    assert pq.read_table(out / "episodes.parquet").equals(here)
