"""The agent's belief over the oncoming cars it cannot see: known answers."""

import numpy as np
import pytest

from aif_sumo.agents.afp.occupancy import KNOWN, Occupancy

# 300 oncoming cars an hour at 15 m/s: one every 50 s, 750 m apart on average
DENSITY = 300 / 3600 / 15


def test_a_cell_unseen_holds_the_traffics_density():
    o = Occupancy.fresh(500.0, 5.0, DENSITY)
    assert len(o.p) == 100 and o.prior == pytest.approx(1 - np.exp(-DENSITY * 5))
    assert o.prior == pytest.approx(0.027395, abs=1e-6)
    # 500 m unseen: a car somewhere in them with 1 - exp(-0.5556)
    assert o.unseen(0.0, 500.0) == pytest.approx(1 - np.exp(-DENSITY * 500))


def test_what_the_eye_sees_is_empty_and_the_cars_come_nearer():
    o = Occupancy.fresh(500.0, 5.0, DENSITY)
    o.update(51.2)  # behind a truck: the first 10 cells in view
    assert np.all(o.p[:10] == KNOWN) and np.all(o.p[10:] == o.prior)
    o.predict(7.5)  # 1.5 cells nearer: cell 9 now half of old cell 10 (p0), half of 11
    assert o.p[8] == pytest.approx(0.5 * KNOWN + 0.5 * o.prior)
    assert o.p[9] == pytest.approx(o.prior) and o.p[-1] == pytest.approx(o.prior)
    assert np.all(o.p[:8] == KNOWN)


def test_looking_further_is_worth_the_entropy_of_what_comes_into_view():
    o = Occupancy.fresh(500.0, 5.0, DENSITY)
    o.update(51.2)
    h = -(o.prior * np.log(o.prior) + (1 - o.prior) * np.log(1 - o.prior))
    assert h == pytest.approx(0.12557, abs=1e-5)
    # pulled out, it would see to 400 m: cells 10 to 79 come into view
    assert o.gain(51.2, 400.0) == pytest.approx(70 * h)
    assert o.gain(51.2, 51.2) == 0.0 and o.gain(400.0, 400.0) == 0.0
    o.update(400.0)
    assert o.gain(400.0, 500.0) == pytest.approx(20 * h)  # the rest is still unknown
    assert o.unseen(0.0, 400.0) < 1e-2
