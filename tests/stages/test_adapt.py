"""The adapt stage: trained learners learn on, on a held-out family, from the trained
models' exact state (checkpoint 0 plays their rows), beside learners from scratch; it never
writes into the run it continues from, resumes after Ctrl-C with the same rows, and says
clearly what it cannot adapt."""

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aif_sumo import training
from aif_sumo.cli import main
from aif_sumo.config import load_config
from aif_sumo.errors import InputError
from aif_sumo.stages import adapt, baselines, demos, evaluate, offline, online

from ..conftest import HELD_OUT, SCENARIOS
from .test_continue import _digests
from .test_faults import _interrupt_after

SOURCE = """
[run]
name = "source"
seed = 7
training_seeds = 2
results_dir = "{results}"
scenarios_dir = "{scenarios}"

[demos]
scenarios = ["single_left"]
per_scenario = 5

[protocol]
scenarios = ["single_left"]
start_positions = 3
attempts = 2

[baselines]
methods = ["qlearning"]

[eval]
methods = ["afp", "qlearning"]
scenarios = ["single_left"]
episodes = 3
"""

ADAPT = """
[run]
name = "{name}"
seed = 7
training_seeds = 2
results_dir = "{results}"
scenarios_dir = "{held_out}"
continue_from = "{source}"

[adapt]
families = {families}
methods = {methods}
checkpoints = {checkpoints}
episodes = 2
forgetting_episodes = 2
"""

# the source's models, as they are, on the family: what checkpoint 0 must play
PLAYED = """
[run]
name = "played"
seed = 7
training_seeds = 2
results_dir = "{results}"
scenarios_dir = "{held_out}"
models_of = "{source}"

[eval]
methods = ["afp", "qlearning"]
scenarios = ["cut_out_right"]
episodes = 2
"""


def _write(path, text, **values):
    path.write_text(text.format(scenarios=SCENARIOS, held_out=HELD_OUT, **values))
    return load_config(path)


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    results = tmp_path_factory.mktemp("adapt")
    config = _write(results / "source.toml", SOURCE, results=results)
    for stage in (demos, offline, online, baselines, evaluate):
        stage.run(config)
    return results, config


def _adapt_config(
    results,
    source,
    name="adapt",
    families='["cut_out_right"]',
    methods='["afp", "qlearning"]',
    checkpoints="[0, 2, 5]",
):
    return _write(
        results / f"{name}.toml",
        ADAPT,
        results=results,
        source=source.path,
        name=name,
        families=families,
        methods=methods,
        checkpoints=checkpoints,
    )


@pytest.fixture(scope="module")
def adapted(source):
    results, trained = source
    before = _digests(trained.run_dir)
    config = _adapt_config(results, trained)
    assert main(["adapt", "--config", config.path, "--workers", "1"]) == 0
    return config, before


def test_checkpoint_0_plays_the_trained_models_rows(source, adapted):
    results, trained = source
    config, _ = adapted
    rows = pq.read_table(config.run_dir / "adapt" / "episodes.parquet").to_pandas()
    key = ["method", "training_seed", "scenario", "seed"]
    # before adaptation, on the rows they were tested on: eval's own rows
    tested = pq.read_table(trained.run_dir / "eval" / "episodes.parquet").to_pandas()
    before = rows[rows.start == "trained"].merge(tested, on=key, suffixes=("", "_eval"))
    assert len(before) == 2 * 2 * 2  # methods × runs × forgetting_episodes
    assert (before.outcome == before.outcome_eval).all()
    assert (before.steps == before.steps_eval).all()
    # on arrival, the learner's frozen copy is the trained model: eval's rows on the family
    played = _write(results / "played.toml", PLAYED, results=results, source=trained.path)
    evaluate.run(played)
    on_family = pq.read_table(played.run_dir / "eval" / "episodes.parquet").to_pandas()
    arrival = rows[(rows.start == "adapted") & (rows.checkpoint == 0)]
    arrival = arrival.merge(on_family, on=key, suffixes=("", "_eval"))
    assert len(arrival) == 2 * 2 * 2
    assert (arrival.outcome == arrival.outcome_eval).all()
    assert (arrival.steps == arrival.steps_eval).all()


