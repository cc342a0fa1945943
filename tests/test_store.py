import os

import pyarrow as pa
import pyarrow.parquet as pq

from aif_sumo import store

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
    assert sorted(p.name for p in tmp_path.glob("*.arrows")) == ["a.0.arrows", "a.1.arrows",
                                                                 "b.0.arrows"]  # fmt: skip
    steps = {0: 2, 1: 2, 2: 3, 3: 3, 4: 3, 5: 3, 10: 1}  # episodes 2 and 3: the rerun's rows
    expected = [(0, e, k) for e in sorted(steps) for k in range(steps[e])] + [(1, 0, 0)]
    assert _gathered(tmp_path) == expected  # sorted by key
    order = [(1, 0), (0, 5), (0, 2), (0, 1)]  # (0, 2) before (0, 5) in its segment
    assert _gathered(tmp_path, order) == [(1, 0, 0), (0, 5, 0), (0, 5, 1), (0, 5, 2),
                                          (0, 2, 0), (0, 2, 1), (0, 2, 2),
                                          (0, 1, 0), (0, 1, 1)]  # fmt: skip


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
    monkeypatch.setattr(store, "GATHER_EPISODES", 4)  # and at most 4 episodes a group
    store.gather(tmp_path, "*", path, SCHEMA, META, KEY)
    assert pq.ParquetFile(path).metadata.num_row_groups == 3  # 4, 4, 2 episodes


def test_a_task_with_nothing_to_write_leaves_no_segment(tmp_path):
    with store.Journal(tmp_path, "task", SCHEMA):
        pass
    assert not list(tmp_path.iterdir())
    assert store.read_journal(tmp_path, SCHEMA).num_rows == 0
