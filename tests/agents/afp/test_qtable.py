import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aif_sumo.agents.afp.qtable import QTable, draw, eq8, greedy, move_towards


def test_eq8_on_a_hand_worked_example():
    # P(.|D) = [0.5, 0.3, 0.2]; a = 1, F = 0.4, max_a P(a|D_k) = 0.6, eta = 0.1, gamma = 0.9
    # Q* = 0.9 * 0.3 + 0.1 * ((1 - 0.4) + 0.9 * 0.6) = 0.27 + 0.114 = 0.384
    # renormalised over 0.5 + 0.384 + 0.2 = 1.084
    row = eq8(np.array([0.5, 0.3, 0.2]), 1, F=0.4, next_best=0.6, eta=0.1, gamma=0.9)
    assert row == pytest.approx(np.array([0.5, 0.384, 0.2]) / 1.084)


def test_move_towards_on_a_hand_worked_example():
    # P = [0.5, 0.5]; P(0) moves half way to 0.9: 0.7, renormalised over 1.2
    assert move_towards(np.array([0.5, 0.5]), 0, 0.9, 0.5) == pytest.approx([0.7 / 1.2, 0.5 / 1.2])


def test_a_failure_lowers_the_action_it_ends():
    row = eq8(np.array([0.25] * 4), 2, F=1.0, next_best=0.0, eta=0.1, gamma=0.9)
    assert row[2] < 0.25 and row.sum() == pytest.approx(1)


updates = st.lists(
    st.tuples(st.integers(0, 4), st.integers(0, 5), st.floats(0, 1), st.booleans()),
    max_size=60,
)


@settings(max_examples=100, deadline=None)
@given(updates, st.floats(0, 1), st.floats(0, 1), st.integers(0, 3))
def test_rows_stay_distributions_after_any_updates(seq, eta, gamma, extra_rows):
    q = QTable(np.random.default_rng(0).random((3, 6)) + 1e-3)
    for _ in range(extra_rows):
        q.add_row(np.r_[np.zeros(2), np.ones(4)])
    for row, action, F, terminal in seq:
        row %= len(q)
        if terminal:  # the outcome trace of a D^+ row
            q.reinforce(row, action, F * gamma, eta)
        else:
            q.update(row, action, F, (row + 1) % len(q), eta, gamma)
    P = q.P
    assert np.all(P >= 0) and np.all(np.isfinite(P))
    assert P.sum(axis=1) == pytest.approx(np.ones(len(q)))


def test_best_breaks_ties_at_random_among_the_best():
    q = QTable(np.array([[0.4, 0.4, 0.2]]))
    picks = {q.best(0, np.random.default_rng(s)) for s in range(30)}
    assert picks == {0, 1}


def test_precision_sharpens_the_draw_towards_the_best_action():
    q = QTable(np.array([[0.5, 0.3, 0.2]]))

    def shares(precision: float) -> np.ndarray:
        rng = np.random.default_rng(7)
        return np.bincount([q.sample(0, rng, precision) for _ in range(4000)], minlength=3) / 4000

    assert shares(1.0) == pytest.approx([0.5, 0.3, 0.2], abs=0.03)
    # P^4 renormalised: 0.0625, 0.0081, 0.0016 over 0.0722
    assert shares(4.0) == pytest.approx([0.866, 0.112, 0.022], abs=0.03)


def test_the_highest_precision_allowed_is_the_greedy_choice():
    q = QTable(np.full((1, 14), 1 / 14) + np.eye(14)[3] * 1e-3)  # 0.07^1000 underflows
    rng = np.random.default_rng(0)
    assert {q.sample(0, rng, 1e3) for _ in range(50)} == {3}


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20), st.integers(0, 2**32 - 1))
def test_the_fast_draws_are_numpys_own_draws_from_the_same_generator(weights, seed):
    """The rows of every run depend on it: the same generator state gives the same action."""
    p = np.array(weights) + 1e-3
    p /= p.sum()
    ties = np.round(p * 4) / 4  # rows with ties, for the greedy choice
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(5):
        assert draw(p, a) == b.choice(len(p), p=p)
        best = np.flatnonzero(ties == ties.max())
        assert greedy(ties, a) == (best[0] if len(best) == 1 else b.choice(best))
    assert a.random() == b.random()  # and the generators are left in the same state
