"""Parquet files written atomically, with the run's provenance in their metadata; and the
journals a stage's tasks append their finished episodes to until the stage gathers them."""

from __future__ import annotations

import fnmatch
import functools
import itertools
import json
import os
import shutil
import tempfile
import zipfile
import zlib
from collections import Counter
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from aif_sumo.errors import InputError

# a row group of a gathered file, what `gather` holds at a time: about this many rows, its
# episodes' batches packed into one table every this many (a batch of one eval row weighs
# kilobytes, whatever its size in rows)
GATHER_ROWS, GATHER_EPISODES = 65_536, 500
# zstd's level 9 costs no measurable time over its default 1 and takes 2% off; a float
# column's bytes split by significance compress by a further 10-15% (its values do not
# repeat, so dictionary encoding, the default, is for the others)
ZSTD_LEVEL = 9
_PACKAGES = ("aif_sumo", "eclipse-sumo", "libsumo", "numpy", "pyarrow")


@functools.cache
def versions() -> dict[str, str]:
    """The versions that made a file (looked up once per process: 2.5 ms a time)."""
    return {p: metadata.version(p) for p in _PACKAGES}


def check_writable(folder: Path) -> None:
    """Fail before any work starts if results cannot be written under `folder`: a folder is
    made and removed in its deepest existing ancestor (nothing outlives the check)."""
    p = Path(folder).absolute()
    while not p.exists():
        p = p.parent
    if not p.is_dir():
        raise InputError(f"{folder}: cannot write results there ({p} is not a folder)")
    try:  # os.access is not enough: it says /proc is writable for root, but mkdir fails
        os.rmdir(tempfile.mkdtemp(prefix=".aif-sumo-check-", dir=p))
    except OSError as e:
        reason = f"cannot make a folder in {p}: {e.strerror or type(e).__name__}"
        raise InputError(f"{folder}: cannot write results there ({reason})") from None


