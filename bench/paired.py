"""Paired measurements: two variants run in turn (A, B, A, B, …) so that whatever else the
shared machine is doing at a moment weighs on both alike; every figure is the median of the
pairs with its min–max, and the ratio is taken within each pair before its median."""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Spread:
    median: float
    low: float
    high: float

    @classmethod
    def of(cls, values: list[float]) -> Spread:
        return cls(statistics.median(values), min(values), max(values))

    def __str__(self) -> str:
        return f"{self.median:.3g} ({self.low:.3g}–{self.high:.3g})"

    def as_dict(self) -> dict[str, float]:
        return {"median": self.median, "min": self.low, "max": self.high}


@dataclass(frozen=True)
class Paired:
    a: Spread  # the measure of variant A over the pairs
    b: Spread
    ratio: Spread  # b / a within each pair
    pairs: int

    def as_dict(self) -> dict:
        return {
            "a": self.a.as_dict(),
            "b": self.b.as_dict(),
            "b_over_a": self.ratio.as_dict(),
            "pairs": self.pairs,
        }


def paired(a: Callable[[], float], b: Callable[[], float], pairs: int = 4) -> Paired:
    """Run `a` and `b` in turn `pairs` times each; each returns its measure (seconds, a rate)."""
    xs, ys = [], []
    for _ in range(pairs):
        xs.append(a())
        ys.append(b())
    ratios = [y / x for x, y in zip(xs, ys, strict=True)]
    return Paired(Spread.of(xs), Spread.of(ys), Spread.of(ratios), pairs)
