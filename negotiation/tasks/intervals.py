"""Sets of intervals of the area-fraction coordinate: the area task's exact subtasks.

    >>> a = FractionIntervals(np.array([[0.0, 0.5]]), total=100.0)
    >>> b = FractionIntervals(np.array([[0.4, 1.0]]), total=100.0)
    >>> round(a.intersection(b).dim, 9), round(a.union(b).dim, 9), round(a.difference(b).dim, 9)
    (10.0, 100.0, 40.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def merge_intervals(intervals: np.ndarray) -> np.ndarray:
    """Union of ``(n, 2)`` intervals as sorted, disjoint ``(m, 2)`` intervals (empty dropped).

    >>> merge_intervals(np.array([[0.5, 0.7], [0.0, 0.2], [0.1, 0.3]])).tolist()
    [[0.0, 0.3], [0.5, 0.7]]
    """
    intervals = np.asarray(intervals, dtype=float).reshape(-1, 2)
    intervals = intervals[intervals[:, 1] > intervals[:, 0]]
    if len(intervals) == 0:
        return np.empty((0, 2))
    intervals = intervals[np.argsort(intervals[:, 0], kind="stable")]
    reach = np.maximum.accumulate(intervals[:, 1])
    # A new run starts where an interval begins beyond everything before it.
    starts = np.concatenate([[True], intervals[1:, 0] > reach[:-1]])
    run = np.cumsum(starts) - 1
    lo = intervals[starts, 0]
    hi = np.zeros(lo.size)
    np.maximum.at(hi, run, reach)
    return np.column_stack([lo, hi])


def _complement(intervals: np.ndarray) -> np.ndarray:
    edges = np.concatenate([[0.0], intervals.reshape(-1), [1.0]]).reshape(-1, 2)
    return edges[edges[:, 1] > edges[:, 0]]


@dataclass(frozen=True)
class FractionIntervals:
    """A subset of [0, 1] (disjoint sorted intervals) of a task of size ``total``."""

    intervals: np.ndarray
    total: float

    def __post_init__(self) -> None:
        clipped = np.clip(np.asarray(self.intervals, dtype=float).reshape(-1, 2), 0.0, 1.0)
        object.__setattr__(self, "intervals", merge_intervals(clipped))

    @property
    def dim(self) -> float:
        """Size in the task's units (m² for an area)."""
        return float(np.sum(self.intervals[:, 1] - self.intervals[:, 0]) * self.total)

    def intersection(self, other: FractionIntervals) -> FractionIntervals:
        """``self ∩ other``."""
        a, b = self.intervals, other.intervals
        lo = np.maximum(a[:, None, 0], b[None, :, 0]).reshape(-1)
        hi = np.minimum(a[:, None, 1], b[None, :, 1]).reshape(-1)
        return FractionIntervals(np.column_stack([lo, hi]), self.total)

    def union(self, other: FractionIntervals) -> FractionIntervals:
        """``self ∪ other``."""
        return FractionIntervals(np.vstack([self.intervals, other.intervals]), self.total)

    def difference(self, other: FractionIntervals) -> FractionIntervals:
        """``self \\ other``."""
        return self.intersection(FractionIntervals(_complement(other.intervals), self.total))
