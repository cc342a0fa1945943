"""A real two-node Ray cluster on this machine (`bench.cluster`): the smoke pipeline's stages
across it give the rows of one process, though its second node is killed in the middle of
a stage."""

import dataclasses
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
    seconds each) to lose a node in the middle of one."""
    config = _config(results)
    return dataclasses.replace(
        config,
        run=dataclasses.replace(config.run, training_seeds=3),
        protocol=dataclasses.replace(config.protocol, start_positions=60),
    )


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


def test_a_two_node_cluster_gives_the_rows_of_one_process_though_a_node_dies(tmp_path):
    pytest.importorskip("ray", reason="the optional extra aif_sumo[ray] is not installed")
    from bench.cluster import LocalCluster

    here = _cluster_config(tmp_path / "one_process")
    demos.run(here)
    offline.run(here)
    for stage in STAGES:
        stage.run(here)

    there = _cluster_config(tmp_path / "cluster")
    killed = {}
    with LocalCluster() as cluster:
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
    a, b = _rows(here), _rows(there)
    assert sorted(a) == sorted(b) and len(a) >= 13
    for path, table in a.items():  # no episode lost, none twice, every value the same
        assert b[path].equals(table), path
