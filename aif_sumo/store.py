"""Parquet files written atomically, with the run's provenance in their metadata."""

from __future__ import annotations

import functools
import json
import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from aif_sumo.errors import InputError

GATHER_ROWS, GATHER_PARTS = 65_536, 500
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


def commit(tmp: Path, path: Path, durable: bool = True) -> None:
    if durable:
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
    """A learned model as JSON (never pickle), stamped with its schema and version."""
    path = Path(path)
    arrays = {k: v.tolist() if hasattr(v, "tolist") else v for k, v in data.items()}
    write_text(path, json.dumps({"schema": schema, "schema_version": version, **arrays}))


def read_model(path: Path | str, schema: str, version: int, stage: str) -> dict:
    """The data of a model file written by `write_model`; a missing or foreign file or
    another schema version is an InputError naming the file and the stage that writes it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: model file not found; run `aif-sumo {stage}` first") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise InputError(f"{path}: not an aif_sumo {schema} file (not JSON)") from None
    if not isinstance(data, dict) or data.get("schema") != schema:
        raise InputError(f"{path}: not an aif_sumo {schema} file")
    if data.get("schema_version") != version:
        raise InputError(
            f"{path}: {schema} schema version {data.get('schema_version')!r}, expected "
            f"{version}; rerun `aif-sumo {stage}`"
        )
    return data


def _with_meta(schema: pa.Schema, meta: dict[str, object]) -> pa.Schema:
    return schema.with_metadata({
        **(schema.metadata or {}),
        b"aif_sumo": json.dumps({**meta, "versions": versions()}, sort_keys=True).encode(),
    })  # fmt: skip


def write_table(path: Path, table: pa.Table, meta: dict[str, object], durable=True) -> None:
    """Write `table` to `path` (zstd) with `meta` as JSON key/value metadata, atomically.

    `durable=False` skips the fsync: for a stage's per-episode parts, which outlive a killed
    process (the rename is atomic) but not a power cut, at a third of the cost."""
    table = table.replace_schema_metadata(_with_meta(table.schema, meta).metadata)
    tmp = atomic_path(path)
    try:
        pq.write_table(table, tmp, compression="zstd")
        commit(tmp, path, durable)
    finally:
        tmp.unlink(missing_ok=True)


def gather(parts: list[Path], path: Path, schema: pa.Schema, meta: dict[str, object]) -> None:
    """Write the rows of the Parquet files `parts`, in order, to one file at `path`, a row
    group of at most `GATHER_PARTS` parts or about `GATHER_ROWS` rows at a time: memory stays
    that of one row group however many parts there are (and a row group per part would keep
    each one's metadata instead)."""
    tmp = atomic_path(path)
    try:
        with pq.ParquetWriter(tmp, _with_meta(schema, meta), compression="zstd") as writer:
            batch: list[pa.Table] = []
            for i, part in enumerate(parts):
                batch.append(pq.read_table(part, schema=schema))
                full = len(batch) >= GATHER_PARTS or sum(t.num_rows for t in batch) >= GATHER_ROWS
                if full or i == len(parts) - 1:
                    writer.write_table(pa.concat_tables(batch))
                    batch = []
        commit(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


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
