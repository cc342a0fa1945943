"""Ctrl-C stops a stage between episodes, never inside one; SIGTERM and SIGHUP do the same.

A learner's state is only consistent between episodes (Eq. 8 and the Q-learning updates run
every step), so SIGINT only raises a flag there: `check()`, called after each episode, turns
it into KeyboardInterrupt once the episode's rows and the learner's checkpoint are written.
Worker processes keep the flag for good (`worker_init`), so a task that starts after Ctrl-C
stops before its first episode.

SIGTERM (`timeout`, batch schedulers, a container's stop) and SIGHUP (a closed terminal) are
Ctrl-C by another name (`like_ctrl_c`): each runs whatever SIGINT's handler is at the time,
so the pool's parent tells its workers and waits for them as it does for Ctrl-C, rather than
dying at once and leaving them behind.
"""

from __future__ import annotations

import contextlib
import signal
import threading

STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_requested = False
_received: int | None = None  # the last of `STOPS` to arrive


def _request(signum, frame) -> None:
    global _requested, _received
    _requested, _received = True, signum


def _as_sigint(signum, frame) -> None:
    global _received
    handler = signal.getsignal(signal.SIGINT)
    _received = signum
    if handler is _request:
        _request(signum, frame)
    elif callable(handler):
        handler(signal.SIGINT, frame)
    else:  # SIG_IGN or SIG_DFL: as Python's own default for SIGINT
        raise KeyboardInterrupt


def like_ctrl_c() -> None:
    """In the main process: SIGTERM and SIGHUP do what SIGINT does."""
    for s in STOPS[1:]:
        signal.signal(s, _as_sigint)


def worker_init() -> None:
    """In each worker process: SIGINT, SIGTERM and SIGHUP raise the flag."""
    for s in STOPS:
        signal.signal(s, _request)


@contextlib.contextmanager
def deferred():
    """Inside, SIGINT raises the flag instead of KeyboardInterrupt (in the main thread of
    the main process; a worker has `worker_init`'s handler already)."""
    global _requested
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous is _request:  # a worker, or nested: the handler is in place
        yield
        return
    _requested = False
    signal.signal(signal.SIGINT, _request)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def requested() -> bool:
    return _requested


def received() -> int:
    """The signal that stopped the stage (SIGINT when none was seen: a KeyboardInterrupt
    raised some other way)."""
    return _received or signal.SIGINT


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C came since the flag was last cleared."""
    if _requested:
        raise KeyboardInterrupt
