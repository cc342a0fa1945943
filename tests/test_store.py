import json
import os
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aif_sumo import store
from aif_sumo.errors import InputError

SCHEMA = pa.schema([("run", pa.int64()), ("episode", pa.int64()), ("step", pa.int64())])
KEY = ["run", "episode"]
META = {"stage": "test"}


def _episode(run: int, episode: int, steps: int = 3) -> list[dict]:
    return [{"run": run, "episode": episode, "step": k} for k in range(steps)]


def _gathered(tmp_path, order=None) -> list[tuple]:
    path = tmp_path / "out" / "gathered.parquet"
    store.gather(tmp_path, "*", path, SCHEMA, META, KEY, order)
    return [tuple(r.values()) for r in pq.read_table(path).to_pylist()]


def test_a_journal_cut_short_reads_back_every_complete_episode(tmp_path):
    with store.Journal(tmp_path, "task", SCHEMA) as journal:
        for episode in range(5):
            journal.append(_episode(0, episode))
    (segment,) = tmp_path.glob("*.arrows")
    # a kill in the middle of the last episode's write: the 8-byte end-of-stream marker is
    # gone, and 3 bytes of the batch before it
    os.truncate(segment, segment.stat().st_size - 8 - 3)
    assert store.read_journal(tmp_path, SCHEMA).num_rows == 4 * 3
    assert store.journaled(tmp_path, KEY) == {(0, e) for e in range(4)}
    assert _gathered(tmp_path) == [(0, e, k) for e in range(4) for k in range(3)]


def test_a_task_run_twice_gathers_each_episode_once_the_last_written(tmp_path):
    with store.Journal(tmp_path, "a", SCHEMA) as journal:  # killed in episode 4 …
        for episode in range(4):
            journal.append(_episode(0, episode, steps=2))
    with store.Journal(tmp_path, "a", SCHEMA) as journal:  # … resumed from episode 2
        for episode in range(2, 6):
            journal.append(_episode(0, episode, steps=3))
    with store.Journal(tmp_path, "b", SCHEMA) as journal:  # another task, its episodes between
        journal.append(_episode(0, 10, steps=1))
        journal.append(_episode(1, 0, steps=1))
    assert sorted(p.name for p in tmp_path.glob("*.arrows")) == [
        "a.0.arrows",
        "a.1.arrows",
        "b.0.arrows",
    ]
    steps = {0: 2, 1: 2, 2: 3, 3: 3, 4: 3, 5: 3, 10: 1}  # episodes 2 and 3: the rerun's rows
    expected = [(0, e, k) for e in sorted(steps) for k in range(steps[e])] + [(1, 0, 0)]
    assert _gathered(tmp_path) == expected  # sorted by key
    order = [(1, 0), (0, 5), (0, 2), (0, 1)]  # (0, 2) before (0, 5) in its segment
    assert _gathered(tmp_path, order) == [
        (1, 0, 0),
        (0, 5, 0),
        (0, 5, 1),
        (0, 5, 2),
        (0, 2, 0),
        (0, 2, 1),
        (0, 2, 2),
        (0, 1, 0),
        (0, 1, 1),
    ]


def test_gather_writes_a_row_group_at_a_time(tmp_path, monkeypatch):
    monkeypatch.setattr(store, "GATHER_ROWS", 7)
    with store.Journal(tmp_path, "task", SCHEMA) as journal:
        for episode in range(10):
            journal.append(_episode(0, episode))
    path = tmp_path / "gathered.parquet"
    store.gather(tmp_path, "*", path, SCHEMA, META, KEY)
    assert pq.ParquetFile(path).metadata.num_row_groups == 4  # 3 episodes (9 rows) each, then 1
    assert pq.read_table(path).num_rows == 30
    assert store.read_meta(path)["stage"] == "test"
    monkeypatch.setattr(store, "GATHER_ROWS", 1000)
    monkeypatch.setattr(store, "GATHER_EPISODES", 4)  # packed 4 episodes at a time: one group
    store.gather(tmp_path, "*", path, SCHEMA, META, KEY)
    assert pq.ParquetFile(path).metadata.num_row_groups == 1
    assert [r["episode"] for r in pq.read_table(path).to_pylist()[::3]] == list(range(10))


def test_a_task_with_nothing_to_write_leaves_no_segment(tmp_path):
    with store.Journal(tmp_path, "task", SCHEMA):
        pass
    assert not list(tmp_path.iterdir())
    assert store.read_journal(tmp_path, SCHEMA).num_rows == 0


