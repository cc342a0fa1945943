import json

import numpy as np
import pytest

from aif_sumo import store
from aif_sumo.errors import InputError
from aif_sumo.models.situation import (
    SituationModel,
    configurations,
    quasi_linear_step,
    transition_matrix,
)

KNOWN = np.array(
    [[0.7, 0.2, 0.1, 0.0], [0.0, 0.5, 0.5, 0.0], [0.1, 0.0, 0.6, 0.3], [0.25, 0.25, 0.25, 0.25]]
)


def _chain(P, T, rng):
    states = np.empty(T, dtype=np.int64)
    states[0] = 0
    for k in range(1, T):
        states[k] = rng.choice(len(P), p=P[states[k - 1]])
    return states


def test_tm_estimated_from_a_long_chain_matches_the_known_matrix():
    chain = _chain(KNOWN, 40_000, np.random.default_rng(0))
    counts, TM = transition_matrix([chain[:20_000], chain[20_000:]], 4)
    assert counts.sum() == 40_000 - 2  # pairs within each sequence, none across
    assert TM.sum(axis=1) == pytest.approx(np.ones(4))
    # each row has >= ~7,000 visits: binomial standard error <= 0.006, so 0.025 is ~4 sigma
    assert np.abs(TM - KNOWN).max() < 0.025


def test_a_configuration_only_seen_at_the_end_is_absorbing():
    counts, TM = transition_matrix([np.array([0, 0, 1, 2])], 3)
    assert TM.tolist() == [[0.5, 0.5, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    assert counts[2].sum() == 0


def test_configurations_are_the_joint_clusters_seen_together():
    labels = np.array([[0, 1], [0, 1], [2, 1], [0, 0], [2, 1]])
    members, index = configurations(labels)
    assert members.tolist() == [[0, 0], [0, 1], [2, 1]]
    assert index.tolist() == [1, 1, 2, 0, 2]


def test_eq3_moves_the_position_by_the_cluster_velocity():
    x = np.array([10.0, 1.6, 3.0, 0.0])
    out = quasi_linear_step(x, np.array([12.0, 1.0]), 0.2)
    assert out == pytest.approx([12.4, 1.8, 12.0, 1.0])


def test_foreign_file_and_other_schema_version_are_refused(tmp_path):
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"hello": 1}))
    with pytest.raises(InputError, match=rf"{foreign}: not an aif_sumo situation_model file"):
        SituationModel.load(foreign)
    binary = tmp_path / "model.npz"
    binary.write_bytes(b"\x93NUMPY\x00\xff")
    with pytest.raises(InputError, match="not an aif_sumo situation_model file"):
        SituationModel.load(binary)
    old = tmp_path / "old.npz"
    store.write_model(old, "situation_model", 0, {})
    with pytest.raises(InputError, match="schema version 0, expected 3; rerun `aif-sumo offline`"):
        SituationModel.load(old)
    with pytest.raises(InputError, match="run `aif-sumo offline` first"):
        SituationModel.load(tmp_path / "missing.npz")


def test_the_oncoming_prior_counts_the_cars_ahead_per_metre_and_their_speed():
    import pandas as pd

    from aif_sumo.models.situation import PRIOR_AHEAD_M, oncoming_prior

    rows = pd.DataFrame(
        # two steps of one demo: the expert at s 0 then 10; three oncoming cars, of which
        # one is behind the expert and one beyond the prior's reach at the first step
        [
            ("ego", "expert", 0, 0.0, 12.0),
            ("o1", "oncoming", 0, 100.0, -14.0),
            ("o2", "oncoming", 0, -20.0, -16.0),
            ("o3", "oncoming", 0, PRIOR_AHEAD_M + 50.0, -15.0),
            ("ego", "expert", 1, 10.0, 12.0),
            ("o1", "oncoming", 1, 97.0, -14.0),
            ("o3", "oncoming", 1, PRIOR_AHEAD_M - 40.0, -15.0),
        ],
        columns=["vehicle", "role", "step", "s", "speed_s"],
    ).assign(demo=0)
    prior = oncoming_prior(rows, "ego")
    # in view: o1 at both steps, o3 at the second: 3 sightings over 2 steps of 500 m
    assert prior.density_per_m == pytest.approx(3 / 2 / PRIOR_AHEAD_M)
    speeds = [-14.0, -16.0, -15.0, -14.0, -15.0]
    assert prior.speed_mps == pytest.approx(np.mean(speeds))
    assert prior.speed_sd_mps == pytest.approx(np.std(speeds, ddof=1))
    assert oncoming_prior(rows[rows.role == "expert"], "ego") is None