def work_folder(out: Path, fingerprint: str) -> Path:
    """`out/.parts-<fingerprint>`: a stage's finished work for these inputs, kept across
    interruptions; the work folders of other inputs are stale and go."""
    folder = out / f".parts-{fingerprint}"
    for stale in out.glob(".parts-*"):
        if stale != folder:
            shutil.rmtree(stale)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def atomic_path(path: Path):
    """A temporary name beside `path`; `commit` renames it into place (after fsync)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    return Path(tmp)


def commit(tmp: Path, path: Path) -> None:
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_text(path: Path, text: str) -> None:
    """Write `text` to `path` atomically."""
    write_bytes(path, text.encode())


def write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` atomically."""
    tmp = atomic_path(path)
    try:
        tmp.write_bytes(data)
        commit(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_model(path: Path | str, schema: str, version: int, data: dict) -> None:
    """A learned model as a compressed npz (never pickle), stamped with its schema and
    version (entries `schema`, `schema_version`). Each numpy array of `data`, at any depth of
    its dicts and lists, is an entry of its own named by its path (`weights/0`), dtype and
    shape kept; the rest of `data` (numbers, strings, lists, dicts) is one JSON entry, `meta`,
    with null where an array was. Dict keys are strings without "/"; `schema`,
    `schema_version` and `meta` are taken."""
    arrays: dict[str, np.ndarray] = {}

    def skeleton(value, at: str):
        def inner(key, v):
            return skeleton(v, f"{at}/{key}" if at else key)

        if isinstance(value, np.ndarray):
            arrays[at] = value
            return None
        if isinstance(value, dict):
            return {k: inner(k, v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [inner(str(i), v) for i, v in enumerate(value)]
        return value

    meta = json.dumps(skeleton(data, ""))
    entries = {
        "schema": np.array(schema),
        "schema_version": np.array(version),
        "meta": np.array(meta),
        **arrays,
    }
    tmp = atomic_path(Path(path))
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for name, array in entries.items():
                # np.savez's format, but dated 1980: the same model is the same bytes (savez
                # stamps the time), so a run that makes it again adds nothing to git
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                with z.open(info, "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, array, allow_pickle=False)
        commit(tmp, Path(path))
    finally:
        tmp.unlink(missing_ok=True)


def read_model(path: Path | str, schema: str, version: int, stage: str) -> dict:
    """The data of a model file written by `write_model`, its arrays as written; a missing
    or foreign file (not an npz, or not of `schema`) or another schema version is an
    InputError naming the file and the stage that writes it."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            zipped = f.read(4) == b"PK\x03\x04"  # else np.load reads a .npy, or a pickle
        if zipped:
            with np.load(path, allow_pickle=False) as npz:
                entries = {name: npz[name] for name in npz.files}
    except FileNotFoundError:
        raise InputError(f"{path}: model file not found; run `aif-sumo {stage}` first") from None
    # a truncated or damaged zip fails in zipfile, zlib or numpy's header, as one of these
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error):
        zipped = False
    if not zipped:
        raise InputError(f"{path}: not an aif_sumo {schema} file (not an npz)")
    if "meta" not in entries or _scalar(entries.pop("schema", None)) != schema:
        raise InputError(f"{path}: not an aif_sumo {schema} file")
    seen = _scalar(entries.pop("schema_version", None))
    if seen != version:
        raise InputError(
            f"{path}: {schema} schema version {seen!r}, expected {version}; "
            f"rerun `aif-sumo {stage}`"
        )
    try:
        data = json.loads(entries.pop("meta").item())
        for name, array in entries.items():  # each array into its null in `meta`
            *parents, last = name.split("/")
            at = data
            for key in parents:
                at = at[int(key)] if isinstance(at, list) else at[key]
            at[int(last) if isinstance(at, list) else last] = array
    except (AttributeError, KeyError, IndexError, TypeError, ValueError):
        raise InputError(f"{path}: not an aif_sumo {schema} file") from None
    return data


def _scalar(entry: np.ndarray | None):
    """The value of a 0-d entry; None for a missing or wider one."""
    return entry.item() if entry is not None and entry.ndim == 0 else None


def _with_meta(schema: pa.Schema, meta: dict[str, object]) -> pa.Schema:
    return schema.with_metadata(
        {
            **(schema.metadata or {}),
            b"aif_sumo": json.dumps({**meta, "versions": versions()}, sort_keys=True).encode(),
        }
    )


def _encoding(schema: pa.Schema) -> dict:
    """How every Parquet file is encoded: zstd, floats split by byte, the rest dictionaries."""
    floats = [f.name for f in schema if pa.types.is_floating(f.type)]
    return {
        "compression": "zstd",
        "compression_level": ZSTD_LEVEL,
        "use_byte_stream_split": floats or False,
        "use_dictionary": [f.name for f in schema if f.name not in floats],
    }


def write_table(path: Path, table: pa.Table, meta: dict[str, object]) -> None:
    """Write `table` to `path` (zstd) with `meta` as JSON key/value metadata, atomically."""
    table = table.replace_schema_metadata(_with_meta(table.schema, meta).metadata)
    tmp = atomic_path(path)
    try:
        pq.write_table(table, tmp, **_encoding(table.schema))
        commit(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


# --- journals: a task's finished episodes, appended as they end ----------------------------


class Journal:
    """A task's finished episodes, appended one record batch each to an Arrow IPC stream in
    its stage's work folder, flushed to the OS as each ends: a killed process loses at most
    the episode it was in (a power cut may lose more: nothing is fsynced). A Parquet file per
    episode cost about 2 ms, a fifth of an episode, and tens of thousands of files to read.

    Every run of a task (a rerun after Ctrl-C or a killed worker) writes a segment of its own,
    `<task>.<n>.arrows`, the next free n: a segment is never reopened, so the only damage a
    kill can do is a tail cut short, which the readers drop. The segment is made with the
    first episode: a task with nothing left to do leaves none."""

    def __init__(self, folder: Path | str, task: str, schema: pa.Schema):
        self.folder, self.task, self.schema = Path(folder), task, schema
        self._file = self._writer = None

    def append(self, rows: list[dict]) -> None:
        """One episode's rows, as one batch (`gather` keeps or drops an episode whole)."""
        if self._writer is None:
            self._file = _new_segment(self.folder, self.task)
            self._writer = pa.ipc.new_stream(self._file, self.schema)
        self._writer.write_batch(pa.RecordBatch.from_pylist(rows, schema=self.schema))
        self._file.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._file.close()
            self._file = self._writer = None

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _new_segment(folder: Path, task: str):
    for n in itertools.count():
        try:  # "x": claimed by one process only, should two runs of a task ever meet
            return open(folder / f"{task}.{n}.arrows", "xb")
        except FileExistsError:
            continue


def _segments(folder: Path, task: str) -> list[Path]:
    """The segments of the tasks whose names match `task` (a glob pattern), by task name,
    each task's in the order they were written."""
    found = []
    for path in Path(folder).glob("*.arrows"):
        name, n = path.name.removesuffix(".arrows").rsplit(".", 1)
        if fnmatch.fnmatchcase(name, task):
            found.append((name, int(n), path))
    return [path for *_, path in sorted(found)]


def _batches(segment: Path) -> Iterator[pa.RecordBatch]:
    """The complete batches of a segment, in the order written."""
    with pa.OSFile(str(segment)) as f:
        try:
            yield from pa.ipc.open_stream(f)
        # a stream cut short (its writer was killed): in a message's metadata ArrowInvalid,
        # in its body OSError
        except (pa.ArrowInvalid, OSError):
            return


def read_journal(folder: Path | str, schema: pa.Schema, task: str = "*") -> pa.Table:
    """Every complete episode journaled by the tasks matching `task`, in the order written
    (an episode written by two runs of its task comes twice)."""
    segments = _segments(Path(folder), task)
    return pa.Table.from_batches([b for s in segments for b in _batches(s)], schema)


def journaled(folder: Path | str, key: list[str], task: str = "*") -> set[tuple]:
    """The `key` values (the columns that name an episode) of every complete episode
    journaled by the tasks matching `task`."""
    keys = set()
    for segment in _segments(Path(folder), task):
        for batch in _batches(segment):
            keys.update(zip(*(batch.column(c).to_pylist() for c in key), strict=True))
    return keys


def gather(
    folder: Path | str,
    task: str,
    path: Path,
    schema: pa.Schema,
    meta: dict[str, object],
    key: list[str],
    order: list[tuple] | None = None,
    kept: pa.Table | None = None,
) -> None:
    """Write the episodes journaled by the tasks matching `task` to one Parquet file at
    `path`, each once: an episode is named by its `key` columns, and of one written twice
    (by a learner run again from its checkpoint: the same rows) the last is kept. `kept`:
    rows of up-to-date tasks carried over from the file the stage wrote before (a journaled
    episode stands in for a kept one of the same key). The episodes come in the order of
    `order`, their keys, or else sorted by key (an episode without rows has no key and no
    place: SUMO may fail before its first step).

    Two passes over the journals: the first finds each episode's last batch, the second
    copies them out a row group of about `GATHER_ROWS` rows at a time, so memory stays that
    of one row group (and `kept`) however many episodes there are."""
    segments = _segments(Path(folder), task)
    last: dict[tuple, tuple] = _episodes(kept, key)  # episode key → (segment, batch)
    for s, segment in enumerate(segments):
        for i, batch in enumerate(_batches(segment)):
            if batch.num_rows:
                last[tuple(batch.column(c)[0].as_py() for c in key)] = (s, i)
    wanted = [last[k] for k in (sorted(last) if order is None else order) if k in last]
    left = Counter(s for s, _ in wanted)  # a segment's reader closes after its last episode
    readers: dict[int, _Reader] = {}
    tmp = atomic_path(path)
    try:
        with pq.ParquetWriter(tmp, _with_meta(schema, meta), **_encoding(schema)) as writer:
            group: list[pa.RecordBatch] = []  # the episodes read since the last packing
            packed: list[pa.Table] = []  # the row group so far
            rows = 0
            for s, i in wanted:
                if s is None:  # a kept episode: its rows are `i`, a slice of `kept`
                    group.append(i.cast(schema).combine_chunks().to_batches()[0])
                    rows += i.num_rows
                else:
                    if s not in readers:
                        readers[s] = _Reader(segments[s])
                    group.append(readers[s].batch(i))
                    rows += group[-1].num_rows
                    left[s] -= 1
                    if not left[s]:
                        readers.pop(s).close()
                if len(group) >= GATHER_EPISODES:
                    packed.append(pa.Table.from_batches(group, schema).combine_chunks())
                    group = []
                if rows >= GATHER_ROWS:
                    packed.append(pa.Table.from_batches(group, schema))
                    writer.write_table(pa.concat_tables(packed).combine_chunks())
                    group, packed, rows = [], [], 0
            if group or packed:
                packed.append(pa.Table.from_batches(group, schema))
                writer.write_table(pa.concat_tables(packed).combine_chunks())
        commit(tmp, path)
    finally:
        for reader in readers.values():
            reader.close()
        tmp.unlink(missing_ok=True)


def _episodes(table: pa.Table | None, key: list[str]) -> dict[tuple, tuple]:
    """Each episode of `table` (its rows together, as a stage writes them) as (None, its
    rows), by its key."""
    if table is None or not table.num_rows:
        return {}
    keys = list(zip(*(table.column(c).to_pylist() for c in key), strict=True))
    found, start = {}, 0
    for i in range(1, len(keys) + 1):
        if i == len(keys) or keys[i] != keys[start]:
            found[keys[start]] = (None, table.slice(start, i - start))
            start = i
    return found


def read_kept(path: Path, keep) -> pa.Table | None:
    """The rows of the Parquet file at `path` that `keep(table)`, a mask over its rows,
    keeps; None when there is no such file."""
    if not path.is_file():
        return None
    table = pq.read_table(path).replace_schema_metadata(None)
    return table.filter(pa.array(keep(table), pa.bool_()))


class _Reader:
    """Batch i of a segment, read forwards: a task's episodes are gathered in the order it
    wrote them (for eval, the order of its chunk), so going back, which starts over, is rare."""

    def __init__(self, segment: Path):
        self.segment = segment
        self._start()

    def _start(self) -> None:
        self._batches, self._at, self._batch = _batches(self.segment), -1, None

    def batch(self, i: int) -> pa.RecordBatch:
        if i < self._at:
            self.close()
            self._start()
        while self._at < i:
            self._batch, self._at = next(self._batches), self._at + 1
        return self._batch

    def close(self) -> None:
        self._batches.close()


def read_meta(path: Path) -> dict:
    """The aif_sumo metadata of a Parquet file this package wrote; {} if there is none."""
    try:
        meta = pq.read_schema(path).metadata or {}
        return json.loads(meta.get(b"aif_sumo", b"{}"))
    except (OSError, pa.ArrowInvalid, json.JSONDecodeError):
        return {}


def read_table(path: Path, columns: list[str], stage: str) -> pa.Table:
    """Read a stage's output, or say clearly which stage to run when it is missing or broken."""
    if not path.is_file():
        raise InputError(f"{path}: not found; run `aif-sumo {stage}` first")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as e:
        raise InputError(
            f"{path}: not a readable Parquet file ({e}); rerun `aif-sumo {stage}`"
        ) from None
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise InputError(f"{path}: missing columns {', '.join(missing)}; rerun `aif-sumo {stage}`")
    return table
