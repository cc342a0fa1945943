import pytest

from aif_sumo.stats import wilson


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [  # 0/n and n/n in closed form, z²/(n + z²); 81/263 from Newcombe (1998), Table I
        (0, 10, 0.0, 1.959963984540054**2 / (10 + 1.959963984540054**2)),
        (10, 10, 10 / (10 + 1.959963984540054**2), 1.0),
        (5, 10, 0.2366, 0.7634),
        (81, 263, 0.2553, 0.3662),
    ],
)
def test_wilson_interval_matches_known_values(k, n, lo, hi):
    assert wilson(k, n) == pytest.approx((lo, hi), abs=5e-5)


def test_wilson_needs_a_trial():
    with pytest.raises(ValueError):
        wilson(0, 0)
