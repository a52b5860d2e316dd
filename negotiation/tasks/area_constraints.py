"""Private constraints of an area-survey agent: no-fly zones and flight capacity.

Both live inside the agent's :class:`negotiation.task.Valuation` and never reach a
message: the other agents only ever see the claims that result.

    >>> from shapely.geometry import box
    >>> from negotiation.tasks.area import AreaSurveyTask
    >>> task = AreaSurveyTask(box(0, 0, 100, 10))
    >>> zone = ForbiddenZone(task, box(40, 0, 50, 10))
    >>> zone.violations(np.array([[0.0, 0.39], [0.0, 0.45]])).round(3).tolist()
    [0.0, 0.05]
    >>> FlightCapacity(task, capacity_m2=300.0).violations(np.array([[0.0, 0.5]])).tolist()
    [0.2]
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from negotiation.errors import NegotiationInputError
from negotiation.tasks.area import AreaSurveyTask, validate_area

# Zone repairs stop this far (share of T) short of a span: float32 transport moves a
# claim end by up to ~6e-8, which must not carry it back into the zone.
_MARGIN = 1e-6


class ForbiddenZone:
    """A no-fly zone: any claim whose strip includes part of it is refused (hard).

    The violation is the length (in area fraction) of the claim's overlap with the
    zone's sweep-axis spans: zero exactly when the strip misses the zone, and growing
    with how far the claim reaches into it, which gives the search a slope to follow.
    """

    def __init__(
        self, task: AreaSurveyTask, zone: BaseGeometry, weight: float = 50.0,
        name: str = "forbidden zone",
    ) -> None:
        zone = validate_area(zone, what=name)
        uncovered = shapely.difference(task.area, zone).area
        if uncovered <= 1e-9 * task.dim_total:
            raise NegotiationInputError(
                f"the {name} covers the whole survey area; the agent could claim nothing. "
                "Remove the agent or shrink the zone"
            )
        self.task = task
        self.zone = zone
        self.spans = task.fraction_spans(zone)
        self.weight = float(weight)
        self.hard = True

    def violations(self, claims: np.ndarray) -> np.ndarray:
        """Fraction-length of each claim's overlap with the zone's spans."""
        c = np.asarray(claims, dtype=float).reshape(-1, 2)  # canonical, as Task promises
        if len(self.spans) == 0:
            return np.zeros(c.shape[0])
        lo = np.maximum(c[:, None, 0], self.spans[None, :, 0])
        hi = np.minimum(c[:, None, 1], self.spans[None, :, 1])
        return np.maximum(hi - lo, 0.0).sum(axis=1)

    def repair(self, claims: np.ndarray) -> np.ndarray:
        """Each claim that reaches into a span, cut back to either side of that span
        (with a 1e-6 margin, so that float32 transport cannot round it back in)."""
        c = np.asarray(claims, dtype=float).reshape(-1, 2)
        out = []
        for s0, s1 in self.spans:
            hit = (np.minimum(c[:, 1], s1) - np.maximum(c[:, 0], s0)) > 0.0
            for lo, hi in c[hit]:
                if lo < s0 - _MARGIN:
                    out.append((lo, s0 - _MARGIN))
                if hi > s1 + _MARGIN:
                    out.append((s1 + _MARGIN, hi))
        return np.array(out, dtype=float).reshape(-1, 2)


class FlightCapacity:
    """Soft limit: the area a vehicle can cover in one flight, ``speed × swath × endurance``.

    Violation: the claim's area beyond that capacity, as a fraction of T. The default
    weight (16) exceeds the reward + size gain (2) and also the counteroffer's size
    tracking plus overlap (8 + 4): claiming past the capacity always lowers ``g_i``, so a
    slow, short-endurance vehicle neither takes nor offers a share it cannot fly. It is
    soft only in that it never blocks an accept.
    """

    def __init__(self, task: AreaSurveyTask, capacity_m2: float, weight: float = 16.0) -> None:
        if not (np.isfinite(capacity_m2) and capacity_m2 > 0):
            raise NegotiationInputError(
                f"flight capacity {capacity_m2} m² must be positive (speed × swath × endurance)"
            )
        self.task = task
        self.capacity_m2 = float(capacity_m2)
        self.weight = float(weight)
        self.hard = False

    def violations(self, claims: np.ndarray) -> np.ndarray:
        excess = self.task.dims(claims) - self.capacity_m2
        return np.maximum(excess, 0.0) / self.task.dim_total

    def repair(self, claims: np.ndarray) -> np.ndarray:
        """Claims larger than the capacity, cut down to it from either end."""
        c = np.asarray(claims, dtype=float).reshape(-1, 2)
        length = self.capacity_m2 / self.task.dim_total
        over = c[(c[:, 1] - c[:, 0]) > length]
        return np.vstack([np.column_stack([over[:, 0], over[:, 0] + length]),
                          np.column_stack([over[:, 1] - length, over[:, 1]])])
