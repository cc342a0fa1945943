import math
from statistics import NormalDist

import pytest

from aif_sumo.stats import wilson


def textbook_wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson (1927): (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)."""
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@pytest.mark.parametrize("k, n", [(0, 10), (10, 10), (5, 10), (81, 263), (1, 3)])
@pytest.mark.parametrize("confidence", [0.95, 0.9, 0.99])
def test_wilson_matches_the_textbook_formula(k, n, confidence):
    assert wilson(k, n, confidence) == pytest.approx(textbook_wilson(k, n, confidence), abs=1e-9)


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


def test_a_higher_confidence_gives_a_wider_interval():
    lo90, hi90 = wilson(5, 10, 0.90)
    lo99, hi99 = wilson(5, 10, 0.99)
    assert lo99 < lo90 < 0.5 < hi90 < hi99


@pytest.mark.parametrize("n", [0, -1])
def test_wilson_needs_a_trial(n):
    with pytest.raises(ValueError):
        wilson(0, n)