def test_every_adaptation_trains_its_budget_and_is_tested_at_every_checkpoint(adapted):
    config, _ = adapted
    out = config.run_dir / "adapt"
    trained = pq.read_table(out / "training.parquet").to_pandas()
    # per method, start and run: the budget's episodes, on the family's training seeds
    assert (trained.groupby(["method", "start", "training_seed"]).size() == 5).all()
    assert set(trained.start) == {"adapted", "scratch"}
    assert (trained.seed % 4 == 0).all()  # the training split's seeds
    curves = pq.read_table(out / "curves.parquet").to_pandas()
    assert sorted(set(curves.checkpoint)) == [0, 2, 5]
    assert (curves.runs == 2).all()
    transfer = pq.read_table(out / "transfer.parquet").to_pandas()
    assert set(transfer.method) == {"afp", "qlearning"}
    forgetting = pq.read_table(out / "forgetting.parquet").to_pandas()
    assert set(forgetting.scenario) == {"single_left"}
    # AFP's ε on arrival: every AFP episode carries it, no other method's does
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    assert episodes[episodes.method == "afp"].epsilon.notna().all()
    assert episodes[episodes.method == "qlearning"].epsilon.isna().all()
    arrival = pq.read_table(out / "arrival.parquet").to_pandas()
    assert list(arrival.method) == ["afp"] and 0 <= arrival.roc_auc.iloc[0] <= 1
    assert (out / "curves.png").is_file() and (out / "epsilon.png").is_file()
    assert main(["report", "--config", config.path]) == 0
    report = (config.run_dir / "report.md").read_text()
    assert "## Forgetting" in report and "ROC AUC" in report


def test_it_never_writes_into_the_run_it_continues_from(source, adapted):
    _, trained = source
    _, before = adapted
    after = _digests(trained.run_dir)
    # the eval of the source's models on the family wrote a run of its own
    assert {p: d for p, d in after.items() if p in before} == before


def test_stopped_halfway_it_resumes_with_the_rows_of_an_unstopped_run(source, adapted, monkeypatch):
    results, trained = source
    whole, _ = adapted
    # AFP alone: its tasks are those of the whole run, which share nothing with Q-learning's
    config = _adapt_config(results, trained, name="resumed", methods='["afp"]')
    with monkeypatch.context() as m:
        _interrupt_after(m, training, "run_episode", 4)
        assert main(["adapt", "--config", config.path, "--workers", "1"]) == 130
    assert main(["adapt", "--config", config.path, "--workers", "1"]) == 0
    for name in ("episodes.parquet", "training.parquet"):
        resumed = pq.read_table(config.run_dir / "adapt" / name).to_pandas()
        unstopped = pq.read_table(whole.run_dir / "adapt" / name).to_pandas()
        unstopped = unstopped[unstopped.method == "afp"].reset_index(drop=True)
        pd.testing.assert_frame_equal(resumed, unstopped, obj=name)


def test_what_cannot_adapt_is_a_one_line_error(source, tmp_path):
    results, trained = source
    no_source = tmp_path / "a.toml"
    no_source.write_text('[adapt]\nfamilies = ["cut_out_right"]\n')
    with pytest.raises(InputError, match="continue_from is not"):
        adapt.run(load_config(no_source))
    with pytest.raises(InputError, match="'irl', which does not learn on in the training"):
        adapt.run(_adapt_config(results, trained, "irl", methods='["irl"]'))
    with pytest.raises(InputError, match="no scenario 'nowhere'"):
        adapt.run(_adapt_config(results, trained, "nowhere", '["nowhere"]'))
    with pytest.raises(InputError, match="tests no row with that many"):
        adapt.run(_adapt_config(results, trained, "two", '["fast_multi_right"]'))
    with pytest.raises(InputError, match=r"checkpoints = \[5, 10\]: expected episode counts"):
        _adapt_config(results, trained, "late", checkpoints="[5, 10]")
    with pytest.raises(InputError, match="families is unset"):
        adapt.run(trained)


def test_the_summary_says_when_a_forward_transfer_is_undefined():
    row = dict(
        method="afp", family="sensing_left", final_pct=99.2, budget=250, scratch_final_pct=98.0
    )
    table = pa.Table.from_pylist(
        [{**row, "forward_transfer": None}, {**row, "forward_transfer": 1.5}]
    )
    lines = adapt.AdaptSummary(table, "out").lines()
    assert lines[0].endswith("forward transfer undefined")
    assert lines[1].endswith("forward transfer +1.50")
