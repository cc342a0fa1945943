"""A real two-node Ray cluster on this machine (`bench.cluster`): the smoke pipeline's stages
across it give the rows of one process, though its second node is killed in the middle of
a stage."""

import dataclasses
import os
import threading
import time

import pytest

from aif_sumo.executor import Executor
from aif_sumo.stages import baselines, demos, evaluate, offline, online

from .test_offline import _config
from .test_pipeline import _rows

pytestmark = pytest.mark.slow

STAGES = (online, baselines, evaluate)


def _cluster_config(results):
    """The smoke run with 3 training runs, whose online tasks last long enough (a few
    seconds each) to lose a node in the middle of one. One baseline and three methods in
    eval: what runs after the node is lost runs on the one left, and every method through
    Ray is the local Ray test's (test_pipeline.py)."""
    config = _config(results)
    return dataclasses.replace(
        config,
        run=dataclasses.replace(config.run, training_seeds=3),
        protocol=dataclasses.replace(config.protocol, start_positions=60),
        baselines=dataclasses.replace(config.baselines, methods=("qlearning",)),
        eval=dataclasses.replace(config.eval, methods=("afp", "qlearning", "sumo")),
    )


@pytest.fixture
def one_process(tmp_path):
    """The run in this process, before the cluster starts (and not at all without Ray)."""
    pytest.importorskip("ray", reason="the optional extra aif_sumo[ray] is not installed")
    config = _cluster_config(tmp_path / "one_process")
    demos.run(config)
    offline.run(config)
    for stage in STAGES:
        stage.run(config)
    return config


@pytest.fixture
def cluster():
    """The cluster, with this process's Ray as it found it, before and after. LocalCluster
    sets RAY_AUTH_MODE and RAY_AUTH_TOKEN and puts them back, but Ray reads the mode and the
    token once and keeps them: a local Ray an earlier test ran would join the cluster with
    its own token, and one a later test starts would start its GCS server with this
    cluster's mode and no token (it dies, and ray.init times out waiting for it)."""
    import ray
    from ray._private.authentication_test_utils import reset_auth_token_state

    from bench.cluster import LocalCluster

    ray.shutdown()  # a local Ray an earlier test left running: this driver joins the cluster
    mode = os.environ.get("RAY_AUTH_MODE")
    os.environ["RAY_AUTH_MODE"] = "token"  # as LocalCluster sets it, before Ray reads it
    reset_auth_token_state()
    try:
        with LocalCluster() as c:
            yield c
    finally:
        if mode is None:
            os.environ.pop("RAY_AUTH_MODE", None)
        else:
            os.environ["RAY_AUTH_MODE"] = mode
        reset_auth_token_state()


def _kill_once_both_nodes_write(cluster, folder, killed: dict) -> None:
    """Kill the second node once two of online's tasks (one per node: each node has one
    CPU) have journaled episodes, noting whether online was still running then."""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        journals = [p for p in folder.glob(".parts-*/episodes-*.arrows") if p.stat().st_size]
        if len(journals) >= 2:
            killed["mid_stage"] = not (folder / "episodes.parquet").exists()
            cluster.kill_node()
            return
        time.sleep(0.02)


def test_a_two_node_cluster_gives_the_rows_of_one_process_though_a_node_dies(
    tmp_path, one_process, cluster
):
    there = _cluster_config(tmp_path / "cluster")
    killed = {}
    assert len(cluster.alive()) == 2
    executor = Executor("ray", address=cluster.address)
    demos.run(there, executor)
    offline.run(there)
    killer = threading.Thread(
        target=_kill_once_both_nodes_write, args=(cluster, there.run_dir / "online", killed)
    )
    killer.start()
    for stage in STAGES:
        stage.run(there, executor)
    killer.join()
    assert killed == {"mid_stage": True}
    a, b = _rows(one_process), _rows(there)
    assert sorted(a) == sorted(b) and len(a) >= 13
    for path, table in a.items():  # no episode lost, none twice, every value the same
        assert b[path].equals(table), path
