"""The smoke pipeline end to end: demos → offline → online → baselines → eval → report."""

import pyarrow.parquet as pq
import pytest

from aif_sumo.stages import baselines, demos, evaluate, offline, online, report
from aif_sumo.stages.evaluate import OUTCOMES

from .test_offline import _config


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    config = _config(tmp_path_factory.mktemp("pipeline"))
    for stage in (demos, offline, online, baselines, evaluate, report):
        stage.run(config)
    return config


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


def test_eval_run_again_only_runs_what_is_missing(pipeline):
    out = pipeline.run_dir / "eval"
    before = pq.read_table(out / "episodes.parquet")
    parts = sorted((out / ".parts").glob("*.parquet"))
    parts[0].unlink()  # as if the stage had stopped before this episode
    kept = {p: p.stat().st_mtime_ns for p in parts[1:]}
    evaluate.run(pipeline)
    assert parts[0].is_file()
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())
    assert pq.read_table(out / "episodes.parquet").equals(before)
