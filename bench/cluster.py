"""A two-node Ray cluster on this machine, made as on a rented one: `ray start --head`, then
a second node joining it with `ray start --address` and its own resources. The second node
runs in a session of its own, so that it can be killed whole, as a lost machine is.

The cluster is secured as a rented one must be: every node and every driver shares one
token, generated for the cluster (`RAY_AUTH_MODE=token`, `RAY_AUTH_TOKEN`, set in this
process's environment while the cluster runs, so that the stages it starts join with it).

The cluster's episodes/s for `make bench` and the slow cluster test both use it.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench import procs

RAY = str(Path(sys.executable).parent / "ray")
AUTH = ("RAY_AUTH_MODE", "RAY_AUTH_TOKEN")


class LocalCluster:
    def __init__(self, cpus_per_node: int = 1):
        self.cpus = cpus_per_node
        self.node: subprocess.Popen | None = None

    def __enter__(self) -> LocalCluster:
        import ray

        # short: Ray's sockets live under it, and a socket path is at most 107 bytes
        self.tmp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.address = f"127.0.0.1:{port}"
        self._env = {k: os.environ.get(k) for k in AUTH}
        os.environ.update({"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)})
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        subprocess.run(
            [
                RAY,
                "start",
                "--head",
                f"--port={port}",
                f"--num-cpus={self.cpus}",
                "--include-dashboard=false",
                "--disable-usage-stats",
                f"--temp-dir={self.tmp}",
            ],
            check=True,
            **quiet,
        )
        try:
            self.node = subprocess.Popen(
                [
                    RAY,
                    "start",
                    f"--address={self.address}",
                    f"--num-cpus={self.cpus}",
                    '--resources={"second_node": 1}',
                    "--block",
                ],
                start_new_session=True,
                **quiet,
            )
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False)
            deadline = time.monotonic() + 60
            while len(self.alive()) < 2:
                if time.monotonic() > deadline or self.node.poll() is not None:
                    raise RuntimeError(f"the second Ray node did not join {self.address}")
                time.sleep(0.2)
        except BaseException:
            self.__exit__()
            raise
        return self

    @staticmethod
    def alive() -> list[dict]:
        import ray

        return [n for n in ray.nodes() if n["Alive"]]

    def kill_node(self) -> None:
        """SIGKILL the second node whole, as a lost machine: its raylet and its workers, which
        Ray puts in process groups of their own but leaves in the node's session."""
        for pid in procs.session(self.node.pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        self.node.wait()

    def __exit__(self, *exc) -> None:
        import ray

        ray.shutdown()
        if self.node is not None and self.node.poll() is None:
            self.kill_node()
        subprocess.run(
            [RAY, "stop", "--force"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        shutil.rmtree(self.tmp, ignore_errors=True)
        for k, v in self._env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
