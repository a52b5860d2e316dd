"""Is a vehicle still making progress on its mission? One watch per vehicle, fed with
every position report; it names a stall when it sees one.

A stall (PX4 passed 2.3 m from an item with a 2 m acceptance radius and flew on,
MISSION_CURRENT stuck) is: the current item has not changed for ``stall_after_s``
while the vehicle has moved ``away_m`` further from it than the closest it came; or,
at once, the vehicle is ``outside_m`` or more outside its piece and moving away from
its current item. A vehicle flying toward its item, however slowly, is never stalled;
nor is one on an item without a position (takeoff, speed change, the final RTL).

Example (seconds and metres; a vehicle that came within 5 m of item 4, then flew off):
    >>> watch = ProgressWatch(StallRule(stall_after_s=10, away_m=50, outside_m=300))
    >>> watch.observe(0.0, 4, distance_to_item_m=5.0, outside_piece_m=0.0) is None
    True
    >>> watch.observe(5.0, 4, distance_to_item_m=80.0, outside_piece_m=0.0) is None
    True
    >>> watch.observe(12.0, 4, distance_to_item_m=120.0, outside_piece_m=40.0)
    'item 4 not reached for 12 s while 115 m further from it than it came'
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StallRule:
    """When no progress is a stall (real seconds, metres)."""

    stall_after_s: float = 30.0
    away_m: float = 60.0
    outside_m: float = 300.0

    def __post_init__(self) -> None:
        for name in ("stall_after_s", "away_m", "outside_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


class ProgressWatch:
    """Follows one vehicle's current item and its distance to it."""

    def __init__(self, rule: StallRule) -> None:
        self.rule = rule
        self._index: int | None = None
        self._since_s = 0.0
        self._closest_m: float | None = None

    def observe(self, now_s: float, index: int, distance_to_item_m: float | None,
                outside_piece_m: float) -> str | None:
        """Take one report; a stall's description, or None while it progresses."""
        if index != self._index:
            self._index, self._since_s, self._closest_m = index, now_s, distance_to_item_m
            return None
        if distance_to_item_m is None:
            return None
        if self._closest_m is None or distance_to_item_m < self._closest_m:
            self._closest_m = distance_to_item_m
            return None
        away_m = distance_to_item_m - self._closest_m
        if away_m < self.rule.away_m:
            return None
        if outside_piece_m >= self.rule.outside_m:
            return (f"{outside_piece_m:.0f} m outside its piece and flying away from "
                    f"item {index}")
        waited_s = now_s - self._since_s
        if waited_s >= self.rule.stall_after_s:
            return (f"item {index} not reached for {waited_s:.0f} s while {away_m:.0f} m "
                    "further from it than it came")
        return None
