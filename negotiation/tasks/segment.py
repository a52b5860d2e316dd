"""The one-dimensional good of Rubinstein's game: sub-intervals of [0, 1].

The smallest real task kind: ``T = [0, 1]``, a claim ``x = (lo, hi)`` is the interval
``[lo, hi]``, ``dim`` its length. With it the protocol plays the textbook game, and its
outcome can be held against the equilibrium formula (the theory tests do). It is also
the reference for writing a new kind against :mod:`negotiation.task`.

    >>> task = SegmentTask()
    >>> task.overlaps(np.array([[0.0, 0.6]]), np.array([[0.5, 1.0]])).round(9).tolist()
    [[0.1]]
    >>> round(task.uncovered(np.array([[0.0, 0.4], [0.5, 1.0]])), 9)
    0.1
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from negotiation.task import Task, as_claims
from negotiation.tasks.intervals import FractionIntervals, merge_intervals


class SegmentTask(Task):
    """``T = [0, 1]`` divided into intervals; positions are points on the line (metres)."""

    kind = "segment"
    param_count = 2

    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(2), np.ones(2)

    def canonical(self, claims: np.ndarray) -> np.ndarray:
        c = np.clip(as_claims(claims, 2), 0.0, 1.0)
        return np.sort(c, axis=1)

    def whole_claim(self) -> np.ndarray:
        return np.array([0.0, 1.0])

    @property
    def dim_total(self) -> float:
        return 1.0

    def dims(self, claims: np.ndarray) -> np.ndarray:
        c = as_claims(claims, 2)
        return c[:, 1] - c[:, 0]

    def overlaps(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        c = as_claims(claims, 2)
        o = as_claims(others, 2) if len(others) else np.empty((0, 2))
        lo = np.maximum(c[:, None, 0], o[None, :, 0])
        hi = np.minimum(c[:, None, 1], o[None, :, 1])
        return np.clip(hi - lo, 0.0, None)

    def covered_by(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        c = as_claims(claims, 2)
        if len(others) == 0:
            return np.zeros(c.shape[0])
        merged = merge_intervals(as_claims(others, 2))
        lo = np.maximum(c[:, None, 0], merged[None, :, 0])
        hi = np.minimum(c[:, None, 1], merged[None, :, 1])
        return np.clip(hi - lo, 0.0, None).sum(axis=1)

    def start_distances_m(self, claims: np.ndarray, position_m: Sequence[float]) -> np.ndarray:
        """Distance from the point ``position_m[0]`` to the interval's middle."""
        c = as_claims(claims, 2)
        return np.abs(0.5 * (c[:, 0] + c[:, 1]) - float(position_m[0]))

    def uncovered(self, claims: np.ndarray) -> float:
        merged = merge_intervals(self.canonical(claims))
        return max(0.0, 1.0 - float(np.sum(merged[:, 1] - merged[:, 0])))

    def limit_dim(self, claims: np.ndarray, max_dim: float) -> np.ndarray:
        c = self.canonical(claims)
        length = float(np.clip(max_dim, 0.0, 1.0))
        too_long = (c[:, 1] - c[:, 0]) > length
        centre = np.clip(c[:, 0] + c[:, 1], length, 2.0 - length) * 0.5
        c[too_long, 0] = centre[too_long] - 0.5 * length
        c[too_long, 1] = centre[too_long] + 0.5 * length
        return np.clip(c, 0.0, 1.0)

    def suggestions(
        self,
        others: np.ndarray,
        max_dim: float | None,
        position_m: Sequence[float] | None,
    ) -> np.ndarray:
        """The free gaps whole, or intervals of length ``max_dim`` flush with their ends."""
        if len(others):
            merged = merge_intervals(self.canonical(others))
            edges = np.concatenate([[0.0], merged.reshape(-1), [1.0]]).reshape(-1, 2)
            gaps = edges[edges[:, 1] > edges[:, 0]]
        else:
            gaps = np.array([[0.0, 1.0]])
        if max_dim is None:
            return gaps
        length = float(np.clip(max_dim, 0.0, 1.0))
        lo = np.clip(np.concatenate([gaps[:, 0], gaps[:, 1] - length, [0.0, 1.0 - length]]),
                     0.0, 1.0 - length)
        return np.column_stack([lo, lo + length])

    def subtask(self, claim: np.ndarray) -> FractionIntervals:
        return FractionIntervals(self.canonical(claim), 1.0)

    def public_description(self) -> bytes:
        return b"[0, 1]"
