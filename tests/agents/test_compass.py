"""A^+: the compass actions every learner acts with."""

from aif_sumo.agents import compass


def test_compass_directions_and_the_nearest_one():
    assert compass.velocity(0, 10.0, 1.0, 1.5) == (11.0, 0.0)  # N: faster, same lane
    assert compass.velocity(6, 10.0, 1.0, 1.5) == (10.0, 1.5)  # W: to the left
    assert compass.velocity(3, 0.5, 1.0, 1.5) == (0.0, -1.5)  # SE: never backwards
    assert compass.COMPASS[compass.nearest(2.0, 0.8, 0.3, 0.2)] == "NW"
    assert compass.COMPASS[compass.nearest(-2.0, -0.8, 0.3, 0.2)] == "SE"
    assert compass.COMPASS[compass.nearest(0.1, 0.0, 0.3, 0.2)] == "N"
