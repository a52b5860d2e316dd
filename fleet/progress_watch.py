"""Is a vehicle still making progress on its mission? One watch per vehicle, fed with
its position; it names a stall when it sees one.

A stall (PX4 passed 2.3 m from an item with a 2 m acceptance radius and flew on,
MISSION_CURRENT stuck) is a vehicle that keeps moving away from its current item: once
it is ``away_m`` further from it than the closest it came, and stays so for
``stall_after_s`` without the item changing. Far outside its piece (``outside_m``) the
same is a stall after ``outside_confirm_s`` only. Staying away for a while, not just
being away, is what tells a stall from a report that is late: a vehicle that reached an
item and turns to the next one is briefly "moving away" until MISSION_CURRENT arrives.
A vehicle flying toward its item, however slowly, is never stalled; nor is one on an
item without a position (takeoff, speed change, the final RTL).

Example (seconds and metres; a vehicle that came within 5 m of item 4, then flew off):
    >>> watch = ProgressWatch(StallRule(stall_after_s=10, away_m=50, outside_m=300))
    >>> watch.observe(0.0, 4, distance_to_item_m=5.0, outside_piece_m=0.0) is None
    True
    >>> watch.observe(1.0, 4, distance_to_item_m=80.0, outside_piece_m=0.0) is None
    True
    >>> watch.observe(11.0, 4, distance_to_item_m=200.0, outside_piece_m=40.0)
    'item 4 not reached: 195 m further from it than it came, for 10 s'
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StallRule:
    """When no progress is a stall (real seconds, metres)."""

    stall_after_s: float = 30.0
    away_m: float = 60.0
    outside_m: float = 300.0
    outside_confirm_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("stall_after_s", "away_m", "outside_m", "outside_confirm_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


class ProgressWatch:
    """Follows one vehicle's current item and its distance to it."""

    def __init__(self, rule: StallRule) -> None:
        self.rule = rule
        self._index: int | None = None
        self._closest_m: float | None = None
        self._away_since_s: float | None = None

    def observe(self, now_s: float, index: int, distance_to_item_m: float | None,
                outside_piece_m: float) -> str | None:
        """Take one report; a stall's description, or None while it progresses."""
        if index != self._index:
            self._index, self._closest_m, self._away_since_s = index, distance_to_item_m, None
            return None
        if distance_to_item_m is None:
            return None
        if self._closest_m is None or distance_to_item_m < self._closest_m:
            self._closest_m = distance_to_item_m
        away_m = distance_to_item_m - self._closest_m
        if away_m < self.rule.away_m:
            self._away_since_s = None
            return None
        if self._away_since_s is None:
            self._away_since_s = now_s
        lasted_s = now_s - self._away_since_s
        if outside_piece_m >= self.rule.outside_m and \
                lasted_s >= min(self.rule.outside_confirm_s, self.rule.stall_after_s):
            return (f"{outside_piece_m:.0f} m outside its piece and flying away from "
                    f"item {index}")
        if lasted_s >= self.rule.stall_after_s:
            return (f"item {index} not reached: {away_m:.0f} m further from it than it "
                    f"came, for {lasted_s:.0f} s")
        return None