# --- model files ----------------------------------------------------------------------------


def _model() -> dict:
    """Every kind of value a model holds: arrays at the top, in a list and in nested dicts
    (empty, integer, float with a NaN), numbers, strings and lists of names."""
    rng = np.random.default_rng(0)
    return {
        "n_objects": 2,
        "dt_s": 0.1,
        "scenario": "single_left",
        "R_m2": [0.001, 0.002],
        "params": {"alpha": 0.1, "epsilon_min": 0.05, "names": ["E", "O1"], "none": None},
        "q": np.concatenate([rng.normal(size=(4, 8)), np.full((1, 8), np.nan)]),
        "states": np.arange(12, dtype=np.int64).reshape(4, 3),
        "weights": [rng.normal(size=(3, 2)), rng.normal(size=2)],
        "vocabularies": {
            "expert": {
                "agent": "expert",
                "count": np.array([3, 1]),
                "cov": rng.normal(size=(2, 4, 4)),
            }
        },
        "empty": np.zeros((0, 3)),
    }


def _same(a, b) -> bool:
    """Equal to the bit, arrays with their dtype and shape, containers of the same kind."""
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    return type(a) is type(b) and a == b


def _read(path, version=3):
    return store.read_model(path, "test_model", version, stage="offline")


def test_a_model_round_trips_exactly(tmp_path):
    path = tmp_path / "m.npz"
    store.write_model(path, "test_model", 3, _model())
    assert _same(_read(path), _model())
    # a plain npz: numpy reads it without pickle, the schema and version among its entries
    with np.load(path, allow_pickle=False) as npz:
        assert npz["schema"] == "test_model" and npz["schema_version"] == 3
        assert {"meta", "q", "weights/0", "vocabularies/expert/cov"} <= set(npz.files)


def test_the_same_model_is_the_same_bytes_at_another_time(tmp_path, monkeypatch):
    store.write_model(tmp_path / "a.npz", "test_model", 3, _model())
    now = time.time()
    monkeypatch.setattr(time, "time", lambda: now + 86_400)  # what a zip entry is dated by
    store.write_model(tmp_path / "b.npz", "test_model", 3, _model())
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def _old_json(path):  # a model of the format before, JSON
    path.write_text(json.dumps({"schema": "test_model", "schema_version": 3, "q": [[0.5]]}))


def _truncated(path):
    store.write_model(path, "test_model", 3, _model())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _end_cut(path):
    store.write_model(path, "test_model", 3, _model())
    path.write_bytes(path.read_bytes()[:-20])


def _damaged(path):  # a byte of the compressed arrays changed: the CRC check fails
    store.write_model(path, "test_model", 3, _model())
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF
    path.write_bytes(bytes(data))


def _pickled(path):  # an npz whose entry is a pickle: refused, never unpickled
    np.savez_compressed(
        path, schema="test_model", schema_version=3, meta="{}", q=np.array([{"a": 1}], dtype=object)
    )


def _npy(path):
    with open(path, "wb") as f:
        np.save(f, np.zeros(3))


def _other_schema(path):
    store.write_model(path, "other_model", 3, _model())


def _foreign_npz(path):
    with open(path, "wb") as f:
        np.savez_compressed(f, q=np.zeros(3))


def _other_version(path):
    store.write_model(path, "test_model", 2, _model())


NOT_NPZ = "{path}: not an aif_sumo test_model file (not an npz)"
FOREIGN = "{path}: not an aif_sumo test_model file"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (None, "{path}: model file not found; run `aif-sumo offline` first"),
        (_old_json, NOT_NPZ),
        (_truncated, NOT_NPZ),
        (_end_cut, NOT_NPZ),
        (_damaged, NOT_NPZ),
        (_pickled, NOT_NPZ),
        (_npy, NOT_NPZ),
        (_other_schema, FOREIGN),
        (_foreign_npz, FOREIGN),
        (
            _other_version,
            "{path}: test_model schema version 2, expected 3; rerun `aif-sumo offline`",
        ),
    ],
)
def test_a_model_file_that_cannot_be_read_is_one_line_naming_it(tmp_path, make, message):
    path = tmp_path / "model.npz"
    if make is not None:
        make(path)
    with pytest.raises(InputError) as raised:
        _read(path)
    assert str(raised.value) == message.format(path=path)
