"""Ctrl-C stops a stage between episodes, never inside one.

A learner's state is only consistent between episodes (Eq. 8 and the Q-learning updates run
every step), so SIGINT only raises a flag there: `check()`, called after each episode, turns
it into KeyboardInterrupt once the episode's rows and the learner's checkpoint are written.
Worker processes keep the flag for good (`worker_init`), so a task that starts after Ctrl-C
stops before its first episode.
"""

from __future__ import annotations

import contextlib
import signal
import threading

_requested = False


def _request(signum, frame) -> None:
    global _requested
    _requested = True


def worker_init() -> None:
    """In each worker process: SIGINT raises the flag."""
    signal.signal(signal.SIGINT, _request)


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


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C came since the flag was last cleared."""
    if _requested:
        raise KeyboardInterrupt
