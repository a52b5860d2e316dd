"""How agents value a piece: the seconds their own vehicle needs to fly it.

Each vehicle brings a private :data:`PieceEstimate` (injected by the fleet layer, which
wraps the missions planner's flight model): a piece in, :class:`PieceSeconds` out — the
whole time to fly it from the vehicle's start and the part of that time that does not
shrink with the piece (transit from the start and back, climb). Nothing else about the
vehicle (speed, swath, turn radius, no-fly zones) reaches the negotiation.

A coalition values a piece by its *balanced finish time*: the time ``T`` at which its
members, each flying a share of the piece, all finish together, with member ``i``'s
share at time ``T`` taken as ``(T − fixed_i) / (total_i − fixed_i)`` (its variable time
scales with the area it gets) and capped by its endurance. One member: its own time.

    >>> balanced_seconds([PieceSeconds(100.0, 0.0), PieceSeconds(100.0, 0.0)], [1e9, 1e9])
    50.0
    >>> balanced_seconds([PieceSeconds(110.0, 10.0), PieceSeconds(210.0, 10.0)], [1e9, 1e9])
    76.66666666666667
    >>> balanced_seconds([PieceSeconds(100.0, 0.0)], [80.0])
    inf
    >>> balanced_seconds([PieceSeconds(90.0, 0.0, partial=True)], [1e9])
    inf
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from negotiation.division.pieces import Piece, SideLines


@dataclass(frozen=True)
class PieceSeconds:
    """One vehicle's time for one piece: ``total_s`` in all, ``fixed_s`` of it independent
    of the piece's size (transit, climb); ``0 ≤ fixed_s ≤ total_s``. ``partial`` when the
    vehicle may not fly all of it (a private no-fly zone reaches into it): the times are
    then for the part it may fly, and alone it cannot take the piece."""

    total_s: float
    fixed_s: float = 0.0
    partial: bool = False


PieceEstimate = Callable[[Piece], PieceSeconds]
"""A vehicle's private time estimate of a piece (see the module docstring)."""


@dataclass(frozen=True)
class SideSeconds:
    """One vehicle's times for one side of a cut family at many cuts at once: arrays of
    :class:`PieceSeconds`' fields, one entry per cut offset."""

    total_s: np.ndarray
    fixed_s: np.ndarray
    partial: np.ndarray

    def at(self, k: int) -> PieceSeconds:
        return PieceSeconds(float(self.total_s[k]), float(self.fixed_s[k]), bool(self.partial[k]))


SideProfile = Callable[[SideLines, np.ndarray], SideSeconds]
"""The same private estimate as a vehicle's :data:`PieceEstimate`, for a whole side of a
cut family at once: the side's lines (:class:`~negotiation.division.pieces.SideLines`) and
the cut offsets ``s_m`` in its frame in, the side's times at each offset out. A bargain
values a side at dozens of cuts; timing them from one set of lines instead of a polygon
per cut is what lets a hundred vehicles agree in seconds."""


def balanced_seconds(times: Sequence[PieceSeconds], endurances_s: Sequence[float]) -> float:
    """The coalition's balanced finish time for a piece (``inf`` if its members cannot
    fly it within their endurances)."""
    if not times:
        return math.inf
    total = np.array([[t.total_s] for t in times])
    fixed = np.array([[t.fixed_s] for t in times])
    partial = np.array([[t.partial] for t in times])
    return float(balanced_seconds_at(total, fixed, partial,
                                     np.asarray(endurances_s, dtype=float))[0])


def balanced_seconds_at(total_s: np.ndarray, fixed_s: np.ndarray, partial: np.ndarray,
                        endurances_s: np.ndarray) -> np.ndarray:
    """:func:`balanced_seconds` of many pieces at once: ``(members, pieces)`` arrays of
    the members' times (and ``partial`` flags) for each piece, their endurances
    ``(members,)``; the coalition's time for each piece ``(pieces,)``.

    >>> balanced_seconds_at(np.array([[110.0, 100.0], [210.0, 100.0]]),
    ...                     np.array([[10.0, 0.0], [10.0, 0.0]]),
    ...                     np.zeros((2, 2), dtype=bool), np.array([1e9, 1e9])).round(2)
    array([76.67, 50.  ])
    """
    total = np.asarray(total_s, dtype=float)
    fixed = np.asarray(fixed_s, dtype=float)
    endurance = np.asarray(endurances_s, dtype=float)[:, None]
    nobody = np.all(partial, axis=0)  # nobody may fly all of it (conservative, see above)
    if len(total) == 1:
        return np.where(nobody | (total[0] > endurance[0]), math.inf, total[0])
    variable = np.maximum(total - fixed, 1e-9)
    # Σ_i clip((min(T, E_i) − f_i) / v_i, 0, ∞) = 1 is piecewise linear and increasing in
    # T: evaluate it at its breakpoints (each f_i where a member starts helping, each E_i
    # where it stops) and solve on the segment where the sum crosses 1.
    points = np.sort(np.concatenate([fixed, np.broadcast_to(endurance, fixed.shape)]), axis=0)
    at = points[:, None, :]  # (points, members, pieces)
    share = (np.maximum(np.minimum(at, endurance[None]) - fixed[None], 0.0)
             / variable[None]).sum(axis=1)
    reached = share >= 1.0
    first = np.where(reached.any(axis=0), reached.argmax(axis=0), len(points))
    before = np.maximum(first - 1, 0)
    pieces = np.arange(total.shape[1])
    previous, done = points[before, pieces], share[before, pieces]
    helping = (fixed <= previous[None]) & (endurance > previous[None])
    slope = np.where(helping, 1.0 / variable, 0.0).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = np.where(slope > 0, previous + (1.0 - done) / slope, math.inf)
    result = np.where(first == 0, points[0, pieces], crossing)
    return np.where(nobody, math.inf, result)
