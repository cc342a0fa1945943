"""One stage at a time in a run folder: `results/<run>/.lock`, held while a stage runs.

Two invocations on one run would race on its journals (one gathers and removes the segments
the other is reading). The lock is the kernel's (`flock`), taken without waiting: it is
atomic, and it goes with the process that held it, however that process ended, so a lock
left by a killed stage is never in the way. The file names its holder's pid, host and stage
for the message a second invocation gets, and is removed when the stage ends: one found with
the lock free was left by a process that is gone, a stale lock, taken over (the caller says
so). A stage that ends with nothing written leaves no folder behind either.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from aif_sumo.errors import InputError

NAME = ".lock"


@dataclass(frozen=True)
class Holder:
    stage: str
    pid: int
    host: str
    since: str  # local time, HH:MM:SS

    def __str__(self) -> str:
        return f"`aif-sumo {self.stage}` (pid {self.pid} on {self.host}, since {self.since})"


@contextlib.contextmanager
def held(run_dir: Path, stage: str) -> Iterator[Holder | None]:
    """Hold the lock of `run_dir` while inside; what comes in is the stale holder taken over
    (None: the lock was free and clean). A lock held by another process is an InputError
    naming it; nothing is written then."""
    run_dir = Path(run_dir)
    made = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / NAME
    fd, stale = _take(path, stage)
    try:
        yield stale
    finally:
        path.unlink(missing_ok=True)  # while still held: the next taker makes a new file
        os.close(fd)
        for folder in made:  # the folders it made, if nothing else went in
            with contextlib.suppress(OSError):
                folder.rmdir()


def holder(run_dir: Path) -> Holder | None:
    """Who holds the lock of `run_dir`, as its file says (None: nobody named)."""
    return _read(Path(run_dir) / NAME)


def _take(path: Path, stage: str) -> tuple[int, Holder | None]:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            who = _read(path)
            by = str(who) if who else "another `aif-sumo` stage just starting"
            raise InputError(
                f"{path.parent}: in use by {by}; wait for it to end or stop it, then run again"
            ) from None
        with contextlib.suppress(FileNotFoundError):
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                break
        os.close(fd)  # its holder removed it as we opened it: take the new one
    stale = _read(path)
    me = Holder(stage, os.getpid(), socket.gethostname(), time.strftime("%H:%M:%S"))
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(me.__dict__) + "\n").encode(), 0)
    return fd, stale


def _read(path: Path) -> Holder | None:
    try:
        return Holder(**json.loads(path.read_text()))
    except (OSError, ValueError, TypeError):  # absent, empty (released) or not ours
        return None
