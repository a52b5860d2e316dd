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

from negotiation.division.pieces import Piece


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


def balanced_seconds(times: Sequence[PieceSeconds], endurances_s: Sequence[float]) -> float:
    """The coalition's balanced finish time for a piece (``inf`` if its members cannot
    fly it within their endurances)."""
    if not times or all(t.partial for t in times):
        # Nobody may fly all of it (with several members this is conservative: their
        # zones may not overlap, but nothing private says so).
        return math.inf
    if len(times) == 1:
        total_s = times[0].total_s
        return total_s if total_s <= endurances_s[0] else math.inf
    members = []
    for t, e in zip(times, endurances_s, strict=True):
        variable = max(t.total_s - t.fixed_s, 1e-9)
        members.append((t.fixed_s, variable, e))
    # Σ_i clip((min(T, E_i) − f_i) / v_i, 0, ∞) = 1 is piecewise linear and increasing in
    # T: walk its breakpoints (each f_i where a member starts helping, each E_i where it
    # stops) in order and solve on the segment where the sum crosses 1.
    points = sorted({f for f, _, _ in members} | {e for _, _, e in members})

    def share(at: float) -> float:
        return sum(max(min(at, e) - f, 0.0) / v for f, v, e in members)

    previous = points[0]
    if share(previous) >= 1.0:
        return previous
    for point in points[1:]:
        if share(point) >= 1.0:
            slope = sum(1.0 / v for f, v, e in members if f <= previous and e > previous)
            return previous + (1.0 - share(previous)) / slope
        previous = point
    slope = sum(1.0 / v for f, v, e in members if f <= previous and e > previous)
    if slope <= 0.0:
        return math.inf
    return previous + (1.0 - share(previous)) / slope
