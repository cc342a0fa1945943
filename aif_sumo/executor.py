"""Where a stage's independent tasks run: in this process, a local pool of worker processes
(one SUMO each), or a Ray cluster.

Local workers are forked on Linux: they start with what this process has imported already
(numba, scipy, pyarrow, libsumo: about two seconds a worker when each imports them anew),
which is safe because this process runs no SUMO of its own while they start, and each worker
holds torch (if this process has it) to one thread; otherwise they are spawned.

A task is a top-level function and its arguments; it must depend on nothing but them (each
episode's generator derives from the run seed and the episode's own keys), so the rows are
the same whichever executor and however many workers run them. Results come back in task
order.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from aif_sumo import interrupts
from aif_sumo.errors import InputError, WorkerError

KINDS = ("local", "ray")


@dataclass(frozen=True)
class Executor:
    kind: str = "local"
    workers: int = 1
    address: str | None = None  # Ray: a running cluster to join; None starts a local one

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"--executor {self.kind}: expected one of {', '.join(KINDS)}")
        if self.workers < 1:
            raise InputError(f"--workers {self.workers}: expected at least 1")

    def map(self, fn: Callable, tasks: Sequence[tuple], done: Callable | None = None) -> list:
        """[fn(*task) for task in tasks]; `done(result)` is called as each one finishes."""
        done = done or (lambda _: None)
        if self.kind == "ray":
            return _ray_map(fn, tasks, done, self.address)
        if self.workers == 1 or len(tasks) <= 1:
            results = []
            for task in tasks:
                results.append(fn(*task))
                done(results[-1])
            return results
        return _pool_map(fn, tasks, done, self.workers)


DEATHS = 3  # pools broken in a row, with no task finished in between, before giving up


def _pool_map(fn: Callable, tasks: Sequence[tuple], done: Callable, workers: int) -> list:
    """A spawn pool over `tasks`. A worker that dies (SIGKILL, the OOM killer) breaks the
    pool: the tasks it left unfinished run again in a new one, so a task must be safe to run
    twice (the stages' tasks skip the episodes already on disk)."""
    results, todo, deaths = [None] * len(tasks), set(range(len(tasks))), 0
    context = multiprocessing.get_context(start_method())
    while todo:
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init)
        with pool:
            futures = {pool.submit(fn, *tasks[i]): i for i in sorted(todo)}
            try:
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    todo.discard(futures[future])
                    deaths = 0
                    done(results[futures[future]])
            except KeyboardInterrupt:
                # Ctrl-C, SIGTERM or SIGHUP reached this process (and maybe not the workers):
                # each worker ends its episode, writes it and stops; queued tasks never start
                for process in list(pool._processes.values()):
                    with contextlib.suppress(OSError):
                        os.kill(process.pid, signal.SIGINT)
                pool.shutdown(wait=True, cancel_futures=True)
                raise
            except BrokenProcessPool:
                deaths += 1
                if deaths >= DEATHS:
                    raise WorkerError(
                        f"worker processes died {DEATHS} times in a row; {len(todo)} tasks left"
                    ) from None
                print(
                    f"aif-sumo: a worker process died; rerunning {len(todo)} unfinished tasks",
                    file=sys.stderr,
                )
    return results


def _worker_init() -> None:
    interrupts.worker_init()
    # torch's thread pool does not survive a fork: a forked worker's first parallel operation
    # waits forever for the parent's threads (pytorch/pytorch#17199), as eval's did once the
    # parent had loaded the DQN and PPO models. One thread each is right anyway: one worker
    # runs per core.
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def start_method() -> str:
    """ "fork" on Linux unless a libsumo simulation is open here (a forked worker would
    inherit it, and libsumo holds one per process); "spawn" elsewhere."""
    from aif_sumo.sim import adapter

    if sys.platform == "linux" and not adapter.libsumo_running():
        return "fork"
    return "spawn"


def default_workers() -> int:
    return os.cpu_count() or 1


# the Ray releases the cluster tests have passed with (the `ray` extra asks for them)
RAY_TESTED = ((2, 61), (2, 62))  # from, up to (not included)


def _ray_map(fn: Callable, tasks: Sequence[tuple], done: Callable, address: str | None) -> list:
    try:
        import ray
    except ImportError:
        raise InputError(
            "--executor ray: Ray is not installed; pip install 'aif_sumo[ray]'"
        ) from None
    version = tuple(int(p) for p in ray.__version__.split(".")[:2] if p.isdigit())
    lo, hi = RAY_TESTED
    if not lo <= version < hi:
        raise InputError(
            f"--executor ray: Ray {ray.__version__} is not one this project is tested with "
            f"(>={lo[0]}.{lo[1]}, <{hi[0]}.{hi[1]}); pip install 'aif_sumo[ray]'"
        )
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(fn)
    refs = [remote.remote(*task) for task in tasks]
    index = {ref: i for i, ref in enumerate(refs)}
    results = [None] * len(refs)
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            results[index[ready[0]]] = ray.get(ready[0])
            done(results[index[ready[0]]])
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM here: a running task is interrupted as Ctrl-C would (it ends its
        # episode, journaled, and stops), a queued one never starts
        for ref in pending:
            ray.cancel(ref)
        raise
    return results


IN_PROCESS = Executor()  # the default: every task in this process, one after the other
