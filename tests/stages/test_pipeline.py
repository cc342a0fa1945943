"""The smoke pipeline end to end: demos → offline → online → baselines → eval → report."""

import dataclasses
import hashlib
import json
import os
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from aif_sumo import methods
from aif_sumo.agents.base import LastDelivered
from aif_sumo.executor import Executor
from aif_sumo.rollout import OUTCOMES
from aif_sumo.stages import baselines, demos, evaluate, offline, online, report

from .test_report_html import images_beside


def test_the_report_names_every_method_and_scenario(pipeline):
    md = (pipeline.run_dir / "report.md").read_text()
    html = (pipeline.run_dir / "report.html").read_text()
    for method in pipeline.eval.methods:
        assert methods.get(method).label in md
    for scenario in pipeline.eval.scenarios:
        assert f"| {scenario} |" in md
    assert "<table>" in html and "base64" not in html
    # every image the run folder's own PNG, by relative path: it opens where it lies
    sources = images_beside(html, pipeline.run_dir)
    assert "figures/safe_share.png" in sources and "offline/fig2_single_left.png" in sources
    assert len(sources) == md.count("![")


def test_the_report_draws_afp_dynamics_and_the_auc_of_epsilon(pipeline):
    md = (pipeline.run_dir / "report.md").read_text()
    section = md.split("## AFP's learning dynamics")[1].split("\n## ")[0]
    assert (pipeline.run_dir / "figures" / "afp_dynamics.png").is_file()
    for family in pipeline.protocol.scenarios:
        assert f"| {family} | " in section
    assert "| single | " in section and "ROC AUC" in section


def test_the_report_leads_with_the_heatmap_and_the_significant_differences(pipeline):
    md = (pipeline.run_dir / "report.md").read_text()
    glance, full = md.split("## The full table")
    assert "](figures/safe_share.png)" in glance
    assert (pipeline.run_dir / "figures" / "safe_share.png").is_file()
    diff = pq.read_table(pipeline.run_dir / "eval" / "differences.parquet").to_pandas()
    significant = diff[diff.significant]
    table = [line for line in glance.splitlines() if line.startswith("| ")]
    if significant.empty:
        assert not table and "differs significantly from no other trained method" in glance
    else:  # a row per scenario with a difference, a column per method, a lag in bold

        def cells(line: str) -> list[str]:  # empty cells kept, wherever they are
            return [c.strip() for c in line.split("|")[1:-1]]

        columns = cells(table[0])[1:]
        rows = {cells(line)[0]: cells(line)[1:] for line in table[1:]}
        assert all(len(row) == len(columns) for row in rows.values())
        assert sorted(rows) == sorted(set(significant.scenario))
        for r in significant.itertuples():
            cell = rows[r.scenario][columns.index(methods.get(r.against).label)]
            assert cell == (
                f"{r.difference_pct:+.1f}" if r.lo > 0 else f"**{r.difference_pct:+.1f}**"
            )
        assert sum(c != "" for cells in rows.values() for c in cells) == len(significant)
    assert "| scenario | AFP (ours) |" in full  # the full table follows


def test_the_summary_is_derived_from_the_episode_rows(pipeline):
    out = pipeline.run_dir / "eval"
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    summary = pq.read_table(out / "summary.parquet").to_pandas()
    seeds = pq.read_table(out / "seeds.parquet").to_pandas()
    e, runs = pipeline.eval, pipeline.run.training_seeds
    per_method = {m: runs if methods.get(m).trained else 1 for m in e.methods}
    assert len(episodes) == sum(per_method.values()) * len(e.scenarios) * e.episodes
    assert len(summary) == len(e.methods) * len(e.scenarios)
    for r in summary.itertuples():
        rows = episodes[(episodes.method == r.method) & (episodes.scenario == r.scenario)]
        assert r.episodes == len(rows) and r.training_seeds == per_method[r.method]
        assert r.interval == ("seeds" if per_method[r.method] > 1 else "episodes")
        mine = seeds[(seeds.method == r.method) & (seeds.scenario == r.scenario)]
        for outcome in OUTCOMES:
            pct = 100 * (rows.outcome == outcome).mean()  # the runs have equal test sets
            assert getattr(r, f"{outcome}_pct") == pytest.approx(pct)
            assert getattr(r, f"{outcome}_pct") == pytest.approx(mine[f"{outcome}_pct"].mean())
            assert getattr(r, f"{outcome}_lo") <= pct <= getattr(r, f"{outcome}_hi")


def test_afp_is_compared_with_every_trained_method_over_their_runs(pipeline):
    out = pipeline.run_dir / "eval"
    diff = pq.read_table(out / "differences.parquet").to_pandas()
    summary = pq.read_table(out / "summary.parquet").to_pandas().set_index(["method", "scenario"])
    trained = [m for m in pipeline.eval.methods if methods.get(m).trained and m != "afp"]
    assert sorted(set(diff.against)) == sorted(trained)
    for r in diff.itertuples():
        expected = (
            summary.overtake_pct[("afp", r.scenario)]
            - summary.overtake_pct[(r.against, r.scenario)]
        )
        assert r.difference_pct == pytest.approx(expected)
        assert r.lo <= r.difference_pct <= r.hi and r.significant == (r.lo > 0 or r.hi < 0)


def test_every_method_meets_the_same_test_starts(pipeline):
    episodes = pq.read_table(pipeline.run_dir / "eval" / "episodes.parquet").to_pandas()
    runs = ["method", "training_seed", "scenario"]
    seeds = episodes.groupby(runs, dropna=False).seed.apply(tuple)
    assert seeds.groupby(level="scenario").nunique().eq(1).all()
    assert episodes.seed.mod(2).eq(1).all()  # test seeds only


EPISODE = evaluate._episode


def _counting(monkeypatch, stop_after=None):
    """Count eval's episodes; stop the stage like Ctrl-C after `stop_after` of them."""
    calls = []

    def counted(config, sim, method, k, agent, seed):
        if stop_after is not None and len(calls) == stop_after:
            raise KeyboardInterrupt
        calls.append((method, k, sim.scenario.name, seed))
        return EPISODE(config, sim, method, k, agent, seed)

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


def _rows(config) -> dict:
    """Every Parquet output of the run, by path under the run folder."""
    return {
        str(p.relative_to(config.run_dir)): pq.read_table(p)
        for p in sorted(config.run_dir.rglob("*.parquet"))
    }


EXECUTORS = [
    pytest.param(Executor(workers=2), id="2 workers"),
    pytest.param(Executor("ray"), id="ray", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("executor", EXECUTORS)
def test_the_same_seed_gives_the_same_rows_whatever_runs_the_tasks(
    pipeline, tmp_path, executor, request
):
    if executor.kind == "ray":
        ray = pytest.importorskip("ray", reason="the optional extra aif_sumo[ray] is not installed")
        request.addfinalizer(ray.shutdown)  # the local Ray the stages start ends with the test
    config = dataclasses.replace(
        pipeline, run=dataclasses.replace(pipeline.run, results_dir=str(tmp_path))
    )
    demos.run(config, executor)
    offline.run(config)  # one process: nothing to share out
    for stage in (online, baselines, evaluate):
        stage.run(config, executor)
    here, there = _rows(pipeline), _rows(config)
    assert sorted(there) == sorted(here) and len(here) >= 13
    for path, table in here.items():  # the fixture ran every task in its own process
        assert there[path].equals(table), path


class Hold(LastDelivered):
    """A method of the test's own: hold the start speed, keep the lane."""

    @classmethod
    def load(cls, path, config, n_objects):
        return cls()

    def decide(self):
        return self.seen[self.learner].speed_s, 0.0


@pytest.fixture
def hold():
    method = methods.register(methods.Method("hold", "Hold the lane", Hold))
    yield method
    methods.unregister("hold")


def test_a_method_is_one_registration_away_from_eval_and_the_report(pipeline, tmp_path, hold):
    with pytest.raises(ValueError):
        methods.register(hold)  # a name is registered once
    run = dataclasses.replace(pipeline.run, results_dir=str(tmp_path))
    config = dataclasses.replace(
        pipeline, run=run, eval=dataclasses.replace(pipeline.eval, methods=("afp", "hold"))
    )
    for stage in ("online", "offline", "demos", "baselines"):
        shutil.copytree(pipeline.run_dir / stage, config.run_dir / stage)
    evaluate.run(config)
    report.run(config)
    rows = pq.read_table(config.run_dir / "eval" / "episodes.parquet").to_pandas()
    mine = rows[rows.method == "hold"]
    assert len(mine) == len(config.eval.scenarios) * config.eval.episodes
    assert set(mine.outcome) <= set(OUTCOMES) and mine.actions.eq(mine.steps - 1).all()

    def afp(run_dir):
        table = pq.read_table(run_dir / "eval" / "episodes.parquet")
        return table.filter(pc.equal(table["method"], "afp")).replace_schema_metadata(None)

    assert afp(config.run_dir).equals(afp(pipeline.run_dir))  # a method beside it changes none
    md = (config.run_dir / "report.md").read_text()
    assert "| scenario | AFP (ours) | Hold the lane |" in md
    assert "### Hold the lane in " in md  # its replay


# The smoke pipeline's decisions, pinned: a change that should leave every agent's behaviour
# as it was (a refactor) must leave these as they are. Set PIN_SMOKE_ROWS=1 to write them
# anew after a change that is meant to change behaviour (say so in its commit).
PINNED = Path(__file__).parent.parent / "data" / "smoke_rows.json"
DECISIONS = {  # the file, the columns that say what happened (no float that CPUs round apart)
    "online/episodes.parquet": ["training_seed", "agent", "episode", "outcome", "steps", "actions"],
    "online/steps.parquet": [
        "training_seed",
        "agent",
        "episode",
        "step",
        "configuration",
        "action",
        "mode",
    ],
    "eval/episodes.parquet": ["method", "training_seed", "scenario", "seed", "outcome", "steps"],
    **{
        f"baselines/{m}/episodes.parquet": [
            "training_seed",
            "agent",
            "episode",
            "outcome",
            "steps",
            "actions",
        ]
        for m in ("qlearning", "irl", "self_learning")
    },
}


def _decisions(run_dir: Path) -> dict[str, str]:
    digests = {}
    for name, columns in DECISIONS.items():
        table = pq.read_table(run_dir / name, columns=columns)
        if "method" in columns:  # torch's training differs between CPUs: not pinned
            table = table.filter(pc.invert(pc.is_in(table["method"], pa.array(["dqn", "ppo"]))))
        key = columns[: columns.index("outcome" if "outcome" in columns else "configuration")]
        rows = table.sort_by([(c, "ascending") for c in key]).to_pylist()
        digests[name] = hashlib.sha256(json.dumps(rows).encode()).hexdigest()
    return digests


def test_the_smoke_pipelines_decisions_are_those_pinned(pipeline):
    digests = _decisions(pipeline.run_dir)
    if os.environ.get("PIN_SMOKE_ROWS"):
        PINNED.write_text(json.dumps(digests, indent=1) + "\n")
    assert digests == json.loads(PINNED.read_text())
